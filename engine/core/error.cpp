#include "core/error.h"

namespace kvp {

const char* toString(ErrorCode code) {
  switch (code) {
    case ErrorCode::kParse: return "parse";
    case ErrorCode::kType: return "type";
    case ErrorCode::kValidation: return "validation";
    case ErrorCode::kNotFound: return "not_found";
    case ErrorCode::kIo: return "io";
    case ErrorCode::kUnsupported: return "unsupported";
    case ErrorCode::kConflict: return "conflict";
    case ErrorCode::kInternal: return "internal";
  }
  return "internal";
}

std::string Location::str() const {
  std::string out = file;
  if (line > 0) {
    out += ":" + std::to_string(line);
    if (column > 0) out += ":" + std::to_string(column);
  }
  if (!path.empty()) out += (out.empty() ? "" : ": ") + path;
  return out;
}

namespace {
std::string fullMessage(const std::string& message, const Location& where) {
  std::string loc = where.str();
  return loc.empty() ? message : loc + ": " + message;
}
}  // namespace

Error::Error(ErrorCode code, std::string message, Location where)
    : std::runtime_error(fullMessage(message, where)),
      code_(code),
      message_(std::move(message)),
      where_(std::move(where)) {}

}  // namespace kvp
