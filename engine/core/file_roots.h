#pragma once
// Folders that files must lie in. A server confines every file a request
// names (and every file those files name, such as a URDF's meshes) to its
// model roots; a path is inside a root when, with its symbolic links
// resolved, the root's components are a prefix of its own.

#include <filesystem>
#include <string>
#include <vector>

namespace kvp {

// Whether canonical path `canonical` lies in (or is) one of the canonical
// folders `roots`.
bool insideRoots(const std::filesystem::path& canonical, const std::vector<std::string>& roots);

}  // namespace kvp
