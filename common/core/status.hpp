// Expected outcomes as values: a Status (ok, or a code with a message saying
// what was wrong and where) and Result<T> (a value or an error Status).
// Broken invariants are not statuses; they are COBSP_CHECK failures.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <optional>
#include <string>
#include <utility>
#include <variant>

namespace cobsp {

enum class StatusCode {
  kOk,
  kInvalidArgument,  // the caller's input is malformed
  kOutOfRange,       // a value beyond its declared bound
  kNotFound,
  kTimeout,
  kUnavailable,  // a dependency (middleware, solver) failed
  kInternal,
};

const char* to_string(StatusCode code);

class [[nodiscard]] Status {
 public:
  Status() = default;
  Status(StatusCode code, std::string message) : code_(code), message_(std::move(message)) {}

  static Status ok() { return {}; }
  bool is_ok() const { return code_ == StatusCode::kOk; }
  explicit operator bool() const { return is_ok(); }
  StatusCode code() const { return code_; }
  const std::string& message() const { return message_; }
  // "invalid argument: Belief.covariance is not symmetric ..."
  std::string to_string() const;

  // Prefixes the message with where it happened, e.g. "Belief.cross[2]".
  Status with_context(const std::string& where) const;

 private:
  StatusCode code_ = StatusCode::kOk;
  std::string message_;
};

inline Status invalid_argument(std::string message) {
  return {StatusCode::kInvalidArgument, std::move(message)};
}
inline Status out_of_range(std::string message) {
  return {StatusCode::kOutOfRange, std::move(message)};
}

template <class T>
class [[nodiscard]] Result {
 public:
  Result(T value) : state_(std::move(value)) {}      // NOLINT: implicit by design
  Result(Status error) : state_(std::move(error)) {  // NOLINT
    if (std::get<Status>(state_).is_ok()) {
      state_ = Status(StatusCode::kInternal, "Result built from an ok Status");
    }
  }

  bool is_ok() const { return std::holds_alternative<T>(state_); }
  explicit operator bool() const { return is_ok(); }
  const Status& status() const {
    static const Status kOk;
    return is_ok() ? kOk : std::get<Status>(state_);
  }
  T& value() & { return checked(); }
  const T& value() const& { return const_cast<Result*>(this)->checked(); }
  T&& value() && { return std::move(checked()); }
  T* operator->() { return &checked(); }
  const T* operator->() const { return &const_cast<Result*>(this)->checked(); }
  T& operator*() { return checked(); }

 private:
  T& checked() {
    if (!is_ok()) {
      std::fprintf(stderr, "cobsp: value() of a failed Result: %s\n",
                   std::get<Status>(state_).to_string().c_str());
      std::abort();
    }
    return std::get<T>(state_);
  }
  std::variant<T, Status> state_;
};

// Fails loudly on a broken invariant (a bug, not bad input).
[[noreturn]] void check_failed(const char* file, int line, const char* expr,
                               const std::string& message);

}  // namespace cobsp

#define COBSP_CHECK(cond, message)                                            \
  do {                                                                        \
    if (!(cond)) ::cobsp::check_failed(__FILE__, __LINE__, #cond, (message)); \
  } while (false)
