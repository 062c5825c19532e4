#include "core/json_reader.h"

#include <cmath>
#include <limits>
#include <sstream>

#include "core/error.h"

namespace kvp {

using nlohmann::json;

namespace {

[[noreturn]] void syntaxError(const json::parse_error& e, std::string_view text, const std::string& file) {
  // Byte offset to line and column (1-based).
  std::size_t at = e.byte > 0 ? e.byte - 1 : 0;
  int line = 1, column = 1;
  for (std::size_t i = 0; i < at && i < text.size(); ++i) {
    if (text[i] == '\n') {
      ++line;
      column = 1;
    } else {
      ++column;
    }
  }
  std::string what = e.what();
  auto pos = what.find("syntax error");
  throw ParseError("not valid JSON: " + (pos == std::string::npos ? what : what.substr(pos)),
                   Location{file, line, column, {}});
}

}  // namespace

json parseJson(std::string_view text, const std::string& file) {
  try {
    return json::parse(text);
  } catch (const json::parse_error& e) {
    syntaxError(e, text, file);
  }
}

nlohmann::ordered_json parseOrderedJson(std::string_view text, const std::string& file) {
  try {
    return nlohmann::ordered_json::parse(text);
  } catch (const json::parse_error& e) {
    syntaxError(e, text, file);
  }
}

std::string showJson(const json& j) {
  std::string s = j.dump(-1, ' ', false, json::error_handler_t::replace);
  if (s.size() > 60) s = s.substr(0, 57) + "...";
  return s;
}

std::string describeJson(const json& j) {
  if (j.is_string()) return std::string(jsonKind(j)) + " " + showJson(j);
  return showJson(j);
}

std::string showNumber(double v) {
  std::ostringstream o;
  o.precision(10);
  o << v;
  return o.str();
}

std::string jsonPath(const std::string& path, const std::string& key) { return path.empty() ? key : path + "." + key; }

std::string jsonPath(const std::string& path, std::size_t index) { return path + "[" + std::to_string(index) + "]"; }

void JsonReader::fail(const std::string& path, const std::string& message) const {
  throw ValidationError(message, Location{file_, 0, 0, path});
}

const json& JsonReader::object(const json& j, const std::string& path) const {
  if (!j.is_object()) fail(at(path), "expected an object, got " + describeJson(j));
  return j;
}

void JsonReader::checkFields(const json& j, const std::string& path, std::initializer_list<const char*> allowed) const {
  for (auto it = j.begin(); it != j.end(); ++it) {
    bool ok = false;
    for (const char* a : allowed) ok = ok || it.key() == a;
    if (ok) continue;
    std::string list;
    for (const char* a : allowed) {
      if (std::string(a) == "$schema") continue;
      list += (list.empty() ? "" : ", ") + std::string(a);
    }
    fail(jsonPath(path, it.key()), "unknown field '" + it.key() + "' (expected one of: " + list + ")");
  }
}

const json& JsonReader::require(const json& j, const char* key, const std::string& path) const {
  auto it = j.find(key);
  if (it == j.end()) fail(at(path), std::string("missing required field '") + key + "'");
  return *it;
}

const json* JsonReader::optional(const json& j, const char* key) {
  auto it = j.find(key);
  return it == j.end() ? nullptr : &*it;
}

std::string JsonReader::string(const json& j, const std::string& path) const {
  if (!j.is_string()) fail(path, "expected a string, got " + describeJson(j));
  std::string s = j.get<std::string>();
  if (s.empty()) fail(path, "expected a non-empty string, got \"\"");
  return s;
}

std::string JsonReader::requiredString(const json& j, const char* key, const std::string& path) const {
  return string(require(j, key, path), jsonPath(path, key));
}

std::optional<std::string> JsonReader::optionalString(const json& j, const char* key, const std::string& path) const {
  const json* v = optional(j, key);
  if (!v) return std::nullopt;
  return string(*v, jsonPath(path, key));
}

std::int64_t JsonReader::integer(const json& j, const std::string& path, std::int64_t min, std::int64_t max) const {
  if (!j.is_number_integer()) fail(path, "expected an integer, got " + describeJson(j));
  bool too_big = j.is_number_unsigned() &&
                 j.get<std::uint64_t>() > static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max());
  std::int64_t v = too_big ? 0 : j.get<std::int64_t>();
  if (too_big || v < min || v > max) {
    fail(path, "expected an integer in [" + std::to_string(min) + ", " + std::to_string(max) + "], got " + showJson(j));
  }
  return v;
}

double JsonReader::number(const json& j, const std::string& path) const {
  if (!j.is_number()) fail(path, "expected a number, got " + describeJson(j));
  double v = j.get<double>();
  if (!std::isfinite(v)) fail(path, "expected a finite number, got " + showJson(j));
  return v;
}

double JsonReader::positive(const json& j, const std::string& path) const {
  double v = number(j, path);
  if (!(v > 0)) fail(path, "expected a positive number, got " + showNumber(v));
  return v;
}

double JsonReader::nonNegative(const json& j, const std::string& path) const {
  double v = number(j, path);
  if (v < 0) fail(path, "expected a number >= 0, got " + showNumber(v));
  return v;
}

bool JsonReader::boolean(const json& j, const std::string& path) const {
  if (!j.is_boolean()) fail(path, "expected true or false, got " + describeJson(j));
  return j.get<bool>();
}

std::vector<double> JsonReader::numbers(const json& j, std::size_t n, const std::string& path) const {
  if (!j.is_array()) fail(path, "expected " + std::to_string(n) + " numbers, got " + describeJson(j));
  if (j.size() != n) {
    fail(path, "expected " + std::to_string(n) + " numbers, got " + std::to_string(j.size()) + ": " + showJson(j));
  }
  std::vector<double> out;
  for (std::size_t i = 0; i < n; ++i) out.push_back(number(j[i], jsonPath(path, i)));
  return out;
}

}  // namespace kvp
