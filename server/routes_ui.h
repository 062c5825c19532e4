#pragma once
// The viewer's files (ui/, installed into share/kvp/ui of the build or
// install tree), served by kvp-server itself under /ui/:
//   GET /ui (and /ui/)       -> index.html (its links are absolute, /ui/...)
//   GET /ui/{file}, /ui/vendor/{file}
// The folder is Config::ui_dir (default: ../share/kvp/ui next to the
// kvp-server binary). Only names of letters, digits, '.', '-' and '_' are
// served (no path walks out of the folder); types by extension. When the
// folder has no index.html, /ui/ answers 404 with a page that says how to
// build the viewer, never a blank page. Public like /v1/health: the page
// itself holds no data (it asks the API, with the token it is given).

#include <string>

#include "server/http.h"

namespace kvp::server {

class UiRoutes {
 public:
  explicit UiRoutes(std::string folder) : folder_(std::move(folder)) {}

  Response index(const Request& request);  // GET /ui
  Response file(const Request& request);   // GET /ui/{file}, /ui/vendor/{file}

  const std::string& folder() const { return folder_; }

 private:
  Response serve(const std::string& relative) const;
  std::string folder_;
};

// The default viewer folder: share/kvp/ui beside the running binary's bin/.
std::string defaultUiFolder();

}  // namespace kvp::server
