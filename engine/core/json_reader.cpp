#include "core/json_reader.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string_view>
#include <utility>
#include <vector>

#include "core/error.h"

namespace kvp {

using nlohmann::json;

namespace {

// (line, column) of byte `at` of `text`, 1-based.
std::pair<int, int> lineColumn(std::string_view text, std::size_t at) {
  int line = 1, column = 1;
  for (std::size_t i = 0; i < at && i < text.size(); ++i) {
    if (text[i] == '\n') {
      ++line;
      column = 1;
    } else {
      ++column;
    }
  }
  return {line, column};
}

// The byte where nesting level `level` (1-based) is first opened: the text
// up to there is a valid JSON prefix (the parser read it), so tracking
// strings is enough.
std::size_t openingOfLevel(std::string_view text, int level) {
  int depth = 0;
  bool in_string = false;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      if (c == '\\') {
        ++i;
      } else if (c == '"') {
        in_string = false;
      }
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth == level) return i;
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
  return text.size();
}

std::string cut(std::string s, std::size_t n) {
  if (s.size() > n) s = s.substr(0, n - 3) + "...";
  return s;
}

// nlohmann's DOM builder behind a SAX handler that bounds the nesting depth
// and keeps the JSON path of the value being read, so that every error says
// where it is: a syntax error, a number beyond double range (nlohmann's
// out_of_range.406, which is bad input, not a failure of ours) and nesting
// deeper than kMaxJsonDepth.
template <class Json>
class BoundedSax {
 public:
  using number_integer_t = typename Json::number_integer_t;
  using number_unsigned_t = typename Json::number_unsigned_t;
  using number_float_t = typename Json::number_float_t;
  using string_t = typename Json::string_t;
  using binary_t = typename Json::binary_t;

  BoundedSax(Json& root, std::string_view text, const std::string& file)
      : dom_(root, false), text_(text), file_(file) {}

  bool null() { return scalar(dom_.null()); }
  bool boolean(bool v) { return scalar(dom_.boolean(v)); }
  bool number_integer(number_integer_t v) { return scalar(dom_.number_integer(v)); }
  bool number_unsigned(number_unsigned_t v) { return scalar(dom_.number_unsigned(v)); }
  bool number_float(number_float_t v, const string_t& s) { return scalar(dom_.number_float(v, s)); }
  bool string(string_t& v) { return scalar(dom_.string(v)); }
  bool binary(binary_t& v) { return scalar(dom_.binary(v)); }

  bool start_object(std::size_t n) { return open(false) && dom_.start_object(n); }
  bool key(string_t& k) {
    frames_.back().key = k;
    frames_.back().in_value = true;
    return dom_.key(k);
  }
  bool end_object() { return close() && dom_.end_object(); }
  bool start_array(std::size_t n) { return open(true) && dom_.start_array(n); }
  bool end_array() { return close() && dom_.end_array(); }

  template <class Exception>
  bool parse_error(std::size_t position, const std::string& token, const Exception& ex) {
    if (ex.id == 406) {  // out_of_range.406: "number overflow parsing '1e400'"
      // `position` is just past the number; point at its first character.
      const std::size_t at = position >= token.size() ? position - token.size() : 0;
      fail("number " + cut(token, 40) + " is out of range (a number's magnitude is at most about 1.8e308)", at);
    }
    std::string what = ex.what();
    auto pos = what.find("syntax error");
    fail("not valid JSON: " + (pos == std::string::npos ? what : what.substr(pos)), position > 0 ? position - 1 : 0);
    return false;  // not reached: fail throws
  }

 private:
  struct Frame {
    bool array;
    std::size_t index = 0;  // arrays: the element being read
    string_t key;           // objects: the key of the value being read,
    bool in_value = false;  // while that value is read
  };

  // After a value: the next element of an array, no member of an object.
  bool scalar(bool ok) {
    if (!frames_.empty()) {
      Frame& f = frames_.back();
      if (f.array) {
        ++f.index;
      } else {
        f.in_value = false;
      }
    }
    return ok;
  }
  bool open(bool array) {
    if (frames_.size() >= static_cast<std::size_t>(kMaxJsonDepth)) {
      fail("arrays and objects nested more than " + std::to_string(kMaxJsonDepth) + " levels deep",
           openingOfLevel(text_, kMaxJsonDepth + 1));
    }
    frames_.push_back({array, 0, {}, false});
    return true;
  }
  bool close() {
    frames_.pop_back();
    return scalar(true);
  }
  // The JSON path of the value being read ("limits.max_nodes", "a[3]"),
  // cut after 200 characters.
  std::string path() const {
    std::string out;
    for (const Frame& f : frames_) {
      if (out.size() > 200 || (!f.array && !f.in_value)) break;
      out = f.array ? jsonPath(out, f.index) : jsonPath(out, cut(f.key, 60));
    }
    return cut(out, 200);
  }
  [[noreturn]] void fail(const std::string& message, std::size_t at) const {
    auto [line, column] = lineColumn(text_, at);
    throw ParseError(message, Location{file_, line, column, path()});
  }

  nlohmann::detail::json_sax_dom_parser<Json> dom_;
  std::string_view text_;
  const std::string& file_;
  std::vector<Frame> frames_;
};

template <class Json>
Json parseBounded(std::string_view text, const std::string& file) {
  Json root;
  BoundedSax<Json> sax(root, text, file);
  // Every failure throws from inside the handler; a handler that returns
  // false without throwing would be a bug here.
  KVP_ASSERT(Json::sax_parse(text, &sax), "JSON parse stopped without an error");
  return root;
}

}  // namespace

json parseJson(std::string_view text, const std::string& file) { return parseBounded<json>(text, file); }

nlohmann::ordered_json parseOrderedJson(std::string_view text, const std::string& file) {
  return parseBounded<nlohmann::ordered_json>(text, file);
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

std::string readInputFile(const std::string& path, const std::string& what) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw NotFoundError("no such " + what + " file '" + path + "'");
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  if (in) text << in.rdbuf();
  if (!in || in.bad()) throw IoError("cannot read " + what + " file '" + path + "'");
  return text.str();
}

}  // namespace kvp
