#pragma once
// ModelRoots: the folders (Config::model_roots) that every file a request
// names must lie in — domain and problem files, scene documents and what they
// refer to (URDFs, package paths, meshes). A path with '..', one that is
// absolute or relative and ends up outside every root, or a symbolic link
// leading out is refused (403) before anything is read; a domain name is
// resolved to a path and then confined exactly like a path. A file larger
// than the bound (kMaxModelFileBytes) is refused (413) without being read.
// The meshes a URDF names are confined as the URDF is read
// (SceneOptions::file_roots): one outside is a 400 at the robot's "urdf".

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace kvp::server {

class ModelRoots {
 public:
  // The largest model file a request may name: far above any real domain,
  // problem, URDF or mesh, and it keeps one request from making the server
  // read (per request, for a domain) hundreds of megabytes.
  static constexpr std::uintmax_t kMaxModelFileBytes = 64u << 20;

  // `roots`: absolute, canonical folders, at least one (server::finishConfig).
  explicit ModelRoots(std::vector<std::string> roots, std::uintmax_t max_file_bytes = kMaxModelFileBytes)
      : roots_(std::move(roots)), max_file_bytes_(max_file_bytes) {}

  // The first root: where a scene document's relative paths resolve by default.
  const std::string& first() const { return roots_.front(); }
  const std::vector<std::string>& all() const { return roots_; }

  // The canonical path of `written` (relative paths resolve against `base`;
  // symbolic links resolved) if it lies inside a model root and, if it is a
  // regular file, is at most max_file_bytes. @throws HttpError 400 (empty
  // path), 403 (outside), 413 (too large), with where.path `where`.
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
  // confine(written, base, where), if a regular file is there.
  std::optional<std::string> confinedFile(const std::string& written, const std::string& base,
                                          const std::string& where) const;
  // The text of confined file `path`, read up to max_file_bytes_ (it may
  // have grown since confine). @throws HttpError 413, kvp::IoError.
  std::string read(const std::string& path, const std::string& written, const std::string& where) const;
  // @throws HttpError 413 about `written`, which is `size` ("N bytes").
  [[noreturn]] void tooLarge(const std::string& written, const std::string& size, const std::string& where) const;

  std::vector<std::string> roots_;
  std::uintmax_t max_file_bytes_;
};

}  // namespace kvp::server
