#pragma once
// How an error message names the kind of a JSON value ("a string"), for the
// JSON reading kit (kvp/json_reader.h) that scene files and kvp-server's
// request bodies share. Header-only and inline: only code that reads JSON
// itself includes it (kvp_kvp keeps nlohmann_json private, so a user of this
// header links nlohmann_json on its own).

#include <nlohmann/json.hpp>

namespace kvp {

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

}  // namespace kvp
