#pragma once
// ModelRoots: the folders (Config::model_roots) that every file a request
// names must lie in — domain and problem files, scene documents and what they
// refer to (URDFs, package paths, meshes). A path with '..', one that is
// absolute or relative and ends up outside every root, or a symbolic link
// leading out is refused (403) before anything is read.

#include <string>
#include <utility>
#include <vector>

namespace kvp::server {

class ModelRoots {
 public:
  // `roots`: absolute, canonical folders, at least one (server::finishConfig).
  explicit ModelRoots(std::vector<std::string> roots) : roots_(std::move(roots)) {}

  // The first root: where a scene document's relative paths resolve by default.
  const std::string& first() const { return roots_.front(); }

  // The canonical path of `written` (relative paths resolve against `base`)
  // if it lies inside a model root. @throws HttpError 400 (empty path),
  // 403 (otherwise), with where.path `where`.
  std::string confine(const std::string& written, const std::string& base, const std::string& where) const;

  // A domain or problem field of POST /v1/plan as {text, name for errors}:
  // inline text (anything with white space; named by `field`), a domain name
  // (<root>/domains/NAME/domain.kvp, or <root>/NAME/domain.kvp beside a
  // model's scene; both is a ValidationError), or a path inside the model
  // roots (named as written). @throws what confine throws;
  // kvp::NotFoundError at `field` when no such file exists.
  std::pair<std::string, std::string> resolveText(const std::string& value, const std::string& field,
                                                  bool is_problem) const;

 private:
  std::pair<std::string, std::string> resolveDomainName(const std::string& name, const std::string& field) const;

  std::vector<std::string> roots_;
};

}  // namespace kvp::server
