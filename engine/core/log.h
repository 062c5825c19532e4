#pragma once
// Logging glue over spdlog: one process-wide logger named "kvp", as text or as
// JSON lines. Library code logs through kvp::log(); only programs configure it.

#include <memory>
#include <string_view>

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

}  // namespace kvp
