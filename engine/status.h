// Status and StatusOr: how everything a user can cause (a file, an option, a
// degenerate image) is reported. Programmer errors are CHECKs instead.
#ifndef PARSIMONY_ENGINE_STATUS_H_
#define PARSIMONY_ENGINE_STATUS_H_

#include <optional>
#include <string>
#include <utility>

#include <glog/logging.h>

namespace parsimony {

enum class StatusCode {
  kOk = 0,
  kInvalidArgument,   // an option or parameter breaks its rule
  kNotFound,          // a file does not exist
  kDataLoss,          // a file exists but is corrupt, truncated or foreign
  kResourceExhausted, // an input exceeds a limit (pixels, bytes)
  kFailedPrecondition,
  kInternal,
  kAborted,           // stopped by the user
};

class Status {
 public:
  Status() = default;  // OK
  Status(StatusCode code, std::string message)
      : code_(code), message_(std::move(message)) {}

  static Status Ok() { return Status(); }

  bool ok() const { return code_ == StatusCode::kOk; }
  StatusCode code() const { return code_; }
  // One line, meant for a user: says what is wrong and, where it can, what
  // to do about it.
  const std::string& message() const { return message_; }
  std::string ToString() const;

 private:
  StatusCode code_ = StatusCode::kOk;
  std::string message_;
};

inline Status InvalidArgument(std::string m) {
  return Status(StatusCode::kInvalidArgument, std::move(m));
}
inline Status NotFound(std::string m) {
  return Status(StatusCode::kNotFound, std::move(m));
}
inline Status DataLoss(std::string m) {
  return Status(StatusCode::kDataLoss, std::move(m));
}
inline Status ResourceExhausted(std::string m) {
  return Status(StatusCode::kResourceExhausted, std::move(m));
}
inline Status FailedPrecondition(std::string m) {
  return Status(StatusCode::kFailedPrecondition, std::move(m));
}
inline Status Internal(std::string m) {
  return Status(StatusCode::kInternal, std::move(m));
}

const char* StatusCodeName(StatusCode code);

// Either a value or the Status that explains why there is none.
template <typename T>
class StatusOr {
 public:
  StatusOr(T value) : value_(std::move(value)) {}  // NOLINT: implicit by design
  StatusOr(Status status) : status_(std::move(status)) {  // NOLINT
    CHECK(!status_.ok()) << "StatusOr built from an OK status without a value";
  }

  bool ok() const { return status_.ok(); }
  const Status& status() const { return status_; }
  const T& value() const& {
    CHECK(ok()) << status_.ToString();
    return *value_;
  }
  T& value() & {
    CHECK(ok()) << status_.ToString();
    return *value_;
  }
  T&& value() && {
    CHECK(ok()) << status_.ToString();
    return std::move(*value_);
  }
  const T& operator*() const& { return value(); }
  T& operator*() & { return value(); }
  const T* operator->() const { return &value(); }
  T* operator->() { return &value(); }

 private:
  Status status_;
  std::optional<T> value_;
};

}  // namespace parsimony

// Returns early from a function returning Status or StatusOr.
#define PARSIMONY_RETURN_IF_ERROR(expr)          \
  do {                                           \
    ::parsimony::Status _st = (expr);            \
    if (!_st.ok()) return _st;                   \
  } while (0)

#endif  // PARSIMONY_ENGINE_STATUS_H_
