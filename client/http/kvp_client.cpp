#include "kvp_client.h"

#include <httplib.h>

#include <chrono>
#include <cmath>
#include <thread>

#include "core/error.h"
#include "core/json_reader.h"

namespace kvp::client {

using nlohmann::json;

namespace {

// A reply's body through the one JSON reader (kvp::parseJson: nesting and
// numbers bounded), so that a broken or hostile server cannot crash the
// client. @throws kvp::ParseError.
json parseReply(const std::string& text) { return kvp::parseJson(text, "(reply)"); }

// An error reply's body, or a discarded value if it is not JSON.
json errorReply(const std::string& text) {
  try {
    return parseReply(text);
  } catch (const kvp::ParseError&) {
    return json(json::value_t::discarded);
  }
}

std::string describe(int status, const json& body) {
  std::string out = "HTTP " + std::to_string(status);
  if (body.is_object() && body.contains("error") && body["error"].is_object()) {
    const json& e = body["error"];
    if (e.contains("code") && e["code"].is_string()) out += " " + e["code"].get<std::string>();
    if (e.contains("where") && e["where"].is_object()) {
      const json& w = e["where"];
      std::string at;
      if (w.contains("path")) at = w["path"].get<std::string>();
      if (w.contains("line")) at += ":" + std::to_string(w["line"].get<int>());
      if (w.contains("column")) at += ":" + std::to_string(w["column"].get<int>());
      if (!at.empty()) out += " at " + at;
    }
    if (e.contains("message") && e["message"].is_string()) out += ": " + e["message"].get<std::string>();
  }
  return out;
}

// Calls `get` every `poll_s` until `done` holds of its reply or `timeout_s`
// has passed; the last reply.
template <class Get, class Done>
auto pollUntil(Get get, Done done, double timeout_s, double poll_s) {
  auto end = std::chrono::steady_clock::now() + std::chrono::microseconds(static_cast<std::int64_t>(timeout_s * 1e6));
  for (;;) {
    auto r = get();
    if (done(r) || std::chrono::steady_clock::now() >= end) return r;
    std::this_thread::sleep_for(std::chrono::microseconds(static_cast<std::int64_t>(poll_s * 1e6)));
  }
}

std::string percentEncode(const std::string& s) {
  static const char* hex = "0123456789ABCDEF";
  std::string out;
  for (unsigned char c : s) {
    if (std::isalnum(c) || c == '-' || c == '_' || c == '.' || c == '~') {
      out += static_cast<char>(c);
    } else {
      out += '%';
      out += hex[c >> 4];
      out += hex[c & 15];
    }
  }
  return out;
}

}  // namespace

ApiError::ApiError(int status, json body)
    : std::runtime_error(describe(status, body)), status_(status), body_(std::move(body)) {
  if (body_.is_object() && body_.contains("error") && body_["error"].is_object()) {
    const json& e = body_["error"];
    code_ = e.value("code", "");
    message_ = e.value("message", "");
    where_ = e.contains("where") ? e["where"] : json(nullptr);
  }
}

json PlanRequest::toJson() const {
  json j{{"domain", domain}, {"search", search}, {"wait", wait}, {"validate", validate}};
  if (problem) j["problem"] = *problem;
  if (goal) j["goal"] = *goal;
  if (stay_unless) j["stay_unless"] = *stay_unless;
  if (!prior.empty()) j["prior"] = prior;
  json limits = json::object();
  if (max_nodes) limits["max_nodes"] = *max_nodes;
  if (timeout_ms) limits["timeout_ms"] = *timeout_ms;
  if (max_depth) limits["max_depth"] = *max_depth;
  if (!limits.empty()) j["limits"] = limits;
  return j;
}

PlanReply PlanReply::fromJson(json body) {
  PlanReply r;
  r.plan_id = body.value("plan_id", "");
  r.state = body.value("state", "");
  if (body.contains("status") && body["status"].is_string()) r.status = body["status"].get<std::string>();
  r.body = std::move(body);
  return r;
}

ExecutionReply ExecutionReply::fromJson(json body) {
  ExecutionReply r;
  r.execution_id = body.value("execution_id", "");
  r.plan_id = body.value("plan_id", "");
  r.state = body.value("state", "");
  if (body.contains("reason") && body["reason"].is_string()) r.reason = body["reason"].get<std::string>();
  r.body = std::move(body);
  return r;
}

struct Client::Impl {
  std::unique_ptr<httplib::Client> http;
  ClientOptions options;
};

Client::Client(const std::string& url, ClientOptions options) : impl_(std::make_unique<Impl>()) {
  if (url.rfind("http://", 0) != 0 && url.rfind("https://", 0) != 0) {
    throw std::invalid_argument("server URL '" + url + "' must start with http:// or https://");
  }
  std::string base = url;
  while (!base.empty() && base.back() == '/') base.pop_back();
  impl_->options = options;
  impl_->http = std::make_unique<httplib::Client>(base);
  if (!impl_->http->is_valid()) throw std::invalid_argument("cannot use server URL '" + url + "'");
  auto secs = [](double s) { return std::chrono::microseconds(static_cast<std::int64_t>(s * 1e6)); };
  impl_->http->set_connection_timeout(secs(options.connect_timeout_s));
  impl_->http->set_read_timeout(secs(options.timeout_s));
  impl_->http->set_write_timeout(secs(options.timeout_s));
  impl_->http->set_keep_alive(true);
  impl_->http->set_tcp_nodelay(true);
  impl_->http->enable_server_certificate_verification(options.verify_tls);
  if (!options.token.empty()) impl_->http->set_bearer_token_auth(options.token.c_str());
}

Client::~Client() = default;
Client::Client(Client&&) noexcept = default;
Client& Client::operator=(Client&&) noexcept = default;

std::pair<int, std::string> Client::raw(const std::string& method, const std::string& path, const std::string& body,
                                        const std::string& content_type) {
  httplib::Client& c = *impl_->http;
  auto send = [&]() -> httplib::Result {
    if (method == "GET") return c.Get(path.c_str());
    if (method == "POST") return c.Post(path.c_str(), body, content_type.c_str());
    if (method == "PUT") return c.Put(path.c_str(), body, content_type.c_str());
    if (method == "PATCH") return c.Patch(path.c_str(), body, content_type.c_str());
    if (method == "DELETE") return c.Delete(path.c_str());
    throw std::invalid_argument("unsupported method " + method);
  };
  httplib::Result res = send();
  if (!res) throw TransportError("cannot reach the server: " + httplib::to_string(res.error()));
  return {res->status, res->body};
}

json Client::call(const std::string& method, const std::string& path, const std::string& body) {
  auto [status, text] = raw(method, path, body);
  json j;
  try {
    j = text.empty() ? json(nullptr) : parseReply(text);
  } catch (const kvp::ParseError&) {
    if (status >= 400) throw ApiError(status, json{{"error", {{"code", "http"}, {"message", text}}}});
    throw TransportError("the server's reply to " + method + " " + path + " is not JSON");
  }
  if (status >= 400) throw ApiError(status, j);
  return j;
}

json Client::health() { return call("GET", "/v1/health"); }
json Client::ready() { return call("GET", "/v1/ready"); }
json Client::version() { return call("GET", "/v1/version"); }

std::string Client::metrics() {
  auto [status, text] = raw("GET", "/metrics");
  if (status >= 400) throw ApiError(status, errorReply(text));
  return text;
}

json Client::scene() { return call("GET", "/v1/scene"); }

json Client::putScene(const std::string& document_json, const std::string& base) {
  return call("PUT", base.empty() ? "/v1/scene" : "/v1/scene?base=" + percentEncode(base), document_json);
}

json Client::addObject(const json& object) { return call("POST", "/v1/scene/objects", object.dump()); }

json Client::patchObject(const std::string& id, const json& change) {
  return call("PATCH", "/v1/scene/objects/" + percentEncode(id), change.dump());
}

json Client::deleteObject(const std::string& id) { return call("DELETE", "/v1/scene/objects/" + percentEncode(id)); }

PlanReply Client::plan(const PlanRequest& request) {
  return PlanReply::fromJson(call("POST", "/v1/plan", request.toJson().dump()));
}

PlanReply Client::getPlan(const std::string& id) {
  return PlanReply::fromJson(call("GET", "/v1/plans/" + percentEncode(id)));
}

std::string Client::getPlanText(const std::string& id, const std::string& format) {
  auto [status, text] = raw("GET", "/v1/plans/" + percentEncode(id) + "?format=" + percentEncode(format));
  if (status >= 400) throw ApiError(status, errorReply(text));
  return text;
}

PlanReply Client::waitPlan(const std::string& id, double timeout_s, double poll_s) {
  return pollUntil([&] { return getPlan(id); }, [](const PlanReply& r) { return r.done(); }, timeout_s, poll_s);
}

bool Client::cancelPlan(const std::string& id) {
  return call("DELETE", "/v1/plans/" + percentEncode(id)).value("cancelled", false);
}

json Client::check(const json& query) { return call("POST", "/v1/check", query.dump()); }

json Client::reachable(const std::string& location, const std::string& manipulator) {
  return check(json{{"query", "reachable"}, {"location", location}, {"manipulator", manipulator}});
}

namespace {
// Sets body["speed"]. @throws std::invalid_argument out of (0, 1000].
void setSpeed(json& body, std::optional<double> speed) {
  if (!speed) return;
  if (!std::isfinite(*speed) || *speed <= 0.0 || *speed > 1000.0)
    throw std::invalid_argument("speed " + std::to_string(*speed) + ": must be in (0, 1000]");
  body["speed"] = *speed;
}
}  // namespace

ExecutionReply Client::execute(const std::string& plan_id, std::optional<double> speed) {
  json body{{"plan_id", plan_id}};
  setSpeed(body, speed);
  return ExecutionReply::fromJson(call("POST", "/v1/execute", body.dump()));
}

json Client::home(std::optional<double> speed) {
  json body = json::object();
  setSpeed(body, speed);
  return call("POST", "/v1/robots/home", body.dump());
}

json Client::move(const std::string& robot, const std::map<std::string, double>& joints, std::optional<double> speed) {
  if (joints.empty()) throw std::invalid_argument("move: no joint to move");
  json body{{"joints", json::object()}};
  for (const auto& [name, value] : joints) {
    if (!std::isfinite(value)) throw std::invalid_argument("move: joint " + name + " is not finite");
    body["joints"][name] = value;
  }
  setSpeed(body, speed);
  return call("POST", "/v1/robots/" + percentEncode(robot) + "/move", body.dump());
}

ExecutionReply Client::execution(const std::string& id) {
  return ExecutionReply::fromJson(call("GET", "/v1/executions/" + percentEncode(id)));
}

ExecutionReply Client::waitExecution(const std::string& id, double timeout_s, double poll_s) {
  return pollUntil([&] { return execution(id); }, [](const ExecutionReply& r) { return r.ended(); }, timeout_s, poll_s);
}

json Client::cancelExecution(const std::string& id) {
  return call("POST", "/v1/executions/" + percentEncode(id) + "/cancel");
}

json Client::sense(const std::string& execution_id, const std::string& fluent, const std::string& value) {
  if (fluent.empty()) throw std::invalid_argument("sense: the fluent is empty");
  if (value.empty()) throw std::invalid_argument("sense: the value is empty");
  return call("POST", "/v1/sense", json{{"execution_id", execution_id}, {"fluent", fluent}, {"value", value}}.dump());
}

json Client::robots() { return call("GET", "/v1/robots"); }
json Client::knowledge() { return call("GET", "/v1/knowledge"); }

}  // namespace kvp::client
