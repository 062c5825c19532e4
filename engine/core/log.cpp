#include "core/log.h"

#include <spdlog/pattern_formatter.h>
#include <spdlog/sinks/stdout_sinks.h>
#include <spdlog/spdlog.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <nlohmann/json.hpp>
#include <string>
#include <type_traits>

#include "core/error.h"

namespace kvp {

namespace {

constexpr const char* kTextPattern = "%Y-%m-%dT%H:%M:%S.%e %^%l%$ %v";

std::atomic<LogFormat> g_format{LogFormat::kText};

// The fields of the line being logged on this thread (logFields), read by
// the JSON formatter: spdlog's synchronous sinks format on the caller's thread.
thread_local const std::initializer_list<LogField>* t_fields = nullptr;

std::shared_ptr<spdlog::logger> makeLogger() {
  auto logger = std::make_shared<spdlog::logger>("kvp", std::make_shared<spdlog::sinks::stderr_sink_mt>());
  logger->set_pattern(kTextPattern);
  logger->set_level(spdlog::level::info);
  return logger;
}

// A JSON string literal of `text`; bytes that are not UTF-8 become U+FFFD.
std::string jsonString(std::string_view text) {
  return nlohmann::json(std::string(text)).dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

std::string jsonValue(const LogField& field) {
  return std::visit(
      [](auto v) -> std::string {
        if constexpr (std::is_same_v<decltype(v), std::string_view>) {
          return jsonString(v);
        } else {
          return nlohmann::json(v).dump();  // a non-finite double is null
        }
      },
      field.value);
}

std::string textValue(const LogField& field) {
  if (const auto* text = std::get_if<std::string_view>(&field.value)) {
    bool plain = !text->empty();
    for (unsigned char c : *text) plain = plain && c > ' ' && c != '"' && c != '=' && c < 0x7f;
    return plain ? std::string(*text) : jsonString(*text);
  }
  return jsonValue(field);
}

// {"time":"2026-12-18T15:50:34.123Z","level":"info","msg":"...",<fields>}
class JsonLineFormatter final : public spdlog::formatter {
 public:
  void format(const spdlog::details::log_msg& msg, spdlog::memory_buf_t& dest) override {
    using namespace std::chrono;
    const auto since_epoch = msg.time.time_since_epoch();
    const std::time_t seconds = duration_cast<std::chrono::seconds>(since_epoch).count();
    const auto millis = duration_cast<milliseconds>(since_epoch).count() % 1000;
    std::tm utc{};
    gmtime_r(&seconds, &utc);
    char stamp[40];
    const std::size_t n = std::strftime(stamp, sizeof stamp, "%Y-%m-%dT%H:%M:%S", &utc);
    std::snprintf(stamp + n, sizeof stamp - n, ".%03dZ", static_cast<int>(millis));
    const auto level = spdlog::level::to_string_view(msg.level);
    std::string line = std::string(R"({"time":")") + stamp + R"(","level":")" +
                       std::string(level.data(), level.size()) + R"(","msg":)" +
                       jsonString(std::string_view(msg.payload.data(), msg.payload.size()));
    if (t_fields) {
      for (const LogField& f : *t_fields) line += "," + jsonString(f.key) + ":" + jsonValue(f);
    }
    line += "}\n";
    dest.append(line.data(), line.data() + line.size());
  }
  std::unique_ptr<spdlog::formatter> clone() const override { return std::make_unique<JsonLineFormatter>(); }
};

spdlog::level::level_enum toSpdlog(LogLevel level) {
  switch (level) {
    case LogLevel::kDebug: return spdlog::level::debug;
    case LogLevel::kInfo: return spdlog::level::info;
    case LogLevel::kWarn: return spdlog::level::warn;
    case LogLevel::kError: return spdlog::level::err;
  }
  return spdlog::level::info;
}

}  // namespace

std::shared_ptr<spdlog::logger> log() {
  static std::shared_ptr<spdlog::logger> logger = makeLogger();
  return logger;
}

void configureLogging(LogFormat format, std::string_view level) {
  auto lvl = spdlog::level::from_str(std::string(level));
  // from_str maps unknown names to "off"; only accept "off" when asked for.
  if (lvl == spdlog::level::off && level != "off") {
    throw ValidationError("unknown log level '" + std::string(level) +
                          "' (expected trace, debug, info, warn, error or off)");
  }
  auto logger = log();
  logger->set_level(lvl);
  if (format == LogFormat::kJson) {
    logger->set_formatter(std::make_unique<JsonLineFormatter>());
  } else {
    logger->set_pattern(kTextPattern);
  }
  g_format = format;
}

void logFields(LogLevel level, std::string_view message, std::initializer_list<LogField> fields) {
  auto logger = log();
  const spdlog::level::level_enum lvl = toSpdlog(level);
  if (!logger->should_log(lvl)) return;
  if (g_format == LogFormat::kJson) {
    struct Scope {
      explicit Scope(const std::initializer_list<LogField>* f) { t_fields = f; }
      ~Scope() { t_fields = nullptr; }
    } scope(&fields);
    logger->log(lvl, "{}", message);
    return;
  }
  std::string text(message);
  for (const LogField& f : fields) text += " " + std::string(f.key) + "=" + textValue(f);
  logger->log(lvl, "{}", text);
}

}  // namespace kvp
