#pragma once
// libkvpclient: a typed C++ client of kvp-server's HTTP/JSON API
// (api/openapi.yaml), one method per endpoint. A reply with an error status
// throws kvp::client::ApiError carrying the server's error JSON; a server
// that cannot be reached throws kvp::client::TransportError. Bodies the
// client does not model are nlohmann::json.
//
// A Client is not thread-safe; use one per thread (they are cheap).
//
// Programs using it should ignore SIGPIPE (kvpctl does): the HTTP library
// writes without MSG_NOSIGNAL, and a server that refuses a large body (413)
// and closes the connection while the request is still being written would
// otherwise end the program. The write then fails as a TransportError.

#include <cstdint>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>

namespace kvp::client {

// The server answered with a status >= 400: {"error": {"code", "message", "where"}}.
class ApiError : public std::runtime_error {
 public:
  ApiError(int status, nlohmann::json body);
  int status() const { return status_; }
  const std::string& code() const { return code_; }  // "validation", "not_found", ...
  const std::string& serverMessage() const { return message_; }
  const nlohmann::json& where() const { return where_; }  // null or {path, file, line, column}
  const nlohmann::json& body() const { return body_; }

 private:
  int status_;
  std::string code_, message_;
  nlohmann::json where_, body_;
};

// No answer: connection refused, timeout, TLS failure.
class TransportError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct ClientOptions {
  std::string token;       // sent as "Authorization: Bearer <token>" when set
  double timeout_s = 120;  // read timeout per request
  double connect_timeout_s = 5;
  bool verify_tls = true;  // https:// URLs: check the server certificate
};

// POST /v1/plan.
struct PlanRequest {
  std::string domain;                  // a domain name (NAME/ or domains/NAME/ in a model root), a path there, or text
  std::optional<std::string> problem;  // problem text or path; "scene" plans on the server's scene
  std::optional<std::string> goal;
  std::optional<std::string> stay_unless;  // scene plans: objects stay unless known this predicate
  std::map<std::string, double> prior;     // scene plans: chance a sensed atom (or predicate) is true
  std::string search = "auto";             // auto | dfs | bfs | best | world
  std::optional<std::int64_t> max_nodes, timeout_ms;
  std::optional<int> max_depth;
  bool wait = true;
  bool validate = true;

  nlohmann::json toJson() const;
};

// A plan as the server reports it.
struct PlanReply {
  std::string plan_id;
  std::string state;    // queued | running | done
  std::string status;   // solved | unsolvable | limit | cancelled | error ("" while not done)
  nlohmann::json body;  // the whole reply: plan, stats, motions, ...

  bool done() const { return state == "done"; }
  bool solved() const { return status == "solved"; }
  static PlanReply fromJson(nlohmann::json body);
};

// An execution as GET /v1/executions/{id} reports it (POST /v1/execute
// answers with execution_id, plan_id and state only).
struct ExecutionReply {
  std::string execution_id;
  std::string plan_id;
  std::string state;    // pending | running | succeeded | failed | cancelled
  std::string reason;   // why it failed or was cancelled
  nlohmann::json body;  // the whole reply: trace, sensed, replans, ...

  bool ended() const { return state != "pending" && state != "running" && !state.empty(); }
  bool succeeded() const { return state == "succeeded"; }
  static ExecutionReply fromJson(nlohmann::json body);
};

class Client {
 public:
  // `url`: "http://host:port" or "https://host:port".
  // @throws std::invalid_argument for a URL without scheme or host.
  explicit Client(const std::string& url, ClientOptions options = {});
  ~Client();
  Client(Client&&) noexcept;
  Client& operator=(Client&&) noexcept;

  nlohmann::json health();   // GET /v1/health
  nlohmann::json ready();    // GET /v1/ready (ApiError 503 while the scene loads)
  nlohmann::json version();  // GET /v1/version
  std::string metrics();     // GET /metrics (Prometheus text)

  nlohmann::json scene();  // GET /v1/scene: {version, name, scene}
  // PUT /v1/scene; relative paths in the document resolve against `base`, a
  // folder inside the server's model roots (empty: the first root).
  nlohmann::json putScene(const std::string& document_json, const std::string& base = "");
  nlohmann::json addObject(const nlohmann::json& object);                           // POST /v1/scene/objects
  nlohmann::json patchObject(const std::string& id, const nlohmann::json& change);  // PATCH /v1/scene/objects/{id}
  nlohmann::json deleteObject(const std::string& id);                               // DELETE /v1/scene/objects/{id}

  PlanReply plan(const PlanRequest& request);  // POST /v1/plan
  PlanReply getPlan(const std::string& id);    // GET /v1/plans/{id}
  // GET /v1/plans/{id}?format=text|dot
  std::string getPlanText(const std::string& id, const std::string& format = "text");
  // Polls getPlan until the plan is done or `timeout_s` passes (then returns the last reply).
  PlanReply waitPlan(const std::string& id, double timeout_s = 60, double poll_s = 0.02);
  bool cancelPlan(const std::string& id);  // DELETE /v1/plans/{id}: true if it was still running

  nlohmann::json check(const nlohmann::json& query);  // POST /v1/check
  nlohmann::json reachable(const std::string& location, const std::string& manipulator);

  // Executions on the robots over DDS (docs/dds.md). A server without a DDS
  // domain answers each with ApiError 409.
  // POST /v1/execute: starts a solved scene plan; `speed` in (0, 1000] (the
  // server's default 1 when unset). @throws std::invalid_argument for a
  // speed out of range (not sent).
  ExecutionReply execute(const std::string& plan_id, std::optional<double> speed = std::nullopt);
  ExecutionReply execution(const std::string& id);  // GET /v1/executions/{id}
  // Polls execution() until it has ended or `timeout_s` passes (then returns the last reply).
  ExecutionReply waitExecution(const std::string& id, double timeout_s = 600, double poll_s = 0.1);
  nlohmann::json cancelExecution(const std::string& id);  // POST /v1/executions/{id}/cancel
  // POST /v1/sense: a value for `fluent` ("isEmptyBottle(bottle0)"), e.g.
  // "true"/"false". @throws std::invalid_argument for an empty fluent or value.
  nlohmann::json sense(const std::string& execution_id, const std::string& fluent, const std::string& value);
  nlohmann::json robots();  // GET /v1/robots
  // POST /v1/robots/home: brings every arm that is not home there (after a
  // failed or cancelled execution an arm may have stopped between places):
  // {execution_id, state, moving, unmoved}, execution_id null when all are
  // home. Same @throws as execute().
  nlohmann::json home(std::optional<double> speed = std::nullopt);
  // POST /v1/robots/{robot}/move: the robot's arms to `joints` (joint name ->
  // position; joints not named stay), planned from its live joint state.
  // Answers as home(). @throws std::invalid_argument for no joints, a value
  // that is not finite or a speed out of range (not sent).
  nlohmann::json move(const std::string& robot, const std::map<std::string, double>& joints,
                      std::optional<double> speed = std::nullopt);
  nlohmann::json knowledge();  // GET /v1/knowledge

  // Any request, for what the typed methods do not cover: returns (status,
  // body) without throwing ApiError. @throws TransportError.
  std::pair<int, std::string> raw(const std::string& method, const std::string& path, const std::string& body = "",
                                  const std::string& content_type = "application/json");

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  nlohmann::json call(const std::string& method, const std::string& path, const std::string& body = "");
};

}  // namespace kvp::client
