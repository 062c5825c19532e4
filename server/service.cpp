#include "server/service.h"

#include <spdlog/spdlog.h>

#include <Eigen/Geometry>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <sstream>

#include "core/error.h"
#include "core/log.h"
#include "core/timing.h"
#include "knowledge/parser.h"
#include "knowledge/report.h"
#include "knowledge/search/search.h"
#include "knowledge/task.h"
#include "knowledge/validate.h"
#include "kvp/scene.h"
#include "kvp/scene_edit.h"
#include "kvp/session.h"
#include "kvp/version.h"
#include "server/request_body.h"
#include "server/routes_execution.h"

namespace kvp::server {

namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

namespace {

bool isName(const std::string& s) {
  if (s.empty() || s.size() > 128) return false;
  for (char c : s) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-')) return false;
  }
  return true;
}

}  // namespace

// --- state ------------------------------------------------------------------

struct Service::SceneState {
  std::shared_ptr<const Scene> scene;
  std::shared_ptr<const Session> session;
};

struct PlanJob {
  std::string id;
  std::atomic<bool> cancel{false};
  enum class State { kQueued, kRunning, kDone } state = State::kQueued;  // guarded by Service::plans_mutex_
  std::function<void(PlanJob&)> work;                                    // fills the fields below
  // Results (written by the worker before state becomes kDone).
  int http_status = 200;
  std::string body;  // the response JSON without plan_id and state
  std::string status;
  std::optional<knowledge::Plan> plan;
  std::shared_ptr<const Scene> scene;                 // a solved scene plan: its snapshot (POST /v1/execute)
  std::shared_ptr<const ScenePlanResult> scene_plan;  // and its motions
  std::shared_ptr<const knowledge::Domain> domain;    // and for replanning: its domain
  ScenePlanRequest scene_request;                     // and request
  Clock::time_point created = Clock::now();
};

namespace {

const char* stateName(PlanJob::State s) {
  switch (s) {
    case PlanJob::State::kQueued: return "queued";
    case PlanJob::State::kRunning: return "running";
    case PlanJob::State::kDone: return "done";
  }
  return "done";
}

// {"plan_id", "state", ...body}: the body is a JSON object text.
std::string withId(const PlanJob& job, PlanJob::State state, const std::string& body) {
  std::string head = "{\"plan_id\":" + json(job.id).dump() + ",\"state\":\"" + stateName(state) + "\"";
  std::size_t open = body.find('{');
  if (open == std::string::npos) return head + "}";
  std::string rest = body.substr(open + 1);
  std::size_t first = rest.find_first_not_of(" \n\r\t");
  if (first == std::string::npos || rest[first] == '}') return head + "}";
  return head + "," + rest;
}

}  // namespace

Service::Service(Config config) : config_(std::move(config)) {
  for (int i = 0; i < config_.plan_threads; ++i) workers_.emplace_back([this] { workerLoop(); });
  execution_ = makeExecutionRoutes();
}

Service::~Service() {
  execution_.reset();  // stops a running execution and the DDS bridge first
  {
    std::lock_guard<std::mutex> lock(plans_mutex_);
    stopping_ = true;
    for (auto& j : plans_) j->cancel = true;
  }
  plans_cv_.notify_all();
  for (auto& w : workers_) w.join();
  if (loader_.joinable()) loader_.join();
}

void Service::startLoading() {
  if (config_.scene.empty()) return;
  {
    std::lock_guard<std::mutex> lock(scene_mutex_);
    loading_ = true;
  }
  loader_ = std::thread([this] {
    auto start = Clock::now();
    try {
      auto state = std::make_shared<SceneState>();
      state->scene = std::make_shared<const Scene>(Scene::fromFile(config_.scene));
      SessionOptions so;
      so.cache_folder = config_.cache_folder;
      state->session = Session::create(state->scene, so);
      std::lock_guard<std::mutex> lock(scene_mutex_);
      scene_ = state;
      loading_ = false;
      log()->info("scene '{}' loaded from {} in {:.1f} ms", state->scene->name(), config_.scene, millisSince(start));
    } catch (const std::exception& e) {
      std::lock_guard<std::mutex> lock(scene_mutex_);
      loading_ = false;
      load_error_ = e.what();
      log()->error("cannot load scene {}: {}", config_.scene, e.what());
    }
  });
}

std::shared_ptr<const Service::SceneState> Service::currentScene() const {
  std::lock_guard<std::mutex> lock(scene_mutex_);
  if (loading_) throw HttpError(503, "unavailable", "the scene is still loading");
  if (!scene_) {
    throw HttpError(404, "not_found",
                    load_error_.empty() ? "no scene is loaded (PUT /v1/scene)" : "no scene: " + load_error_);
  }
  return scene_;
}

void Service::setScene(std::shared_ptr<const SceneState> next) {
  std::lock_guard<std::mutex> lock(scene_mutex_);
  scene_ = std::move(next);
  load_error_.clear();
}

std::shared_ptr<const Service::SceneState> Service::advance(const std::shared_ptr<const SceneState>& from, Scene next) {
  auto state = std::make_shared<SceneState>();
  state->scene = std::make_shared<const Scene>(std::move(next));
  state->session = from->session ? from->session->update(state->scene) : Session::create(state->scene);
  setScene(state);
  return state;
}

// --- paths ------------------------------------------------------------------

std::string Service::confine(const std::string& written, const std::string& base, const std::string& where) const {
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
  for (const auto& root : config_.model_roots) {
    auto r = fs::path(root);
    auto mismatch = std::mismatch(r.begin(), r.end(), canon.begin(), canon.end());
    if (mismatch.first == r.end()) return canon.string();
  }
  throw HttpError(403, "forbidden", "'" + written + "' is outside the server's model roots", where);
}

std::pair<std::string, std::string> Service::resolveText(const std::string& value, const std::string& field_name,
                                                         bool is_problem) const {
  bool inline_text = value.find_first_of(" \t\r\n") != std::string::npos;
  if (inline_text) return {value, field_name};
  std::vector<std::string> candidates;
  if (!is_problem && isName(value)) {
    for (const auto& root : config_.model_roots) candidates.push_back(root + "/domains/" + value + "/domain.kvp");
  } else {
    for (const auto& root : config_.model_roots) candidates.push_back(confine(value, root, field_name));
  }
  for (const auto& c : candidates) {
    std::error_code ec;
    if (fs::is_regular_file(c, ec)) return {knowledge::readTextFile(c), value};
  }
  throw NotFoundError(std::string(is_problem ? "problem" : "domain") + " '" + value +
                          "' is neither text nor a file in the model roots" +
                          (is_problem ? "" : " (a name looks for domains/NAME/domain.kvp)"),
                      Location{{}, 0, 0, field_name});
}

// --- plans --------------------------------------------------------------------

void Service::submit(const std::shared_ptr<PlanJob>& job) {
  std::lock_guard<std::mutex> lock(plans_mutex_);
  if (stopping_) throw HttpError(503, "unavailable", "the server is shutting down");
  if (in_flight_.load() >= config_.max_concurrent_plans) {
    throw HttpError(429, "too_many_requests",
                    "already " + std::to_string(in_flight_.load()) + " plans queued or running (the limit is " +
                        std::to_string(config_.max_concurrent_plans) + "); retry later");
  }
  ++in_flight_;
  queue_.push_back(job);
  plans_.push_back(job);
  // Forget the oldest finished plans beyond the limit.
  std::size_t done = 0;
  for (const auto& p : plans_) done += p->state == PlanJob::State::kDone ? 1 : 0;
  for (auto it = plans_.begin(); done > config_.max_stored_plans && it != plans_.end();) {
    if ((*it)->state == PlanJob::State::kDone) {
      it = plans_.erase(it);
      --done;
    } else {
      ++it;
    }
  }
  plans_cv_.notify_all();
}

void Service::workerLoop() {
  for (;;) {
    std::shared_ptr<PlanJob> job;
    {
      std::unique_lock<std::mutex> lock(plans_mutex_);
      plans_cv_.wait(lock, [this] { return stopping_ || !queue_.empty(); });
      if (queue_.empty()) return;
      job = queue_.front();
      queue_.pop_front();
      job->state = PlanJob::State::kRunning;
    }
    auto start = Clock::now();
    if (job->cancel) {
      job->status = "cancelled";
      job->body = json{{"status", "cancelled"}, {"plan", nullptr}}.dump();
    } else {
      try {
        job->work(*job);
      } catch (...) {
        Response r = responseForCurrentException();
        job->http_status = r.status;
        job->status = "error";
        job->body = r.body;
      }
    }
    metrics_.plan(job->status, millisSince(start));
    {
      std::lock_guard<std::mutex> lock(plans_mutex_);
      job->state = PlanJob::State::kDone;
      job->work = nullptr;  // drops the task and its scene snapshot
      --in_flight_;
    }
    plans_cv_.notify_all();
  }
}

std::shared_ptr<PlanJob> Service::findPlan(const std::string& id) const {
  std::lock_guard<std::mutex> lock(plans_mutex_);
  for (const auto& p : plans_) {
    if (p->id == id) return p;
  }
  throw HttpError(404, "not_found", "no plan '" + id + "' (unknown, or forgotten)", "id");
}

void Service::cancelAll() {
  std::lock_guard<std::mutex> lock(plans_mutex_);
  for (auto& p : plans_) p->cancel = true;
}

bool Service::waitForPlans(std::int64_t timeout_ms) {
  std::unique_lock<std::mutex> lock(plans_mutex_);
  return plans_cv_.wait_for(lock, std::chrono::milliseconds(timeout_ms), [this] { return in_flight_.load() == 0; });
}

namespace {

// What a plan request asks, read and checked on the HTTP thread.
struct PlanRequest {
  std::string domain_text, domain_name;
  bool scene = false;
  std::optional<std::string> problem_text;
  std::string problem_name;
  std::string goal;
  knowledge::SearchKind search = knowledge::SearchKind::kDepthFirst;
  knowledge::SearchLimits limits;
  bool wait = true;
  bool validate = true;
};

// A text task: parsed on the HTTP thread (errors are 4xx at once), grounded
// and searched on a worker.
struct TextTask {
  knowledge::Task task;
  knowledge::TableExterns externs;
};

// A parse or type error in the domain or problem text, with `where.path`
// naming the request field the text came from.
Error pointedAt(const Error& e, const PlanRequest& pr) {
  Location w = e.where();
  if (w.path.empty()) {
    if (w.file == pr.domain_name) w.path = "domain";
    if (pr.problem_text && w.file == pr.problem_name) w.path = "problem";
  }
  return Error(e.code(), e.message(), w);
}

}  // namespace

Response Service::postPlan(const Request& req) {
  json body = parseBody(req);
  kBodyReader.checkFields(body, "", {"domain", "problem", "goal", "search", "limits", "wait", "validate"});
  PlanRequest pr;
  std::string domain = kBodyReader.requiredString(body, "domain", "");
  std::tie(pr.domain_text, pr.domain_name) = resolveText(domain, "domain", false);
  if (auto problem = kBodyReader.optionalString(body, "problem", "")) {
    if (*problem == "scene") {
      pr.scene = true;
    } else {
      auto [text, name] = resolveText(*problem, "problem", true);
      pr.problem_text = text;
      pr.problem_name = name;
    }
  }
  if (auto goal = kBodyReader.optionalString(body, "goal", "")) pr.goal = *goal;
  if (auto search = kBodyReader.optionalString(body, "search", "")) {
    if (*search != "dfs" && *search != "bfs" && *search != "best") {
      kBodyReader.fail("search", "unknown search '" + *search + "' (expected dfs, bfs or best)");
    }
    pr.search = knowledge::parseSearchKind(*search);
  }
  pr.limits.max_nodes = config_.max_nodes;
  pr.limits.timeout_ms = config_.timeout_ms;
  pr.limits.max_depth = config_.max_depth;
  if (const json* limits = JsonReader::optional(body, "limits")) {
    kBodyReader.object(*limits, "limits");
    kBodyReader.checkFields(*limits, "limits", {"max_nodes", "timeout_ms", "max_depth"});
    if (const json* v = JsonReader::optional(*limits, "max_nodes"))
      pr.limits.max_nodes = kBodyReader.integer(*v, "limits.max_nodes", 1, config_.max_nodes);
    if (const json* v = JsonReader::optional(*limits, "timeout_ms")) {
      pr.limits.timeout_ms = kBodyReader.integer(*v, "limits.timeout_ms", 1, config_.max_timeout_ms);
    }
    if (const json* v = JsonReader::optional(*limits, "max_depth")) {
      pr.limits.max_depth = static_cast<int>(kBodyReader.integer(*v, "limits.max_depth", 1, config_.max_depth));
    }
  }
  if (const json* v = JsonReader::optional(body, "wait")) pr.wait = kBodyReader.boolean(*v, "wait");
  if (const json* v = JsonReader::optional(body, "validate")) pr.validate = kBodyReader.boolean(*v, "validate");

  auto job = std::make_shared<PlanJob>();
  job->id = "p" + std::to_string(next_plan_.fetch_add(1));
  if (pr.scene) {
    auto state = currentScene();
    if (!state->session) throw HttpError(503, "unavailable", "the scene's session is not prepared");
    auto domain_ptr = std::make_shared<knowledge::Domain>();
    try {
      knowledge::parseInto(*domain_ptr, pr.domain_text, pr.domain_name);
    } catch (const Error& e) {
      throw pointedAt(e, pr);
    }
    ScenePlanRequest spr;
    spr.search = pr.search;
    spr.limits = pr.limits;
    spr.problem.goal = pr.goal;
    spr.validate = pr.validate;
    job->work = [state, domain_ptr, spr](PlanJob& j) mutable {
      spr.limits.cancel = &j.cancel;
      ScenePlanResult r = state->session->plan(*domain_ptr, spr);
      j.status = knowledge::toString(r.result.status);
      if (r.result.status == knowledge::PlanStatus::kSolved) {
        j.plan = r.result.plan;
        j.scene = state->scene;
        j.scene_plan = std::make_shared<const ScenePlanResult>(r);
        j.domain = domain_ptr;
        j.scene_request = spr;
        j.scene_request.limits.cancel = nullptr;
      }
      j.body = std::move(r.json);
    };
  } else {
    auto text = std::make_shared<TextTask>();
    std::string problem_text;
    if (pr.problem_text) {
      problem_text = *pr.problem_text;
      if (!pr.goal.empty()) problem_text += "\n\ngoal: " + pr.goal + "\n";
    }
    try {
      text->task = pr.problem_text ? knowledge::parseTask(pr.domain_text, pr.domain_name, problem_text, pr.problem_name)
                                   : knowledge::parseTask(pr.domain_text, pr.domain_name);
    } catch (const Error& e) {
      throw pointedAt(e, pr);
    }
    const auto& task = text->task;
    if (!task.domain.externs.empty() && !task.problem.has_extern_table) {
      throw ValidationError("the domain declares extern '" + task.domain.externs[0].name +
                                "' but the problem has no 'extern-table:' to answer it (or use \"problem\": \"scene\")",
                            Location{{}, 0, 0, pr.problem_text ? "problem" : "domain"});
    }
    text->externs = knowledge::tableExterns(task.domain, task.problem);
    job->work = [text, pr](PlanJob& j) {
      TimingRegistry timing;
      auto limits = pr.limits;
      limits.cancel = &j.cancel;
      knowledge::GroundTask ground(text->task.domain, text->task.problem, &text->externs, &timing);
      knowledge::PlanResult result;
      {
        ScopedTimer t(timing, "planning");
        result = knowledge::makePlanner(pr.search)->solve(ground, limits);
      }
      if (result.status == knowledge::PlanStatus::kSolved && pr.validate) {
        knowledge::PlanCheck check = knowledge::validatePlan(ground, result.plan);
        if (!check.valid) throw Error(ErrorCode::kInternal, "the plan found does not validate: " + check.str());
      }
      j.status = knowledge::toString(result.status);
      j.body = knowledge::resultToJson(ground, result, &timing, -1);
      if (result.status == knowledge::PlanStatus::kSolved) j.plan = std::move(result.plan);
    };
  }
  // A waiting request holds an HTTP thread; keep a few threads free so that
  // health, metrics and cancels are still answered.
  struct Waiting {
    explicit Waiting(std::atomic<int>& count) : n(count) {}
    Waiting(const Waiting&) = delete;
    Waiting& operator=(const Waiting&) = delete;
    ~Waiting() { --n; }
    std::atomic<int>& n;
  };
  std::optional<Waiting> waiting;
  if (pr.wait) {
    int reserve = std::max(1, std::min(4, config_.threads / 4));
    if (++waiting_ > std::max(1, config_.threads - reserve)) {
      --waiting_;
      throw HttpError(429, "too_many_requests",
                      "too many requests are waiting for their plans (" + std::to_string(config_.threads - reserve) +
                          " HTTP threads); retry later or send \"wait\": false");
    }
    waiting.emplace(waiting_);  // in place: a moved-from temporary would count down twice
  }
  submit(job);
  if (!pr.wait) return Response::json(202, withId(*job, PlanJob::State::kQueued, "{}"));
  std::unique_lock<std::mutex> lock(plans_mutex_);
  plans_cv_.wait(lock, [&] { return job->state == PlanJob::State::kDone; });
  return Response::json(job->http_status, job->http_status == 200 ? withId(*job, job->state, job->body) : job->body);
}

Response Service::getPlan(const Request& req) {
  auto job = findPlan(req.params.at("id"));
  std::string format = req.queryValue("format", "json");
  if (format != "json" && format != "text" && format != "dot") {
    kBodyReader.fail("format", "unknown format '" + format + "' (expected json, text or dot)");
  }
  PlanJob::State state;
  {
    std::lock_guard<std::mutex> lock(plans_mutex_);
    state = job->state;
  }
  if (state != PlanJob::State::kDone) {
    if (format != "json") throw HttpError(409, "conflict", "plan '" + job->id + "' is still " + stateName(state));
    return Response::json(200, withId(*job, state, "{}"));
  }
  if (format == "json") {
    if (job->http_status != 200) {
      json err = json::parse(job->body);
      return ok(json{{"plan_id", job->id}, {"state", "done"}, {"status", "error"}, {"error", err["error"]}});
    }
    return Response::json(200, withId(*job, state, job->body));
  }
  if (!job->plan) return Response::text(200, "no plan: " + job->status + "\n");
  if (format == "dot") return Response::text(200, job->plan->toDot(), "text/vnd.graphviz; charset=utf-8");
  return Response::text(200, job->plan->toText());
}

Response Service::deletePlan(const Request& req) {
  auto job = findPlan(req.params.at("id"));
  bool was_running;
  {
    std::lock_guard<std::mutex> lock(plans_mutex_);
    was_running = job->state != PlanJob::State::kDone;
    if (was_running) job->cancel = true;
  }
  return ok(json{{"plan_id", job->id}, {"cancelled", was_running}});
}

// --- scene ------------------------------------------------------------------

Response Service::getScene(const Request&) {
  auto state = currentScene();
  std::string doc = sceneToJson(*state->scene);
  return Response::json(200, "{\"version\":" + std::to_string(state->scene->version()) +
                                 ",\"name\":" + json(state->scene->name()).dump() + ",\"scene\":" + doc + "}");
}

Response Service::putScene(const Request& req) {
  json doc = parseBody(req);
  std::string base = req.queryValue("base");
  std::string base_dir =
      base.empty() ? config_.model_roots.front() : confine(base, config_.model_roots.front(), "base");
  // Every file the document names must lie inside the model roots, checked
  // before anything is read.
  auto check = [&](const json& v, const std::string& where) {
    if (v.is_string()) confine(v.get<std::string>(), base_dir, where);
  };
  auto each = [&](const char* key, auto&& f) {
    const json* a = JsonReader::optional(doc, key);
    if (!a || !a->is_array()) return;
    for (std::size_t i = 0; i < a->size(); ++i) f((*a)[i], std::string(key) + "[" + std::to_string(i) + "]");
  };
  auto shapes = [&](const json& owner, const std::string& path) {
    const json* s = owner.is_object() ? JsonReader::optional(owner, "shapes") : nullptr;
    if (!s || !s->is_array()) return;
    for (std::size_t i = 0; i < s->size(); ++i) {
      const json& sh = (*s)[i];
      if (sh.is_object() && sh.contains("mesh")) check(sh["mesh"], path + ".shapes[" + std::to_string(i) + "].mesh");
    }
  };
  each("robots", [&](const json& r, const std::string& path) {
    if (!r.is_object()) return;
    if (r.contains("urdf")) check(r["urdf"], path + ".urdf");
    if (const json* pp = JsonReader::optional(r, "package_paths"); pp && pp->is_array()) {
      for (std::size_t i = 0; i < pp->size(); ++i) check((*pp)[i], path + ".package_paths[" + std::to_string(i) + "]");
    }
  });
  each("object_types", shapes);
  each("obstacles", shapes);
  Scene scene = Scene::fromJson(req.body, "", base_dir);
  std::lock_guard<std::mutex> edit(edit_mutex_);
  std::uint64_t version = 1;
  {
    std::lock_guard<std::mutex> lock(scene_mutex_);
    if (scene_) version = scene_->scene->version() + 1;
  }
  auto state = std::make_shared<SceneState>();
  state->scene = std::make_shared<const Scene>(SceneEditor::withVersion(scene, version));
  SessionOptions so;
  so.cache_folder = config_.cache_folder;
  state->session = Session::create(state->scene, so);
  setScene(state);
  log()->info("scene '{}' replaced (version {})", state->scene->name(), version);
  return ok(json{{"version", version}, {"name", state->scene->name()}});
}

namespace {

ObjectSpec objectSpec(const json& j) {
  kBodyReader.checkFields(j, "", {"name", "type", "at", "pose", "attributes"});
  ObjectSpec s;
  s.name = kBodyReader.requiredString(j, "name", "");
  s.type = kBodyReader.requiredString(j, "type", "");
  s.at = kBodyReader.optionalString(j, "at", "");
  if (const json* p = JsonReader::optional(j, "pose")) s.pose = kBodyReader.pose(*p, "pose");
  if (const json* a = JsonReader::optional(j, "attributes")) s.attributes = kBodyReader.attributes(*a, "attributes");
  return s;
}

}  // namespace

Response Service::addObject(const Request& req) {
  json body = parseBody(req);
  ObjectSpec spec = objectSpec(body);
  std::lock_guard<std::mutex> edit(edit_mutex_);
  auto from = currentScene();
  std::optional<Scene> next;
  try {
    next = withObject(*from->scene, spec);
  } catch (const Error& e) {
    rethrowAt(e, "");
  }
  auto state = advance(from, std::move(*next));
  const Scene& s = *state->scene;
  return Response::json(201, "{\"version\":" + std::to_string(s.version()) + ",\"object\":" +
                                 objectToJson(s, s.objects()[static_cast<std::size_t>(s.findObject(spec.name))]) + "}");
}

Response Service::patchObject(const Request& req) {
  json body = parseBody(req);
  kBodyReader.checkFields(body, "", {"at", "pose", "attributes"});
  ObjectChange change;
  change.at = kBodyReader.optionalString(body, "at", "");
  if (const json* p = JsonReader::optional(body, "pose")) change.pose = kBodyReader.pose(*p, "pose");
  if (const json* a = JsonReader::optional(body, "attributes"))
    change.attributes = kBodyReader.attributes(*a, "attributes");
  const std::string& id = req.params.at("id");
  std::lock_guard<std::mutex> edit(edit_mutex_);
  auto from = currentScene();
  std::optional<Scene> next;
  try {
    next = withObjectChange(*from->scene, id, change);
  } catch (const NotFoundError& e) {
    throw HttpError(404, "not_found", e.message(), "id");
  } catch (const Error& e) {
    rethrowAt(e, "");
  }
  auto state = advance(from, std::move(*next));
  const Scene& s = *state->scene;
  return Response::json(200, "{\"version\":" + std::to_string(s.version()) + ",\"object\":" +
                                 objectToJson(s, s.objects()[static_cast<std::size_t>(s.findObject(id))]) + "}");
}

Response Service::deleteObject(const Request& req) {
  const std::string& id = req.params.at("id");
  std::lock_guard<std::mutex> edit(edit_mutex_);
  auto from = currentScene();
  std::optional<Scene> next;
  try {
    next = withoutObject(*from->scene, id);
  } catch (const NotFoundError& e) {
    throw HttpError(404, "not_found", e.message(), "id");
  }
  auto state = advance(from, std::move(*next));
  return ok(json{{"version", state->scene->version()}});
}

// --- checks -------------------------------------------------------------------

Response Service::check(const Request& req) {
  json body = parseBody(req);
  auto arg = [&](const char* key) { return kBodyReader.requiredString(body, key, ""); };
  std::string query = arg("query");
  std::vector<std::string> args;
  if (query == "reachable") {
    kBodyReader.checkFields(body, "", {"query", "location", "manipulator"});
    args = {arg("location"), arg("manipulator")};
  } else if (query == "hands_clear") {
    kBodyReader.checkFields(body, "", {"query", "moving", "to", "other", "other_at"});
    args = {arg("moving"), arg("to"), arg("other"), arg("other_at")};
  } else if (query == "in_view") {
    kBodyReader.checkFields(body, "", {"query", "target", "sensor"});
    args = {arg("target"), arg("sensor")};
  } else if (query == "swept_volume") {
    kBodyReader.checkFields(body, "", {"query", "manipulator", "location"});
    args = {arg("manipulator"), arg("location")};
  } else {
    kBodyReader.fail("query",
                     "unknown query '" + query + "' (expected reachable, hands_clear, in_view or swept_volume)");
  }
  auto state = currentScene();
  if (!state->session) throw HttpError(503, "unavailable", "the scene's session is not prepared");
  const Session& s = *state->session;
  json out{{"query", query}, {"scene_version", state->scene->version()}};
  if (query == "reachable") {
    ReachAnswer a = s.reachable(args[0], args[1]);
    out["reachable"] = a.reachable;
    if (!a.reason.empty()) out["reason"] = a.reason;
    json path = json::array();
    for (const auto& q : a.path) path.push_back(std::vector<double>(q.data(), q.data() + q.size()));
    out["path"] = path;
  } else if (query == "hands_clear") {
    out["clear"] = s.handsClear(args[0], args[1], args[2], args[3]);
  } else if (query == "in_view") {
    out["in_view"] = s.inView(args[0], args[1]);
  } else {
    geometry::ConvexSet set = s.sweptVolume(args[0], args[1]);
    json bodies = json::array();
    for (const auto& b : set.bodies) {
      json points = json::array();
      for (const auto& p : b.points()) points.push_back({p.x(), p.y(), p.z()});
      bodies.push_back({{"points", points}});
    }
    out["bodies"] = bodies;
  }
  return ok(out);
}

// --- the rest -----------------------------------------------------------------

Response Service::health(const Request&) { return ok(json{{"status", "ok"}}); }

Response Service::ready(const Request&) {
  std::lock_guard<std::mutex> lock(scene_mutex_);
  if (loading_) return Response::json(503, errorJson("unavailable", "the scene is still loading"));
  if (!load_error_.empty()) return Response::json(503, errorJson("unavailable", "no scene: " + load_error_));
  json out{{"ready", true}, {"scene", nullptr}};
  if (scene_) out["scene"] = {{"name", scene_->scene->name()}, {"version", scene_->scene->version()}};
  return ok(out);
}

Response Service::version(const Request&) {
  return ok(json{{"version", versionString()},
                 {"api", "v1"},
                 {"features", {{"scene_plans", true}, {"checks", true}, {"tls", !config_.tls_cert.empty()}}}});
}

Response Service::metrics(const Request&) {
  std::ostringstream o;
  o << "# HELP kvp_plans_in_flight Plans queued or running.\n# TYPE kvp_plans_in_flight gauge\n"
    << "kvp_plans_in_flight " << in_flight_.load() << "\n";
  std::shared_ptr<const SceneState> state;
  {
    std::lock_guard<std::mutex> lock(scene_mutex_);
    state = scene_;
  }
  o << "# HELP kvp_scene_version Version of the current scene (0: none).\n# TYPE kvp_scene_version gauge\n"
    << "kvp_scene_version " << (state ? state->scene->version() : 0) << "\n";
  if (state && state->session) {
    Session::CacheStats cs = state->session->cacheStats();
    o << "# HELP kvp_extern_cache_entries Cached extern answers of the current session.\n"
      << "# TYPE kvp_extern_cache_entries gauge\nkvp_extern_cache_entries " << cs.entries << "\n";
    o << "# HELP kvp_extern_calls_total Extern calls by name.\n# TYPE kvp_extern_calls_total counter\n";
    for (const auto& [name, c] : cs.calls) o << "kvp_extern_calls_total{extern=\"" << name << "\"} " << c.first << "\n";
    o << "# HELP kvp_extern_cache_hits_total Extern calls answered from the cache.\n"
      << "# TYPE kvp_extern_cache_hits_total counter\n";
    for (const auto& [name, c] : cs.calls) {
      o << "kvp_extern_cache_hits_total{extern=\"" << name << "\"} " << c.second << "\n";
    }
  }
  if (!config_.cache_folder.empty()) {
    // The on-disk volume cache: a directory walk, cheap for the few hundred
    // files a scene's decompositions make.
    std::int64_t files = 0, bytes = 0;
    std::error_code ec;
    for (fs::recursive_directory_iterator it(config_.cache_folder, ec), end; !ec && it != end; it.increment(ec)) {
      if (it->is_regular_file(ec)) {
        ++files;
        bytes += static_cast<std::int64_t>(it->file_size(ec));
      }
    }
    o << "# HELP kvp_volume_cache_files Files in the volume cache folder.\n# TYPE kvp_volume_cache_files gauge\n"
      << "kvp_volume_cache_files " << files << "\n"
      << "# HELP kvp_volume_cache_bytes Size of the volume cache folder.\n# TYPE kvp_volume_cache_bytes gauge\n"
      << "kvp_volume_cache_bytes " << bytes << "\n";
  }
  return Response::text(200, metrics_.text(o.str()), "text/plain; version=0.0.4; charset=utf-8");
}

void Service::observe(const Request& req, const Response& res, double millis) {
  metrics_.request(req.method, req.route.empty() ? "(unmatched)" : req.route, res.status, millis);
  auto level = res.status >= 500 ? spdlog::level::err : spdlog::level::info;
  log()->log(level, "http {} {} {} {:.2f}ms remote={}", req.method, req.path, res.status, millis, req.remote);
}

std::vector<Route> Service::routes() {
  auto h = [this](Response (Service::*f)(const Request&)) {
    return [this, f](const Request& r) { return (this->*f)(r); };
  };
  std::vector<Route> table = {
      {"GET", "/v1/health", h(&Service::health), true},
      {"GET", "/v1/ready", h(&Service::ready), true},
      {"GET", "/v1/version", h(&Service::version), false},
      {"GET", "/metrics", h(&Service::metrics), false},
      {"GET", "/v1/scene", h(&Service::getScene), false},
      {"PUT", "/v1/scene", h(&Service::putScene), false},
      {"POST", "/v1/scene/objects", h(&Service::addObject), false},
      {"PATCH", "/v1/scene/objects/{id}", h(&Service::patchObject), false},
      {"DELETE", "/v1/scene/objects/{id}", h(&Service::deleteObject), false},
      {"POST", "/v1/plan", h(&Service::postPlan), false},
      {"GET", "/v1/plans/{id}", h(&Service::getPlan), false},
      {"DELETE", "/v1/plans/{id}", h(&Service::deletePlan), false},
      {"POST", "/v1/check", h(&Service::check), false},
  };
  for (Route& r : execution_->routes()) table.push_back(std::move(r));  // server/routes_execution.cpp
  return table;
}

// --- executions (server/routes_execution.cpp) ---------------------------------

std::unique_ptr<ExecutionRoutes> Service::makeExecutionRoutes() {
  ExecutionHost host;
  host.scenePlan = [this](const std::string& id) {
    std::shared_ptr<PlanJob> job = findPlan(id);
    std::lock_guard<std::mutex> lock(plans_mutex_);
    if (job->state != PlanJob::State::kDone) {
      throw HttpError(409, "conflict", "plan '" + id + "' is still " + stateName(job->state));
    }
    if (!job->scene_plan) {
      throw HttpError(
          409, "conflict",
          "plan '" + id + "' is " + job->status + ", not a solved plan on the scene (\"problem\": \"scene\")");
    }
    ExecutionRequest request;
    request.scene = job->scene;
    request.plan = job->scene_plan;
    request.plan_id = id;
    request.domain = job->domain;
    request.scene_request = job->scene_request;
    request.session = [this]() { return currentScene()->session; };
    return request;
  };
  host.editScene = [this](const std::function<std::optional<Scene>(const Scene&)>& edit) {
    std::lock_guard<std::mutex> lock(edit_mutex_);
    auto from = currentScene();
    std::optional<Scene> next = edit(*from->scene);
    if (next) advance(from, std::move(*next));
  };
  return std::make_unique<ExecutionRoutes>(config_.dds_domain, std::move(host));
}

}  // namespace kvp::server
