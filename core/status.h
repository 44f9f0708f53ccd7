// Status and StatusOr: the error type every fallible API of the project returns.
//
// No exception crosses a component boundary; a failure travels as a Status whose message names
// the file, field, frame or message at fault (e.g. "depth/12.png: expected 640x480, got 320x240").
#pragma once

#include <optional>
#include <ostream>
#include <string>
#include <utility>

namespace fr {

enum class StatusCode {
  kOk = 0,
  kInvalidArgument,     // a parameter or option is out of its documented range
  kNotFound,            // a file, device or key does not exist
  kIoError,             // reading or writing failed
  kMalformed,           // bytes or text do not follow their format
  kUnsupportedVersion,  // a format or protocol version this build does not speak
  kResourceExhausted,   // a cap (points, bytes, memory) would be exceeded
  kOutOfRange,          // end of a stream or an index past the end
  kUnavailable,         // a device or peer is not there (e.g. no OpenNI2 camera)
  kCancelled,           // stopped on request
  kInternal,            // a broken invariant
};

const char* StatusCodeToString(StatusCode code);

class [[nodiscard]] Status {
 public:
  Status() = default;
  Status(StatusCode code, std::string message) : code_(code), message_(std::move(message)) {}

  static Status Ok() { return Status(); }

  bool ok() const { return code_ == StatusCode::kOk; }
  StatusCode code() const { return code_; }
  const std::string& message() const { return message_; }
  // "MALFORMED: depth/3.png: ..." — for logs and CLI error lines.
  std::string ToString() const;

  // Returns a copy whose message is "<context>: <message>"; used to add the file or frame name
  // as an error travels outwards.
  Status WithContext(const std::string& context) const;

 private:
  StatusCode code_ = StatusCode::kOk;
  std::string message_;
};

inline std::ostream& operator<<(std::ostream& os, const Status& s) { return os << s.ToString(); }

inline Status InvalidArgumentError(std::string m) {
  return Status(StatusCode::kInvalidArgument, std::move(m));
}
inline Status NotFoundError(std::string m) { return Status(StatusCode::kNotFound, std::move(m)); }
inline Status IoError(std::string m) { return Status(StatusCode::kIoError, std::move(m)); }
inline Status MalformedError(std::string m) { return Status(StatusCode::kMalformed, std::move(m)); }
inline Status UnsupportedVersionError(std::string m) {
  return Status(StatusCode::kUnsupportedVersion, std::move(m));
}
inline Status ResourceExhaustedError(std::string m) {
  return Status(StatusCode::kResourceExhausted, std::move(m));
}
inline Status OutOfRangeError(std::string m) {
  return Status(StatusCode::kOutOfRange, std::move(m));
}
inline Status UnavailableError(std::string m) {
  return Status(StatusCode::kUnavailable, std::move(m));
}
inline Status CancelledError(std::string m) { return Status(StatusCode::kCancelled, std::move(m)); }
inline Status InternalError(std::string m) { return Status(StatusCode::kInternal, std::move(m)); }

// A value or the Status that explains why there is none. Backed by std::optional, so T need not
// be default-constructible.
template <typename T>
class [[nodiscard]] StatusOr {
 public:
  StatusOr(T value) : value_(std::move(value)) {}         // NOLINT(google-explicit-constructor)
  StatusOr(Status status) : status_(std::move(status)) {  // NOLINT(google-explicit-constructor)
    if (status_.ok()) status_ = InternalError("StatusOr constructed from an OK Status");
  }

  bool ok() const { return value_.has_value(); }
  const Status& status() const { return status_; }

  T& value() & { return *value_; }
  const T& value() const& { return *value_; }
  T&& value() && { return std::move(*value_); }
  T& operator*() & { return *value_; }
  const T& operator*() const& { return *value_; }
  T* operator->() { return &*value_; }
  const T* operator->() const { return &*value_; }

 private:
  std::optional<T> value_;
  Status status_;
};

}  // namespace fr

#define FR_STATUS_CONCAT_INNER(a, b) a##b
#define FR_STATUS_CONCAT(a, b) FR_STATUS_CONCAT_INNER(a, b)

#define FR_RETURN_IF_ERROR(expr)                     \
  do {                                               \
    ::fr::Status fr_status_tmp_ = (expr);            \
    if (!fr_status_tmp_.ok()) return fr_status_tmp_; \
  } while (0)

#define FR_ASSIGN_OR_RETURN_IMPL(tmp, lhs, expr) \
  auto tmp = (expr);                             \
  if (!tmp.ok()) return tmp.status();            \
  lhs = std::move(tmp).value()

#define FR_ASSIGN_OR_RETURN(lhs, expr) \
  FR_ASSIGN_OR_RETURN_IMPL(FR_STATUS_CONCAT(fr_statusor_, __LINE__), lhs, expr)
