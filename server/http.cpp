#include "server/http.h"

#include <httplib.h>
#include <spdlog/spdlog.h>

#include <sys/socket.h>

#include <charconv>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>

#include "core/error.h"
#include "core/log.h"
#include "server/http_connection.h"

namespace kvp::server {

using nlohmann::json;

std::string Request::queryValue(const std::string& key, const std::string& fallback) const {
  auto it = query.find(key);
  return it == query.end() ? fallback : it->second;
}

Response Response::json(int status, std::string body) {
  Response r;
  r.status = status;
  r.body = std::move(body);
  return r;
}

Response Response::text(int status, std::string body, std::string content_type) {
  Response r;
  r.status = status;
  r.body = std::move(body);
  r.content_type = std::move(content_type);
  return r;
}

std::string errorJson(const std::string& code, const std::string& message, const std::string& path,
                      const std::string& file, int line, int column) {
  json where = nullptr;
  if (!path.empty() || !file.empty() || line > 0) {
    where = json::object();
    if (!path.empty()) where["path"] = path;
    if (!file.empty()) where["file"] = file;
    if (line > 0) where["line"] = line;
    if (column > 0) where["column"] = column;
  }
  return json{{"error", {{"code", code}, {"message", message}, {"where", where}}}}.dump(-1, ' ', false,
                                                                                        json::error_handler_t::replace);
}

int statusForErrorCode(int code) {
  switch (static_cast<ErrorCode>(code)) {
    case ErrorCode::kParse: return 400;
    case ErrorCode::kValidation: return 400;
    case ErrorCode::kType: return 422;
    case ErrorCode::kUnsupported: return 422;
    case ErrorCode::kNotFound: return 404;
    case ErrorCode::kConflict: return 409;
    case ErrorCode::kIo: return 500;
    case ErrorCode::kInternal: return 500;
  }
  return 500;
}

Response responseForCurrentException() {
  try {
    throw;
  } catch (const HttpError& e) {
    return Response::json(e.status(), errorJson(e.code(), e.message(), e.path()));
  } catch (const Error& e) {
    const Location& w = e.where();
    int status = statusForErrorCode(static_cast<int>(e.code()));
    if (status >= 500) log()->error("request failed: {}", e.what());
    return Response::json(status, errorJson(toString(e.code()), e.message(), w.path, w.file, w.line, w.column));
  } catch (const std::bad_alloc&) {
    return Response::json(503, errorJson("unavailable", "out of memory"));
  } catch (const std::exception& e) {
    log()->error("request failed: {}", e.what());
    return Response::json(500, errorJson("internal", std::string("internal error: ") + e.what()));
  } catch (...) {
    return Response::json(500, errorJson("internal", "internal error"));
  }
}

namespace {

std::vector<std::string> splitPath(const std::string& path) {
  std::vector<std::string> out;
  std::size_t i = 0;
  while (i < path.size()) {
    if (path[i] == '/') {
      ++i;
      continue;
    }
    std::size_t j = path.find('/', i);
    if (j == std::string::npos) j = path.size();
    out.push_back(path.substr(i, j - i));
    i = j;
  }
  return out;
}

struct CompiledRoute {
  Route route;
  std::vector<std::string> segments;  // "{id}" for a parameter
};

bool match(const CompiledRoute& r, const std::vector<std::string>& segs, std::map<std::string, std::string>& params) {
  if (r.segments.size() != segs.size()) return false;
  std::map<std::string, std::string> out;
  for (std::size_t i = 0; i < segs.size(); ++i) {
    const std::string& s = r.segments[i];
    if (s.size() > 2 && s.front() == '{' && s.back() == '}') {
      if (segs[i].empty()) return false;
      out[s.substr(1, s.size() - 2)] = segs[i];
    } else if (s != segs[i]) {
      return false;
    }
  }
  params = std::move(out);
  return true;
}

// Constant-time comparison, so the token cannot be guessed byte by byte.
bool sameToken(const std::string& given, const std::string& expected) {
  if (given.size() != expected.size()) return false;
  unsigned char diff = 0;
  for (std::size_t i = 0; i < given.size(); ++i) diff |= static_cast<unsigned char>(given[i] ^ expected[i]);
  return diff == 0;
}

}  // namespace

struct HttpServer::Impl {
  HttpOptions options;
  std::vector<CompiledRoute> routes;
  RequestObserver observer;
  std::unique_ptr<GuardedServer> server;

  // A body that is not read is left on the connection: close it after the
  // answer.
  static bool hasBody(const httplib::Request& hreq) {
    return hreq.has_header("Transfer-Encoding") ||
           (hreq.has_header("Content-Length") && hreq.get_header_value("Content-Length") != "0");
  }

  Response tooLarge() const {
    return Response::json(413, errorJson("too_large", "the request body is larger than the server's limit (" +
                                                          std::to_string(options.max_body_bytes) + " bytes)"));
  }

  // The declared Content-Length: nullopt when there is none, -1 when it is
  // not a number.
  static std::optional<long long> declaredLength(const httplib::Request& hreq) {
    if (!hreq.has_header("Content-Length")) return std::nullopt;
    std::string declared = hreq.get_header_value("Content-Length");
    unsigned long long n = 0;
    auto [end, ec] = std::from_chars(declared.data(), declared.data() + declared.size(), n);
    if (ec != std::errc() || end != declared.data() + declared.size() || n > (1ull << 62)) return -1;
    return static_cast<long long>(n);
  }

  // A refused body up to this size is still read (and dropped) before the
  // answer: many clients (cpp-httplib's among them) stop at a write error
  // and never see an answer sent while they still write. Past it, the
  // answer comes at once and the connection closes.
  std::size_t drainCap() const { return 2 * options.max_body_bytes; }

  // Reads the body of a request whose route and token are good, keeping at
  // most max_body_bytes of it. A declared length past drainCap is refused
  // before a byte is read. `whole` says whether all of it was read.
  std::optional<Response> readBody(const httplib::Request& hreq, const httplib::ContentReader& reader,
                                   std::string& body, bool& whole) const {
    const std::size_t limit = options.max_body_bytes;
    whole = false;
    std::optional<long long> declared = declaredLength(hreq);
    if (declared && *declared < 0) {
      return Response::json(400, errorJson("bad_request", "Content-Length '" + hreq.get_header_value("Content-Length") +
                                                              "' is not a number"));
    }
    if (declared && static_cast<unsigned long long>(*declared) > drainCap()) return tooLarge();
    if (declared && static_cast<std::size_t>(*declared) <= limit) body.reserve(static_cast<std::size_t>(*declared));
    bool over = false;
    std::size_t seen = 0;
    bool read = reader([&](const char* data, std::size_t size) {
      seen += size;
      if (seen > drainCap()) return false;
      if (!over && body.size() + size <= limit) {
        body.append(data, size);
      } else {
        over = true;
        body.clear();
      }
      return true;
    });
    whole = read;
    if (over) return tooLarge();
    if (!read) {
      return Response::json(400, errorJson("bad_request",
                                           "the request body could not be read (cut short, or not "
                                           "all there within the request deadline)"));
    }
    return std::nullopt;
  }

  // Reads and drops the body of a refused request if it is no longer than
  // drainCap; true when it was read whole.
  bool drain(const httplib::Request& hreq, const httplib::ContentReader& reader) const {
    std::optional<long long> declared = declaredLength(hreq);
    if (declared && (*declared < 0 || static_cast<unsigned long long>(*declared) > drainCap())) return false;
    std::size_t seen = 0;
    return reader([&](const char*, std::size_t size) {
      seen += size;
      return seen <= drainCap();
    });
  }

  Response dispatch(const httplib::Request& hreq, Request& req, const httplib::ContentReader* reader, bool& body_read) {
    req.method = hreq.method == "HEAD" ? "GET" : hreq.method;
    req.path = hreq.path;
    if (!reader) {
      req.body = hreq.body;
      body_read = true;
    }
    req.remote = hreq.remote_addr + ":" + std::to_string(hreq.remote_port);
    for (const auto& [k, v] : hreq.params) req.query.emplace(k, v);
    req.header = [&hreq](const std::string& name) { return hreq.get_header_value(name); };
    std::vector<std::string> segs = splitPath(hreq.path);
    std::set<std::string> allowed;
    const CompiledRoute* found = nullptr;
    for (const auto& r : routes) {
      std::map<std::string, std::string> params;
      if (!match(r, segs, params)) continue;
      if (r.route.method == req.method) {
        found = &r;
        req.params = std::move(params);
        break;
      }
      allowed.insert(r.route.method);
    }
    if (!found) {
      if (!allowed.empty()) {
        std::string allow;
        for (const auto& m : allowed) allow += (allow.empty() ? "" : ", ") + m;
        req.route = "(wrong method)";
        Response r = Response::json(405, errorJson("method_not_allowed", req.method + " is not allowed on " + req.path +
                                                                             " (allowed: " + allow + ")"));
        r.headers["Allow"] = allow;
        return r;
      }
      req.route = "(unmatched)";
      return Response::json(404, errorJson("not_found", "no route " + req.method + " " + req.path));
    }
    req.route = found->route.pattern;
    if (!options.token.empty() && !found->route.public_route) {
      std::string auth = hreq.get_header_value("Authorization");
      const std::string prefix = "Bearer ";
      bool ok = auth.size() > prefix.size() && auth.compare(0, prefix.size(), prefix) == 0 &&
                sameToken(auth.substr(prefix.size()), options.token);
      if (!ok) {
        Response r = Response::json(
            401, errorJson("unauthorized", auth.empty() ? "this route needs 'Authorization: Bearer <token>'"
                                                        : "the bearer token is not valid"));
        r.headers["WWW-Authenticate"] = "Bearer realm=\"kvp\"";
        return r;
      }
    }
    if (reader) {
      auto refused = readBody(hreq, *reader, req.body, body_read);
      if (refused) return *refused;
    }
    try {
      return found->route.handler(req);
    } catch (...) {
      return responseForCurrentException();
    }
  }

  void handle(const httplib::Request& hreq, httplib::Response& hres, const httplib::ContentReader* reader) {
    auto start = std::chrono::steady_clock::now();
    Request req;
    Response res;
    bool body_read = false;
    try {
      res = dispatch(hreq, req, reader, body_read);
    } catch (...) {
      res = responseForCurrentException();
    }
    if (!body_read && reader && hasBody(hreq)) body_read = drain(hreq, *reader);
    if (!body_read && hasBody(hreq)) {
      closeAfterResponse();
      if (hreq.get_header_value("Connection") != "close") res.headers["Connection"] = "close";
    }
    write(res, hres);
    if (observer) {
      double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
      try {
        observer(req, res, ms);
      } catch (...) {
      }
    }
  }

  static void write(const Response& res, httplib::Response& hres) {
    hres.status = res.status;
    for (const auto& [k, v] : res.headers) hres.set_header(k, v);
    if (!res.stream) return hres.set_content(res.body, res.content_type);
    hres.set_chunked_content_provider(res.content_type, [stream = res.stream](std::size_t, httplib::DataSink& sink) {
      stream(
          [&sink](const std::string& piece) { return sink.is_writable() && sink.write(piece.data(), piece.size()); });
      sink.done();
      return true;
    });
  }
};

HttpServer::HttpServer(HttpOptions options, std::vector<Route> routes, RequestObserver observer)
    : impl_(std::make_unique<Impl>()) {
  impl_->options = std::move(options);
  impl_->observer = std::move(observer);
  for (auto& r : routes) impl_->routes.push_back({r, splitPath(r.pattern)});
}

HttpServer::~HttpServer() = default;

void HttpServer::bind() {
  Impl& m = *impl_;
  if (m.options.tls_cert.empty() != m.options.tls_key.empty()) {
    throw ValidationError("TLS needs both tls_cert and tls_key");
  }
  std::unique_ptr<TlsContext> tls;
  if (!m.options.tls_cert.empty()) tls = std::make_unique<TlsContext>(m.options.tls_cert, m.options.tls_key);
  ConnectionLimits limits;
  limits.request_deadline = m.options.request_timeout;
  // Headers, and the framing of a chunked body, on top of the body.
  limits.request_bytes = 2 * m.options.max_body_bytes + (std::size_t{1} << 20);
  m.server = std::make_unique<GuardedServer>(limits, std::move(tls));
  httplib::Server& s = *m.server;
  auto warm = static_cast<std::size_t>(std::max(1, m.options.threads));
  auto most = static_cast<std::size_t>(std::max(m.options.threads, m.options.max_connections));
  s.new_task_queue = [warm, most] { return new ElasticThreadPool(warm, most, std::chrono::seconds(30)); };
  // The methods with a body apply max_body_bytes themselves (readBody); this
  // bounds what httplib reads for the others, and must not stop readBody.
  s.set_payload_max_length(m.drainCap());
  s.set_write_timeout(m.options.request_timeout);
  s.set_keep_alive_max_count(1000);
  s.set_tcp_nodelay(true);  // no Nagle delay between the header and body writes
  // An idle keep-alive connection holds an HTTP thread, and shutdown waits
  // for it: keep the idle time short.
  s.set_keep_alive_timeout(2);
  // httplib listens with a backlog of 5 (compiled into the library): a burst
  // of connections overflows it, and a client whose handshake the kernel
  // dropped may send its request later than the server waits for it. Keep
  // the listening socket and listen again with a longer queue after binding.
  auto listen_fd = std::make_shared<int>(-1);
  s.set_socket_options([listen_fd](socket_t sock) {
    httplib::default_socket_options(sock);
    *listen_fd = static_cast<int>(sock);
  });
  // Methods with a body read it themselves, after the route and the token.
  auto h = [this](const httplib::Request& q, httplib::Response& r) { impl_->handle(q, r, nullptr); };
  auto hb = [this](const httplib::Request& q, httplib::Response& r, const httplib::ContentReader& reader) {
    impl_->handle(q, r, &reader);
  };
  s.Get(".*", h);
  s.Post(".*", hb);
  s.Put(".*", hb);
  s.Patch(".*", hb);
  s.Delete(".*", hb);
  s.Options(".*", h);
  // What httplib answers itself (a body over the limit, a request line it
  // cannot read) still gets error JSON.
  s.set_error_handler([](const httplib::Request&, httplib::Response& r) {
    if (!r.body.empty()) return;
    std::string code = r.status == 413 ? "too_large" : r.status == 404 ? "not_found" : "bad_request";
    std::string message = r.status == 413 ? "the request body is larger than the server's limit"
                                          : "the request could not be read (status " + std::to_string(r.status) + ")";
    r.set_content(errorJson(code, message), "application/json");
  });
  s.set_exception_handler([](const httplib::Request&, httplib::Response& r, std::exception_ptr) {
    r.status = 500;
    r.set_content(errorJson("internal", "internal error"), "application/json");
  });
  if (m.options.port == 0) {
    port_ = s.bind_to_any_port(m.options.host);
  } else {
    port_ = s.bind_to_port(m.options.host, m.options.port) ? m.options.port : -1;
  }
  if (port_ <= 0) {
    throw IoError("cannot listen on " + m.options.host + ":" + std::to_string(m.options.port));
  }
  if (*listen_fd >= 0) ::listen(*listen_fd, 1024);
}

void HttpServer::serve() {
  if (!impl_->server) bind();
  impl_->server->listen_after_bind();
}

void HttpServer::stop(std::chrono::milliseconds grace) {
  if (impl_->server) impl_->server->stopWithin(grace);
}

}  // namespace kvp::server
