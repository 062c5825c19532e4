#include "server/model_roots.h"

#include <algorithm>
#include <cctype>
#include <filesystem>

#include "core/error.h"
#include "knowledge/parser.h"
#include "server/http.h"

namespace kvp::server {

namespace fs = std::filesystem;

namespace {

// A domain name: letters, digits, '_' and '-', at most 128 characters.
bool isName(const std::string& s) {
  if (s.empty() || s.size() > 128) return false;
  for (char c : s) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-')) return false;
  }
  return true;
}

}  // namespace

std::string ModelRoots::confine(const std::string& written, const std::string& base, const std::string& where) const {
  if (written.empty() || written.find('\0') != std::string::npos) {
    throw HttpError(400, "validation", "expected a non-empty path", where);
  }
  fs::path p(written);
  for (const auto& part : p) {
    if (part == "..") throw HttpError(403, "forbidden", "'" + written + "': paths may not contain '..'", where);
  }
  if (p.is_relative()) p = fs::path(base) / p;
  std::error_code ec;
  fs::path canon = fs::weakly_canonical(p, ec);  // resolves symbolic links of the part that exists
  if (ec) throw HttpError(403, "forbidden", "'" + written + "' cannot be resolved", where);
  for (const auto& root : roots_) {
    auto r = fs::path(root);
    auto mismatch = std::mismatch(r.begin(), r.end(), canon.begin(), canon.end());
    if (mismatch.first == r.end()) return canon.string();
  }
  throw HttpError(403, "forbidden", "'" + written + "' is outside the server's model roots", where);
}

std::pair<std::string, std::string> ModelRoots::resolveText(const std::string& value, const std::string& field_name,
                                                            bool is_problem) const {
  bool inline_text = value.find_first_of(" \t\r\n") != std::string::npos;
  if (inline_text) return {value, field_name};
  if (!is_problem && isName(value)) return resolveDomainName(value, field_name);
  for (const auto& root : roots_) {
    const std::string path = confine(value, root, field_name);
    std::error_code ec;
    if (fs::is_regular_file(path, ec)) return {knowledge::readTextFile(path), value};
  }
  throw NotFoundError(std::string(is_problem ? "problem" : "domain") + " '" + value +
                          "' is neither text nor a file in the model roots" +
                          (is_problem ? "" : " (a name looks for domains/NAME/domain.kvp and NAME/domain.kvp)"),
                      Location{{}, 0, 0, field_name});
}

std::pair<std::string, std::string> ModelRoots::resolveDomainName(const std::string& name,
                                                                  const std::string& field_name) const {
  // In the first root that has it: a domain of the collection
  // (domains/NAME/domain.kvp) or the domain of a model folder with its
  // scene (NAME/domain.kvp). One name has one meaning: both is an error.
  for (const auto& root : roots_) {
    std::vector<std::string> found;
    for (const std::string& candidate : {"domains/" + name + "/domain.kvp", name + "/domain.kvp"}) {
      std::error_code ec;
      if (!fs::is_regular_file(fs::path(root) / candidate, ec)) continue;
      found.push_back(confine(candidate, root, field_name));  // a link out of the root is refused
    }
    if (found.size() > 1) {
      throw ValidationError(
          "domain name '" + name + "' is ambiguous: both " + found[0] + " and " + found[1] + " exist (give a path)",
          Location{{}, 0, 0, field_name});
    }
    if (!found.empty()) return {knowledge::readTextFile(found[0]), name};
  }
  throw NotFoundError("domain '" + name +
                          "' is neither text nor a file in the model roots (a name looks for domains/NAME/domain.kvp "
                          "and NAME/domain.kvp)",
                      Location{{}, 0, 0, field_name});
}

}  // namespace kvp::server
