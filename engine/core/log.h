#pragma once
// Logging glue over spdlog: one process-wide logger named "kvp", as text or as
// JSON lines. Library code logs through kvp::log(); only programs configure it.
// In JSON mode every line is one JSON object, {"time", "level", "msg", ...}
// with the message escaped, whatever text it carries (a request path, an
// error quoting user input); logFields adds named fields to it.

#include <initializer_list>
#include <memory>
#include <string_view>
#include <variant>

namespace spdlog {
class logger;
}

namespace kvp {

enum class LogFormat { kText, kJson };

// The shared logger (writes to stderr). Safe to call from any thread.
std::shared_ptr<spdlog::logger> log();

// Sets the output format and level ("trace", "debug", "info", "warn",
// "error", "off"). Throws kvp::ValidationError on an unknown level name.
void configureLogging(LogFormat format, std::string_view level);

enum class LogLevel { kDebug, kInfo, kWarn, kError };

// A named value of a log line: text or a number.
struct LogField {
  std::string_view key;
  std::variant<std::string_view, long long, double> value;
};

// One line of `message` with `fields`: in JSON mode the fields are members of
// the line's object beside time, level and msg; as text they follow the
// message as key=value (text values quoted when they hold a space, a quote
// or a control character).
void logFields(LogLevel level, std::string_view message, std::initializer_list<LogField> fields);

}  // namespace kvp
