// Status and Expected<T>: the error vocabulary of drivers/ and capture/, whose failures are
// run-time facts of hardware (a cable pulled, a timeout, a full disk), not programming errors.
// A Status carries a code and a message; Expected<T> carries a value or a non-ok Status.
//
//   Expected<Frame> frame = camera.WaitFrame(timeout);
//   if (!frame) return frame.status();   // propagate
//   Use(*frame);
#pragma once

#include <cassert>
#include <string>
#include <string_view>
#include <utility>
#include <variant>

namespace footscan {

enum class StatusCode {
  kOk = 0,
  kInvalidArgument,     // the caller asked for something malformed
  kNotFound,            // no such device, file or key
  kAlreadyExists,       // e.g. a session folder that is not empty
  kFailedPrecondition,  // wrong state (state machine) or missing setup
  kOutOfRange,          // a value beyond what the device or format allows
  kUnavailable,         // device gone or not answering; retrying may help
  kTimeout,             // nothing arrived within the deadline
  kResourceExhausted,   // disk full, queue full, out of buffers
  kDataLoss,            // corrupt or truncated data (checksum, short read)
  kIoError,             // the OS refused a file or device operation
  kAborted,             // stopped on request (SIGINT, Stop())
  kUnimplemented,       // the device lacks the feature (e.g. no PTP)
  kInternal,            // a bug: an invariant did not hold
};

// "ok", "invalid argument", ...
std::string_view StatusCodeName(StatusCode code);

class [[nodiscard]] Status {
 public:
  Status() = default;  // ok
  Status(StatusCode code, std::string message) : code_(code), message_(std::move(message)) {}

  static Status Ok() { return Status(); }

  bool ok() const { return code_ == StatusCode::kOk; }
  StatusCode code() const { return code_; }
  const std::string& message() const { return message_; }

  // "timeout: camera sim:cam0 delivered no frame within 100 ms"
  std::string ToString() const;

  // Prefixes context to the message: status.WithContext("segment cam0.seg").
  Status WithContext(std::string_view context) const;

  friend bool operator==(const Status& a, const Status& b) {
    return a.code_ == b.code_ && a.message_ == b.message_;
  }

 private:
  StatusCode code_ = StatusCode::kOk;
  std::string message_;
};

// A value of type T or a non-ok Status (a small std::expected for C++20).
template <typename T>
class [[nodiscard]] Expected {
 public:
  Expected(T value) : storage_(std::move(value)) {}  // NOLINT: implicit by design
  Expected(Status status) : storage_(std::move(status)) {  // NOLINT: implicit by design
    assert(!std::get<Status>(storage_).ok() && "Expected built from an ok Status");
  }

  bool has_value() const { return std::holds_alternative<T>(storage_); }
  explicit operator bool() const { return has_value(); }

  T& value() & { return std::get<T>(storage_); }
  const T& value() const& { return std::get<T>(storage_); }
  T&& value() && { return std::get<T>(std::move(storage_)); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }
  T&& operator*() && { return std::move(*this).value(); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }

  // The error; Status::Ok() when a value is held.
  Status status() const { return has_value() ? Status::Ok() : std::get<Status>(storage_); }

 private:
  std::variant<T, Status> storage_;
};

}  // namespace footscan
