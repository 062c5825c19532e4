#include "kvp/json_reader.h"

#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <sstream>

#include "core/error.h"
#include "kvp/json_kind.h"
#include "kvp/scene.h"

namespace kvp {

using nlohmann::json;

json parseJson(const std::string& text, const std::string& file) {
  try {
    return json::parse(text);
  } catch (const json::parse_error& e) {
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
    throw ParseError("malformed JSON: " + (pos == std::string::npos ? what : what.substr(pos)),
                     Location{file, line, column, {}});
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

std::string JsonReader::planningName(const json& j, const std::string& path) const {
  std::string s = string(j, path);
  if (!isPlanningName(s)) fail(path, "'" + s + "' is not a usable name (a letter or '_', then letters, digits or '_')");
  return s;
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

geometry::Vec3 JsonReader::vec3(const json& j, const std::string& path) const {
  auto v = numbers(j, 3, path);
  return geometry::Vec3(v[0], v[1], v[2]);
}

geometry::Pose JsonReader::pose(const json& j, const std::string& path) const {
  object(j, path);
  checkFields(j, path, {"position", "orientation"});
  geometry::Pose p = geometry::Pose::Identity();
  p.translation() = vec3(require(j, "position", path), jsonPath(path, "position"));
  if (const json* o = optional(j, "orientation")) {
    std::string op = jsonPath(path, "orientation");
    auto q = numbers(*o, 4, op);
    double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    if (std::abs(norm - 1.0) > Scene::kQuaternionTolerance) {
      fail(op, "quaternion " + showJson(*o) + " [qx, qy, qz, qw] has norm " + showNumber(norm) +
                   ", expected 1 (within " + showNumber(Scene::kQuaternionTolerance) + ")");
    }
    p.linear() = Eigen::Quaterniond(q[3], q[0], q[1], q[2]).normalized().toRotationMatrix();
  }
  return p;
}

std::map<std::string, bool> JsonReader::attributes(const json& j, const std::string& path) const {
  object(j, path);
  std::map<std::string, bool> out;
  for (auto it = j.begin(); it != j.end(); ++it) {
    std::string p = jsonPath(path, it.key());
    if (!isPlanningName(it.key())) fail(p, "'" + it.key() + "' is not a usable predicate name");
    out[it.key()] = boolean(it.value(), p);
  }
  return out;
}

}  // namespace kvp
