#include "core/ros2_name.h"

#include <cctype>

namespace kvp {

std::optional<std::string> ros2NameProblem(const std::string& name, bool absolute) {
  if (name.empty()) return "empty";
  if (name.size() > 255) return "longer than 255 characters";
  if (absolute && name.front() != '/') return "not absolute (it must start with '/')";
  if (name == "/") return std::nullopt;  // the root namespace
  if (name.back() == '/') return "ends with '/'";
  if (name.find("//") != std::string::npos) return "has an empty token ('//')";
  if (name.find("__") != std::string::npos) return "has '__' (reserved by ROS 2)";
  bool token_start = true;
  for (std::size_t i = 0; i < name.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(name[i]);
    if (c == '/') {
      token_start = true;
      continue;
    }
    if (!std::isalnum(c) && c != '_')
      return "has '" + std::string(1, name[i]) + "' at " + std::to_string(i) + " (letters, digits, '_' and '/' only)";
    if (token_start && std::isdigit(c)) return "has a token starting with a digit at " + std::to_string(i);
    token_start = false;
  }
  return std::nullopt;
}

std::string ros2Resolve(const std::string& ns, const std::string& name) {
  if (!name.empty() && name.front() == '/') return name;
  if (ns.empty() || ns == "/") return "/" + name;
  return ns + "/" + name;
}

}  // namespace kvp
