// Exceptions for the algorithm layers (calib, recon, fitting, sim): a broken precondition or
// bad input throws one of these, with a message that names the file, the field and what was
// expected, and says what to do next. Drivers and capture never throw across their APIs; they
// return a Status or Expected<T> (core/status.h). See ARCHITECTURE.md, "Error policy by layer".
#pragma once

#include <stdexcept>
#include <string>

namespace footscan {

// Base of every footscan exception.
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

// A caller passed a value outside its documented range (options, arguments).
class InvalidArgument : public Error {
 public:
  using Error::Error;
};

// A file (or stream) could not be parsed or failed validation. The message names the file,
// the field (JSON path, key, byte offset) and the expectation.
class ParseError : public Error {
 public:
  ParseError(const std::string& file, const std::string& field, const std::string& expectation);
  const std::string& file() const { return file_; }
  const std::string& field() const { return field_; }

 private:
  std::string file_;
  std::string field_;
};

// The operating system refused a file operation (open, read, write, rename, fsync).
class IoError : public Error {
 public:
  using Error::Error;
};

// Something looked up by name or id does not exist (a camera id, a model key).
class NotFound : public Error {
 public:
  using Error::Error;
};

// The object is not in a state where the call makes sense (e.g. fitting before loading).
class FailedPrecondition : public Error {
 public:
  using Error::Error;
};

// A numerical method did not reach a usable answer (no convergence, degenerate geometry).
class NumericalError : public Error {
 public:
  using Error::Error;
};

}  // namespace footscan
