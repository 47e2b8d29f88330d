#include "core/status.hpp"

namespace cobsp {

const char* to_string(StatusCode code) {
  switch (code) {
    case StatusCode::kOk:
      return "ok";
    case StatusCode::kInvalidArgument:
      return "invalid argument";
    case StatusCode::kOutOfRange:
      return "out of range";
    case StatusCode::kNotFound:
      return "not found";
    case StatusCode::kTimeout:
      return "timeout";
    case StatusCode::kUnavailable:
      return "unavailable";
    case StatusCode::kInternal:
      return "internal";
  }
  return "unknown status code";
}

std::string Status::to_string() const {
  if (is_ok()) return "ok";
  return std::string(cobsp::to_string(code_)) + ": " + message_;
}

Status Status::with_context(const std::string& where) const {
  if (is_ok()) return *this;
  return Status(code_, where + ": " + message_);
}

void check_failed(const char* file, int line, const char* expr, const std::string& message) {
  std::fprintf(stderr, "cobsp: check failed at %s:%d: %s: %s\n", file, line, expr, message.c_str());
  std::abort();
}

}  // namespace cobsp
