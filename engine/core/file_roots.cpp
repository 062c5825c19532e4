#include "core/file_roots.h"

#include <algorithm>

namespace kvp {

bool insideRoots(const std::filesystem::path& canonical, const std::vector<std::string>& roots) {
  return std::any_of(roots.begin(), roots.end(), [&](const std::string& root) {
    const std::filesystem::path r(root);
    return std::mismatch(r.begin(), r.end(), canonical.begin(), canonical.end()).first == r.end();
  });
}

}  // namespace kvp
