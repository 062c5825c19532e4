#include "core/log.h"

#include <spdlog/pattern_formatter.h>
#include <spdlog/sinks/stdout_sinks.h>
#include <spdlog/spdlog.h>

#include <atomic>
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

// spdlog flag %*: the message as a JSON string, then the fields of
// logFields as members: {"time":...,"level":...,"msg":%*} is one object.
class JsonMessageFlag final : public spdlog::custom_flag_formatter {
 public:
  void format(const spdlog::details::log_msg& msg, const std::tm&, spdlog::memory_buf_t& dest) override {
    std::string out = jsonString(std::string_view(msg.payload.data(), msg.payload.size()));
    if (t_fields) {
      for (const LogField& f : *t_fields) out += "," + jsonString(f.key) + ":" + jsonValue(f);
    }
    dest.append(out.data(), out.data() + out.size());
  }
  std::unique_ptr<custom_flag_formatter> clone() const override { return std::make_unique<JsonMessageFlag>(); }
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
    auto formatter = std::make_unique<spdlog::pattern_formatter>(spdlog::pattern_time_type::utc);
    formatter->add_flag<JsonMessageFlag>('*').set_pattern(R"({"time":"%Y-%m-%dT%H:%M:%S.%eZ","level":"%l","msg":%*})");
    logger->set_formatter(std::move(formatter));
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
