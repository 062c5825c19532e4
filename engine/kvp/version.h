#pragma once
// KVP's version, for `kvp --version`, logs and GET /v1/version.

namespace kvp {

// "MAJOR.MINOR.PATCH".
const char* versionString();

}  // namespace kvp
