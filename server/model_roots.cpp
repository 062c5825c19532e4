#include "server/model_roots.h"

#include <cctype>
#include <filesystem>
#include <fstream>

#include "core/error.h"
#include "core/file_roots.h"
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
  if (!insideRoots(canon, roots_))
    throw HttpError(403, "forbidden", "'" + written + "' is outside the server's model roots", where);
  if (fs::is_regular_file(canon, ec)) {
    const std::uintmax_t size = fs::file_size(canon, ec);
    if (!ec && size > max_file_bytes_) tooLarge(written, std::to_string(size) + " bytes", where);
  }
  return canon.string();
}

void ModelRoots::tooLarge(const std::string& written, const std::string& size, const std::string& where) const {
  throw HttpError(413, "too_large",
                  "'" + written + "' (" + size + ") is larger than the server's limit for model files (" +
                      std::to_string(max_file_bytes_) + " bytes)",
                  where);
}

std::optional<std::string> ModelRoots::confinedFile(const std::string& written, const std::string& base,
                                                    const std::string& where) const {
  std::string path = confine(written, base, where);
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return std::nullopt;
  return path;
}

std::string ModelRoots::read(const std::string& path, const std::string& written, const std::string& where) const {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError("cannot read '" + written + "'", Location{{}, 0, 0, where});
  std::string text;
  std::vector<char> chunk(1 << 16);
  while (in) {
    in.read(chunk.data(), static_cast<std::streamsize>(chunk.size()));
    text.append(chunk.data(), static_cast<std::size_t>(in.gcount()));
    if (text.size() > max_file_bytes_)
      tooLarge(written, "more than " + std::to_string(max_file_bytes_) + " bytes", where);
  }
  if (in.bad()) throw IoError("cannot read '" + written + "'", Location{{}, 0, 0, where});
  return text;
}

std::pair<std::string, std::string> ModelRoots::resolveText(const std::string& value, const std::string& field_name,
                                                            bool is_problem) const {
  bool inline_text = value.find_first_of(" \t\r\n") != std::string::npos;
  if (inline_text) return {value, field_name};
  if (!is_problem && isName(value)) return resolveDomainName(value, field_name);
  for (const auto& root : roots_) {
    if (auto path = confinedFile(value, root, field_name)) return {read(*path, value, field_name), value};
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
  // Each candidate is confined as a path would be (canonical, inside a
  // root, not too large) before anything is known about it.
  for (const auto& root : roots_) {
    std::vector<std::string> found;
    for (const std::string& candidate : {"domains/" + name + "/domain.kvp", name + "/domain.kvp"}) {
      if (auto path = confinedFile(candidate, root, field_name)) found.push_back(*path);
    }
    if (found.size() > 1) {
      throw ValidationError(
          "domain name '" + name + "' is ambiguous: both " + found[0] + " and " + found[1] + " exist (give a path)",
          Location{{}, 0, 0, field_name});
    }
    if (!found.empty()) return {read(found[0], name, field_name), name};
  }
  throw NotFoundError("domain '" + name +
                          "' is neither text nor a file in the model roots (a name looks for domains/NAME/domain.kvp "
                          "and NAME/domain.kvp)",
                      Location{{}, 0, 0, field_name});
}

}  // namespace kvp::server
