#pragma once
// The HTTP layer of kvp-server: a small wrapper that hides cpp-httplib. It
// owns one route table, matches paths itself (so a known path with the wrong
// method is a 405 with an Allow header, not a 404), checks the bearer token,
// and turns every exception a handler lets out into error JSON. Nothing
// outside http.cpp includes httplib.h.

#include <atomic>
#include <chrono>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace kvp::server {

struct Request {
  std::string method;                         // "GET", "POST", ...
  std::string path;                           // as received, without the query
  std::string route;                          // the matched pattern, e.g. "/v1/plans/{id}"
  std::map<std::string, std::string> params;  // path parameters: {"id": "p-3"}
  std::multimap<std::string, std::string> query;
  std::string body;
  std::string remote;                                     // "addr:port"
  std::function<std::string(const std::string&)> header;  // "" when absent

  // A query parameter, or `fallback`.
  std::string queryValue(const std::string& key, const std::string& fallback = "") const;
};

struct Response {
  int status = 200;
  std::string body;
  std::string content_type = "application/json";
  std::map<std::string, std::string> headers;
  // A streamed body (Server-Sent Events) instead of `body`: called once on
  // the HTTP thread with `send`, which writes a piece to the client and
  // returns false once the client is gone; it returns when it is done (or
  // `send` failed). The response goes out chunked.
  using Send = std::function<bool(const std::string& piece)>;
  std::function<void(const Send& send)> stream;

  static Response json(int status, std::string body);
  static Response text(int status, std::string body, std::string content_type = "text/plain; charset=utf-8");
};

// A failure with its HTTP status and a stable code for the error JSON;
// handlers throw it for what is not a kvp::Error (auth, limits, routing).
class HttpError : public std::exception {
 public:
  HttpError(int status, std::string code, std::string message, std::string where_path = {})
      : status_(status), code_(std::move(code)), message_(std::move(message)), path_(std::move(where_path)) {}
  int status() const { return status_; }
  const std::string& code() const { return code_; }
  const std::string& message() const { return message_; }
  const std::string& path() const { return path_; }
  const char* what() const noexcept override { return message_.c_str(); }

 private:
  int status_;
  std::string code_;
  std::string message_;
  std::string path_;
};

// {"error": {"code", "message", "where"}}; `where` is null or an object with
// the known parts of {path, file, line, column}.
std::string errorJson(const std::string& code, const std::string& message, const std::string& path = {},
                      const std::string& file = {}, int line = 0, int column = 0);
// The response for whatever a handler threw (call inside a catch block).
Response responseForCurrentException();
// The HTTP status the server uses for a kvp::ErrorCode (docs/service.md).
int statusForErrorCode(int code);

using Handler = std::function<Response(const Request&)>;

struct Route {
  std::string method;
  std::string pattern;  // "/v1/plans/{id}": {name} matches one path segment
  Handler handler;
  bool public_route = false;  // answered without a bearer token
};

struct HttpOptions {
  std::string host = "127.0.0.1";
  int port = 8080;             // 0: any free port (see HttpServer::port)
  int threads = 8;             // HTTP threads kept ready
  int max_connections = 1024;  // connections served at once (one thread each); more wait to be accepted
  std::size_t max_body_bytes = std::size_t{8} << 20;
  std::string token;                                 // empty: no authentication
  std::string tls_cert, tls_key;                     // both set: HTTPS
  std::chrono::milliseconds request_timeout{30000};  // a request must arrive whole (headers and body) within this
};

// Called once per answered request (metrics, access log).
using RequestObserver = std::function<void(const Request&, const Response&, double millis)>;

class HttpServer {
 public:
  HttpServer(HttpOptions options, std::vector<Route> routes, RequestObserver observer);
  ~HttpServer();
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  // Binds the listening socket. @throws kvp::IoError if the address cannot be bound.
  void bind();
  // The bound port (after bind()).
  int port() const { return port_; }
  // Serves until stop(); returns when the listening loop has ended and the
  // requests in flight have been answered.
  void serve();
  // Stops accepting connections; safe from any thread (not from a signal
  // handler). Requests under way have `grace` to arrive and be answered;
  // idle keep-alive connections end at once.
  void stop(std::chrono::milliseconds grace = std::chrono::milliseconds(0));

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  int port_ = 0;
};

}  // namespace kvp::server
