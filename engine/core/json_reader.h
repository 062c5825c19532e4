#pragma once
// Reading JSON input, the same way everywhere: plan files
// (knowledge/plan.cpp), scene files (kvp/scene.cpp, which adds poses and
// names: kvp/json_reader.h), kvp-server's request bodies (server/) and
// kvpctl's arguments (client/). Text becomes nlohmann::json with parseJson
// (a syntax error, a number beyond double range or nesting deeper than
// kMaxJsonDepth is a kvp::ParseError with file, line and column); a
// JsonReader then takes values out of it, each at its JSON path
// ("objects[3].pose.position[2]"), and every mistake is a
// kvp::ValidationError with Location{file, 0, 0, path} whose message names
// what was expected and what was found: "expected a number, got a string
// \"x\"", "expected an object, got [1,2]" (the value as JSON, cut after 60
// characters; a string also says it is one).
//
// Nothing here recurses into the document: each call looks at one value
// (showJson dumps one, which recurses, hence the depth bound of parseJson).

#include <cstddef>
#include <cstdint>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace kvp {

// Arrays and objects nest at most this deep in JSON input: code that walks a
// document recursively (nlohmann's dump, which every error message uses)
// must not overflow the stack on "[[[[...]]]]". KVP's own documents (scenes,
// plans, request bodies) nest fewer than 10 levels.
constexpr int kMaxJsonDepth = 100;

// `text` as JSON: the one way user-supplied JSON is parsed (scene files and
// documents, plan files, request bodies, kvpctl arguments). @throws
// kvp::ParseError with Location{file, line, column (1-based), path (the JSON
// path of the value being read, "" at the top)}: "not valid JSON: syntax
// error ...", "number 1e400 is out of range ..." (beyond double range), or
// "arrays and objects nested more than 100 levels deep" (kMaxJsonDepth).
nlohmann::json parseJson(std::string_view text, const std::string& file);
// The whole of an input file (a scene, a camera, a vision configuration).
// @throws kvp::NotFoundError "no such <what> file 'path'" when it is not a
// regular file, kvp::IoError "cannot read <what> file 'path'".
std::string readInputFile(const std::string& path, const std::string& what);

// The same, keeping the order of object keys as written (plan files, whose
// branch outcomes keep their order).
nlohmann::ordered_json parseOrderedJson(std::string_view text, const std::string& file);

// "null", "an object", "an array", "a string", "a boolean", "a number", or
// "a value" (binary, discarded).
inline const char* jsonKind(const nlohmann::json& j) {
  switch (j.type()) {
    case nlohmann::json::value_t::null: return "null";
    case nlohmann::json::value_t::object: return "an object";
    case nlohmann::json::value_t::array: return "an array";
    case nlohmann::json::value_t::string: return "a string";
    case nlohmann::json::value_t::boolean: return "a boolean";
    case nlohmann::json::value_t::number_integer:
    case nlohmann::json::value_t::number_unsigned:
    case nlohmann::json::value_t::number_float: return "a number";
    default: return "a value";
  }
}

// A JSON value shown in a message: compact, cut after 60 characters.
std::string showJson(const nlohmann::json& j);
// What a message says was found: the value shown, a string with its kind in
// front (`a string "5"`, so that it is not read as the number 5).
std::string describeJson(const nlohmann::json& j);
// A number shown in a message (up to 10 significant digits).
std::string showNumber(double v);

// JSON paths: jsonPath("objects[3]", "pose") = "objects[3].pose",
// jsonPath("", "name") = "name", jsonPath("position", 2) = "position[2]".
std::string jsonPath(const std::string& path, const std::string& key);
std::string jsonPath(const std::string& path, std::size_t index);

class JsonReader {
 public:
  // `file` is named in every error (a scene file; "" for a request body).
  // `document` is the path an error about the document itself shows (scene
  // files say "(document)"; a request body says nothing, so such an error
  // has no `where`).
  explicit JsonReader(std::string file = {}, std::string document = {})
      : file_(std::move(file)), document_(std::move(document)) {}

  const std::string& file() const { return file_; }

  // @throws kvp::ValidationError(message, Location{file, 0, 0, path}).
  [[noreturn]] void fail(const std::string& path, const std::string& message) const;

  // `j` if it is an object. @throws kvp::ValidationError otherwise.
  const nlohmann::json& object(const nlohmann::json& j, const std::string& path) const;
  // Every field of object `j` is in `allowed` ("$schema" may be allowed
  // without being listed in the message). @throws kvp::ValidationError
  // "unknown field 'x' (expected one of: ...)" at the field's path.
  void checkFields(const nlohmann::json& j, const std::string& path, std::initializer_list<const char*> allowed) const;
  // Field `key` of object `j` (at `path`). @throws kvp::ValidationError
  // "missing required field 'key'" at `path`.
  const nlohmann::json& require(const nlohmann::json& j, const char* key, const std::string& path) const;
  // Field `key` of object `j`, or nullptr.
  static const nlohmann::json* optional(const nlohmann::json& j, const char* key);

  // Calls f(element, element_path) for each element of the array `a` at
  // `path`. @throws kvp::ValidationError if `a` is not an array.
  template <class F>
  void forEachIn(const nlohmann::json& a, const std::string& path, F&& f) const {
    if (!a.is_array()) fail(path, "expected an array, got " + describeJson(a));
    for (std::size_t i = 0; i < a.size(); ++i) f(a[i], jsonPath(path, i));
  }
  // The same for field `key` of object `j` (at `path`); nothing if absent.
  template <class F>
  void forEach(const nlohmann::json& j, const char* key, const std::string& path, F&& f) const {
    if (const nlohmann::json* a = optional(j, key)) forEachIn(*a, jsonPath(path, key), f);
  }

  // A non-empty string.
  std::string string(const nlohmann::json& j, const std::string& path) const;
  // string() of field `key` of `j`: required, or nullopt when absent.
  std::string requiredString(const nlohmann::json& j, const char* key, const std::string& path) const;
  std::optional<std::string> optionalString(const nlohmann::json& j, const char* key, const std::string& path) const;
  // An integer in [min, max].
  std::int64_t integer(const nlohmann::json& j, const std::string& path, std::int64_t min, std::int64_t max) const;
  // A finite number; positive() > 0, nonNegative() >= 0.
  double number(const nlohmann::json& j, const std::string& path) const;
  double positive(const nlohmann::json& j, const std::string& path) const;
  double nonNegative(const nlohmann::json& j, const std::string& path) const;
  bool boolean(const nlohmann::json& j, const std::string& path) const;
  // An array of exactly `n` finite numbers.
  std::vector<double> numbers(const nlohmann::json& j, std::size_t n, const std::string& path) const;

 protected:
  // `path`, or the document's own name for the root.
  const std::string& at(const std::string& path) const { return path.empty() ? document_ : path; }

  std::string file_;
  std::string document_;
};

}  // namespace kvp
