#pragma once
// Request bodies and JSON answers of kvp-server's handlers. Bodies are read
// with the JSON reading kit (kvp/json_reader.h), so every route says the
// same things the same way: malformed JSON is a kvp::ParseError at
// "(body)":line:column; every other mistake is a kvp::ValidationError whose
// where.path is the JSON path in the body ("limits.max_nodes"), with no file;
// a mistake about the body as a whole ("expected an object") has no where.

#include <nlohmann/json.hpp>
#include <string>

#include "core/error.h"
#include "kvp/json_reader.h"
#include "server/http.h"

namespace kvp::server {

// The reader of request bodies (no file, the body itself has no path).
inline const SceneJsonReader kBodyReader{};

// The body of `request` as a JSON object (its fields are checked by the
// handler: kBodyReader.checkFields). @throws kvp::ParseError,
// kvp::ValidationError.
nlohmann::json parseBody(const Request& request);

// A JSON answer.
Response ok(const nlohmann::json& body, int status = 200);

// Throws an engine error about an object again, pointed into the request
// body: its path prefixed by `prefix` (the object's path in the body), its
// file dropped (the body has none).
[[noreturn]] void rethrowAt(const Error& e, const std::string& prefix);

}  // namespace kvp::server
