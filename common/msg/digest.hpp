// A MeasurementBatch as bytes (every field in order, doubles by their bit
// patterns, native byte order: for this host's journal and digests, not
// the wire), and digests over them: a 64-bit FNV-1a. Replicas chain the
// digests of the batches they fused (digest_chain): equal chains, equal
// factor sets. Not cryptographic: it detects divergence, it does not
// authenticate.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "core/status.hpp"
#include "msg/messages.hpp"

namespace cobsp::msg {

inline constexpr std::uint64_t kDigestSeed = 0xcbf29ce484222325ull;  // FNV-1a offset basis

std::string encode(const MeasurementBatch& batch);
// Refuses bytes that end early, run on, or hold a sequence over its bound.
Result<MeasurementBatch> decode(std::string_view bytes);

std::uint64_t digest(const MeasurementBatch& batch);
// The chain after fusing a batch with `batch_digest` on top of `chain`.
std::uint64_t digest_chain(std::uint64_t chain, std::uint64_t batch_digest);

}  // namespace cobsp::msg
