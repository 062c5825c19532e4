#pragma once
// kvp::Error: the exception hierarchy for bad input and broken configuration.
// Outcomes such as "no plan exists" are values, never exceptions.

#include <stdexcept>
#include <string>

namespace kvp {

// What went wrong, coarsely; the server maps each code to one HTTP status.
enum class ErrorCode {
  kParse,        // text that does not follow its grammar
  kType,         // well-formed but ill-typed: arity, type, unknown symbol
  kValidation,   // a value outside what is allowed (scene, request, limits)
  kNotFound,     // a named file, object or resource that does not exist
  kIo,           // a file that exists but cannot be read or written
  kUnsupported,  // a construct KVP knows but does not handle
  kConflict,     // the request contradicts current state
  kInternal,     // a broken invariant inside KVP (a bug)
};

// "parse", "type", ... — stable strings used in error JSON and logs.
const char* toString(ErrorCode code);

// Where an error is. Text inputs give file:line:column (1-based; 0 = unknown);
// structured inputs (JSON scenes, HTTP bodies) give a path such as
// "objects[3].pose". Any part may be empty.
struct Location {
  std::string file;
  int line = 0;
  int column = 0;
  std::string path;

  bool empty() const { return file.empty() && line == 0 && path.empty(); }
  // "file:line:column", "file: path", "path", or "" — whatever is known.
  std::string str() const;
};

class Error : public std::runtime_error {
 public:
  Error(ErrorCode code, std::string message, Location where = {});

  ErrorCode code() const { return code_; }
  const Location& where() const { return where_; }
  // The message without the location prefix.
  const std::string& message() const { return message_; }

 private:
  ErrorCode code_;
  std::string message_;
  Location where_;
};

// Text that does not parse: "domain.kvp:3:14: expected ')', found ','".
class ParseError : public Error {
 public:
  ParseError(std::string message, Location where) : Error(ErrorCode::kParse, std::move(message), std::move(where)) {}
};

// A symbol, arity or type that does not fit its declaration.
class TypeError : public Error {
 public:
  TypeError(std::string message, Location where) : Error(ErrorCode::kType, std::move(message), std::move(where)) {}
};

// A value outside what is allowed.
class ValidationError : public Error {
 public:
  ValidationError(std::string message, Location where = {})
      : Error(ErrorCode::kValidation, std::move(message), std::move(where)) {}
};

class NotFoundError : public Error {
 public:
  NotFoundError(std::string message, Location where = {})
      : Error(ErrorCode::kNotFound, std::move(message), std::move(where)) {}
};

class IoError : public Error {
 public:
  IoError(std::string message, Location where = {}) : Error(ErrorCode::kIo, std::move(message), std::move(where)) {}
};

class UnsupportedError : public Error {
 public:
  UnsupportedError(std::string message, Location where = {})
      : Error(ErrorCode::kUnsupported, std::move(message), std::move(where)) {}
};

// Internal invariant check: throws kInternal with the failing condition.
#define KVP_ASSERT(cond, msg)                                                            \
  do {                                                                                   \
    if (!(cond))                                                                         \
      throw ::kvp::Error(::kvp::ErrorCode::kInternal, std::string("internal: ") + (msg), \
                         ::kvp::Location{__FILE__, __LINE__, 0, {}});                    \
  } while (0)

}  // namespace kvp
