// The closed set of message types the transport carries, as a variant, so
// that backends dispatch on a type index instead of on void pointers.
#pragma once

#include <cstddef>
#include <optional>
#include <string_view>
#include <type_traits>
#include <utility>
#include <variant>

#include "core/status.hpp"
#include "msg/messages.hpp"

namespace cobsp::transport {

using AnyMessage =
    std::variant<msg::Belief, msg::MeasurementBatch, msg::Plan, msg::TeamMember, msg::KnownRegion,
                 msg::ImuSamples, msg::CameraFrame, msg::SensorFrame, msg::TeamDecision,
                 msg::RepairRequest, msg::GroundTruth>;

namespace detail {
template <class T, class V>
struct VariantIndex;
template <class T, class... Ts>
struct VariantIndex<T, std::variant<Ts...>> {
  static constexpr std::size_t find() {
    constexpr bool matches[] = {std::is_same_v<T, Ts>...};
    for (std::size_t i = 0; i < sizeof...(Ts); ++i) {
      if (matches[i]) return i;
    }
    return sizeof...(Ts);
  }
  static constexpr std::size_t value = find();
};

template <class V>
struct RefVariant;
template <class... Ts>
struct RefVariant<std::variant<Ts...>> {
  using type = std::variant<const Ts*...>;
};
}  // namespace detail

// A borrowed message of any carried type.
using MessageRef = detail::RefVariant<AnyMessage>::type;

inline constexpr std::size_t kMessageTypeCount = std::variant_size_v<AnyMessage>;

template <class T>
concept Message = detail::VariantIndex<T, AnyMessage>::value < kMessageTypeCount;

template <Message T>
inline constexpr std::size_t kMessageIndex = detail::VariantIndex<T, AnyMessage>::value;

// Calls f.template operator()<T>() for the message type T with the given
// index; backends use it to instantiate their per-type code.
template <class F>
auto visit_message_type(std::size_t type_index, F&& f) {
  using R = decltype(f.template operator()<std::variant_alternative_t<0, AnyMessage>>());
  return [&]<std::size_t... I>(std::index_sequence<I...>) {
    std::optional<R> result;
    ((type_index == I
          ? (void)result.emplace(f.template operator()<std::variant_alternative_t<I, AnyMessage>>())
          : (void)0),
     ...);
    COBSP_CHECK(result.has_value(), "message type index out of range");
    return std::move(*result);
  }
  (std::make_index_sequence<kMessageTypeCount>());
}

// Name of the message type (the IDL struct name).
std::string_view message_name(std::size_t type_index);

// The instance key (robot, region or planner id) and, where the type has one, the
// per-key sequence number used to refuse replays.
std::uint32_t key_of(const AnyMessage& m);
std::optional<std::uint64_t> seq_of(const AnyMessage& m);

}  // namespace cobsp::transport
