#include "server/routes_ui.h"

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

namespace kvp::server {

namespace {

std::string typeOf(const std::string& name) {
  const std::string ext = std::filesystem::path(name).extension().string();
  if (ext == ".html") return "text/html; charset=utf-8";
  if (ext == ".js" || ext == ".mjs") return "text/javascript; charset=utf-8";
  if (ext == ".css") return "text/css; charset=utf-8";
  if (ext == ".svg") return "image/svg+xml";
  if (ext == ".png") return "image/png";
  if (ext == ".json") return "application/json";
  return "application/octet-stream";
}

bool safeName(const std::string& name) {
  if (name.empty() || name.size() > 128 || name.front() == '.') return false;
  for (char c : name)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '.' && c != '-' && c != '_') return false;
  return true;
}

const char* kMissing = R"(<!doctype html>
<html><head><meta charset="utf-8"><title>KVP viewer not installed</title></head>
<body style="font-family: sans-serif; margin: 2em">
<h1>The KVP viewer is not installed here</h1>
<p>kvp-server looked for it in <code>%s</code> and found no <code>index.html</code>.</p>
<p>Build it with the project (<code>cmake --build</code> copies <code>ui/</code> into
<code>share/kvp/ui</code> of the build tree; <code>deploy/setup.sh</code> fetches three.js for the 3D view),
or point <code>--ui-dir</code> at it. The API itself is unaffected: <a href="/v1/health">/v1/health</a>.</p>
</body></html>
)";

}  // namespace

std::string defaultUiFolder() {
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) return "share/kvp/ui";
  return (exe.parent_path().parent_path() / "share" / "kvp" / "ui").string();
}

Response UiRoutes::index(const Request&) {
  try {
    return serve("index.html");
  } catch (const HttpError&) {
    std::string page = kMissing;
    page.replace(page.find("%s"), 2, folder_);
    return Response::text(404, page, "text/html; charset=utf-8");
  }
}

Response UiRoutes::file(const Request& req) {
  const std::string& name = req.params.at("file");
  if (!safeName(name)) throw HttpError(404, "not_found", "no viewer file '" + name.substr(0, 64) + "'");
  const bool vendor = req.route.find("/vendor/") != std::string::npos;
  return serve(vendor ? "vendor/" + name : name);
}

Response UiRoutes::serve(const std::string& relative) const {
  const std::filesystem::path path = std::filesystem::path(folder_) / relative;
  std::ifstream in(path, std::ios::binary);
  if (!in) throw HttpError(404, "not_found", "no viewer file '" + relative + "' in " + folder_);
  std::ostringstream body;
  body << in.rdbuf();
  Response r = Response::text(200, body.str(), typeOf(relative));
  r.headers["Cache-Control"] = "no-cache";
  return r;
}

}  // namespace kvp::server
