#include "kvp/version.h"

namespace kvp {

const char* versionString() { return "0.1.0"; }

}  // namespace kvp
