#include "server/routes_plan.h"

#include <cmath>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "core/error.h"
#include "core/number_text.h"
#include "knowledge/parser.h"
#include "knowledge/report.h"
#include "knowledge/solve.h"
#include "knowledge/world.h"
#include "server/request_body.h"
#include "server/volume_json.h"

namespace kvp::server {

using nlohmann::json;

namespace {

// The searches a plan request may ask for (world: PDDL text only).
const std::vector<knowledge::SearchKind> kSearches = {knowledge::SearchKind::kAuto, knowledge::SearchKind::kDepthFirst,
                                                      knowledge::SearchKind::kBreadthFirst,
                                                      knowledge::SearchKind::kBestFirst, knowledge::SearchKind::kWorld};

}  // namespace

// What a plan request asks, read and checked on the HTTP thread.
struct PlanRequest {
  std::string domain_text, domain_name;
  bool scene = false;
  std::string scene_name = kDefaultScene;  // scene plans: which scene (SceneRegistry)
  std::optional<std::string> problem_text;
  std::string problem_name;
  std::string goal;
  std::string stay_unless;              // scene plans: SceneProblemOptions::stay_unless
  std::map<std::string, double> prior;  // scene plans: ScenePlanRequest::prior
  knowledge::SearchKind search = knowledge::SearchKind::kAuto;
  knowledge::SearchLimits limits;
  bool wait = true;
  bool validate = true;
  bool arrange = true;          // scene plans: ScenePlanRequest::arrange
  std::int64_t anytime_ms = 0;  // knowledge::SolveOptions::anytime_ms
  bool reorder = true;          // knowledge::SolveOptions::reorder
};

namespace {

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

// {"plan_id", "state", ...the result}: the result as a JSON value, once done.
nlohmann::ordered_json planBody(const PlanJob& job, PlanJob::State state) {
  nlohmann::ordered_json out{{"plan_id", job.id}, {"state", stateName(state)}};
  if (!job.replica.empty()) out["replica"] = job.replica;
  if (state != PlanJob::State::kDone) return out;
  nlohmann::ordered_json result;
  if (job.scene_plan) {
    result = toJson(*job.scene_plan);
  } else if (job.solution) {
    result = knowledge::toJson(*job.solution);
  } else {
    result = {{"status", job.status}, {"plan", nullptr}};  // cancelled before it started
  }
  for (auto& [key, value] : result.items()) out[key] = std::move(value);
  return out;
}

// What GET /v1/plans/{id} answers as JSON, and what the store keeps.
nlohmann::ordered_json planRecord(const PlanJob& job, PlanJob::State state) {
  if (state == PlanJob::State::kDone && job.error_status != 0) {
    nlohmann::ordered_json out{{"plan_id", job.id}, {"state", "done"}};
    if (!job.replica.empty()) out["replica"] = job.replica;
    out["status"] = "error";
    out["error"] = job.error["error"];
    return out;
  }
  return planBody(job, state);
}

Response answer(const nlohmann::ordered_json& body, int status = 200) { return Response::json(status, body.dump()); }

}  // namespace

PlanRequest PlanRoutes::read(const json& body) const {
  kBodyReader.checkFields(body, "",
                          {"domain", "problem", "scene", "goal", "stay_unless", "prior", "search", "limits", "wait",
                           "validate", "arrange", "anytime_ms", "reorder"});
  PlanRequest pr;
  std::string domain = kBodyReader.requiredString(body, "domain", "");
  std::tie(pr.domain_text, pr.domain_name) = roots_.resolveText(domain, "domain", false);
  if (auto problem = kBodyReader.optionalString(body, "problem", "")) {
    if (*problem == "scene") {
      pr.scene = true;
    } else {
      auto [text, name] = roots_.resolveText(*problem, "problem", true);
      pr.problem_text = text;
      pr.problem_name = name;
    }
  }
  if (auto scene = kBodyReader.optionalString(body, "scene", "")) {
    if (!pr.scene) kBodyReader.fail("scene", "applies to plans on the scene (\"problem\": \"scene\")");
    SceneRegistry::checkName(*scene, "scene");
    pr.scene_name = *scene;
  }
  if (auto goal = kBodyReader.optionalString(body, "goal", "")) pr.goal = *goal;
  if (auto stay = kBodyReader.optionalString(body, "stay_unless", "")) {
    if (!pr.scene) kBodyReader.fail("stay_unless", "applies to plans on the scene (\"problem\": \"scene\")");
    pr.stay_unless = *stay;
  }
  if (const json* prior = JsonReader::optional(body, "prior")) {
    if (!pr.scene) kBodyReader.fail("prior", "applies to plans on the scene (\"problem\": \"scene\")");
    kBodyReader.object(*prior, "prior");
    for (const auto& [atom, chance] : prior->items()) {
      const std::string path = "prior." + atom;
      const double p = kBodyReader.number(chance, path);
      if (p < 0 || p > 1) kBodyReader.fail(path, "a chance is in [0, 1], got " + showNumber(p));
      pr.prior[atom] = p;
    }
  }
  if (auto search = kBodyReader.optionalString(body, "search", "")) {
    try {
      pr.search = knowledge::parseSearchKind(*search, kSearches);
    } catch (const Error& e) {
      kBodyReader.fail("search", e.message());
    }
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
  if (const json* v = JsonReader::optional(body, "arrange")) pr.arrange = kBodyReader.boolean(*v, "arrange");
  if (const json* v = JsonReader::optional(body, "anytime_ms"))
    pr.anytime_ms = kBodyReader.integer(*v, "anytime_ms", 0, config_.max_timeout_ms);
  if (const json* v = JsonReader::optional(body, "reorder")) pr.reorder = kBodyReader.boolean(*v, "reorder");
  return pr;
}

PlanRoutes::PlanRoutes(const Config& config, const ModelRoots& roots, SceneRegistry& scenes, PlanQueue& plans)
    : config_(config), roots_(roots), scenes_(scenes), plans_(plans) {
  plans_.setRecorder([](const PlanJob& job, PlanJob::State state) { return planRecord(job, state).dump(); });
  plans_.setRebuilder([this](PlanJob& job, const std::string& request) { rebuild(job, request); });
}

ScenePlanRequest PlanRoutes::sceneRequest(const PlanRequest& pr) const {
  ScenePlanRequest spr;
  spr.search = pr.search;
  spr.limits = pr.limits;
  spr.problem.goal = pr.goal;
  spr.problem.stay_unless = pr.stay_unless;
  spr.prior = pr.prior;
  spr.validate = pr.validate;
  spr.arrange = pr.arrange;
  spr.anytime_ms = pr.anytime_ms;
  spr.reorder = pr.reorder;
  return spr;
}

PlanRoutes::Work PlanRoutes::scenePlan(const PlanRequest& pr, std::shared_ptr<const SceneState> state,
                                       ScenePlanRequest spr) const {
  if (!state->session) throw HttpError(503, "unavailable", "the scene's session is not prepared");
  auto domain = std::make_shared<knowledge::Domain>();
  try {
    knowledge::parseInto(*domain, pr.domain_text, pr.domain_name);
  } catch (const Error& e) {
    throw pointedAt(e, pr);
  }
  return [state, domain, spr, name = pr.scene_name](PlanJob& j) mutable {
    spr.limits.cancel = &j.cancel;
    j.scene_name = name;
    auto result = std::make_shared<const ScenePlanResult>(state->session->plan(*domain, spr));
    j.status = knowledge::toString(result->result.status);
    j.solution = result;
    j.scene_plan = result;
    if (result->result.status == knowledge::PlanStatus::kSolved) {
      j.scene = state->scene;
      j.domain = domain;
      j.scene_request = spr;
      j.scene_request.limits.cancel = nullptr;
    }
  };
}

PlanRoutes::Work PlanRoutes::textPlan(const PlanRequest& pr) const {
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
  try {
    text->externs = knowledge::problemExterns(text->task);
  } catch (const Error& e) {
    kBodyReader.fail(pr.problem_text ? "problem" : "domain", e.message());
  }
  knowledge::SolveOptions options;
  options.search = pr.search;
  options.limits = pr.limits;
  options.validate = pr.validate;
  options.anytime_ms = pr.anytime_ms;
  options.reorder = pr.reorder;
  if (knowledge::detectFormat(pr.domain_text) == knowledge::Format::kPddl &&
      (pr.search == knowledge::SearchKind::kAuto || pr.search == knowledge::SearchKind::kWorld)) {
    // PDDL at the world level too: the world search (and auto's fallback) plans over it.
    try {
      options.worlds = std::make_shared<const knowledge::WorldModel>(
          pr.problem_text ? knowledge::WorldModel::fromPddl(pr.domain_text, pr.domain_name,
                                                            std::string_view(*pr.problem_text), pr.problem_name)
                          : knowledge::WorldModel::fromPddl(pr.domain_text, pr.domain_name));
    } catch (const Error& e) {
      if (pr.search == knowledge::SearchKind::kWorld) throw pointedAt(e, pr);
    }
  }
  if (pr.search == knowledge::SearchKind::kWorld && !options.worlds) {
    kBodyReader.fail("search", "the world search plans on PDDL problems only");
  }
  return [text, options](PlanJob& j) mutable {
    options.limits.cancel = &j.cancel;
    auto solution =
        std::make_shared<const knowledge::Solution>(knowledge::solveTask(text->task, &text->externs, options));
    j.status = knowledge::toString(solution->result.status);
    j.solution = std::move(solution);
  };
}

Response PlanRoutes::post(const Request& req) {
  json body = parseBody(req);
  const PlanRequest pr = read(body);
  if (pr.scene && pr.search == knowledge::SearchKind::kWorld) {
    kBodyReader.fail("search", "the world search plans on PDDL problems only, not on the scene");
  }
  auto job = plans_.newJob();
  if (pr.scene) {
    ScenePlanRequest spr = sceneRequest(pr);
    // Where the robots stand is known of the default scene's (the executed one).
    if (start_hook_ && pr.scene_name == kDefaultScene) start_hook_(spr);
    SceneStore& scenes = scenes_.get(pr.scene_name, "scene");
    scenes.catchUp();  // in a cluster: the newest version, whoever wrote it
    std::shared_ptr<const SceneState> state = scenes.current();
    job->work = scenePlan(pr, state, spr);
    if (plans_.clustered()) job->request = clusterRequest(body, pr, state->scene->version(), spr).dump();
  } else {
    job->work = textPlan(pr);
    if (plans_.clustered()) job->request = clusterRequest(body, pr, 0, {}).dump();
  }
  // A waiting request holds an HTTP thread (PlanQueue::reserveWait).
  std::unique_ptr<PlanQueue::WaitSlot> waiting;
  if (pr.wait) waiting = plans_.reserveWait();
  plans_.submit(job);
  if (!pr.wait) return answer(planBody(*job, PlanJob::State::kQueued), 202);
  plans_.wait(*job);
  if (job->elsewhere) return Response::json(job->elsewhere->http_status, job->elsewhere->body);
  if (job->error_status != 0) return Response::json(job->error_status, job->error.dump());
  return answer(planBody(*job, PlanJob::State::kDone));
}

json PlanRoutes::clusterRequest(json body, const PlanRequest& pr, std::uint64_t scene_version,
                                const ScenePlanRequest& spr) const {
  // The texts themselves, not the names or paths they came from: another
  // replica's model roots need not hold the same files.
  body["domain"] = pr.domain_text;
  if (pr.problem_text) body["problem"] = *pr.problem_text;
  return json{{"body", std::move(body)},        {"domain_name", pr.domain_name}, {"problem_name", pr.problem_name},
              {"scene_version", scene_version}, {"arm_at", spr.problem.arm_at},  {"holding", spr.problem.holding}};
}

void PlanRoutes::rebuild(PlanJob& job, const std::string& request) const {
  const json r = json::parse(request, nullptr, false);
  if (!r.is_object() || !r.contains("body") || !r["body"].is_object()) {
    throw HttpError(500, "internal", "plan '" + job.id + "' was queued without a readable request");
  }
  PlanRequest pr = read(r["body"]);
  pr.domain_name = r.value("domain_name", pr.domain_name);
  if (pr.problem_text) pr.problem_name = r.value("problem_name", pr.problem_name);
  if (!pr.scene) {
    job.work = textPlan(pr);
    return;
  }
  SceneStore& scenes = scenes_.get(pr.scene_name, "scene");
  scenes.catchUp();
  std::shared_ptr<const SceneState> state = scenes.current();
  const auto wanted = r.value("scene_version", std::uint64_t{0});
  if (state->scene->version() != wanted) {
    throw HttpError(409, "conflict",
                    "the scene changed from version " + std::to_string(wanted) + " to " +
                        std::to_string(state->scene->version()) + " before the plan started; plan again");
  }
  ScenePlanRequest spr = sceneRequest(pr);
  spr.problem.arm_at = r.value("arm_at", std::map<std::string, std::string>{});
  spr.problem.holding = r.value("holding", std::map<std::string, std::string>{});
  job.work = scenePlan(pr, state, spr);
}

std::shared_ptr<PlanJob> PlanRoutes::replay(const std::string& id) {
  std::optional<std::string> request = plans_.clusterRequest(id);
  std::optional<StoredRecord> stored = request ? plans_.stored(id) : std::nullopt;
  if (!stored || stored->state != "done") return nullptr;
  const json was = json::parse(stored->body, nullptr, false);
  if (!was.is_object() || was.value("status", "") != "solved" || !was.contains("motions")) return nullptr;
  auto job = std::make_shared<PlanJob>();
  job->id = id;
  job->request = *request;
  try {
    rebuild(*job, *request);
  } catch (const HttpError& e) {
    throw HttpError(e.status(), e.code(),
                    "plan '" + id + "' was made by replica " + was.value("replica", std::string("?")) +
                        ", and cannot be planned again here to execute it: " + e.message());
  }
  job->work(*job);
  if (json(planBody(*job, PlanJob::State::kDone))["plan"] != was["plan"]) {
    throw HttpError(409, "conflict",
                    "plan '" + id + "' was made by replica " + was.value("replica", std::string("?")) +
                        " and came out otherwise when planned again here: plan again");
  }
  plans_.keepDone(job);
  return job;
}

Response PlanRoutes::get(const Request& req) {
  const std::string& id = req.params.at("id");
  std::string format = req.queryValue("format", "json");
  auto job = plans_.findKept(id);
  // In a cluster, a job queued here may run elsewhere: the store knows.
  if (job && plans_.clustered() && plans_.state(*job) == PlanJob::State::kQueued) job = nullptr;
  // Made by an earlier server, or no longer in memory: the store's copy.
  std::optional<StoredRecord> kept = job ? std::nullopt : plans_.stored(id);
  if (!job && !kept) plans_.find(id);  // 404
  if (format != "json" && format != "text" && format != "dot") {
    kBodyReader.fail("format", "unknown format '" + format + "' (expected json, text or dot)");
  }
  if (!job) {
    if (format != "json") {
      throw HttpError(409, "conflict", "plan '" + id + "' is kept as JSON only (format=json)");
    }
    return Response::json(200, kept->body);
  }
  PlanJob::State state = plans_.state(*job);
  if (state != PlanJob::State::kDone) {
    if (format != "json") throw HttpError(409, "conflict", "plan '" + job->id + "' is still " + stateName(state));
    return answer(planBody(*job, state));
  }
  if (format == "json") return answer(planRecord(*job, state));
  if (!job->solution || job->solution->result.plan.empty())
    return Response::text(200, "no plan: " + job->status + "\n");
  const knowledge::Plan& plan = job->solution->result.plan;
  if (format == "dot") return Response::text(200, plan.toDot(), "text/vnd.graphviz; charset=utf-8");
  return Response::text(200, plan.toText());
}

Response PlanRoutes::list(const Request&) {
  json out = json::array();
  for (const std::shared_ptr<PlanJob>& job : plans_.kept()) {
    const PlanJob::State state = plans_.state(*job);
    out.push_back({{"plan_id", job->id},
                   {"state", stateName(state)},
                   {"status", state == PlanJob::State::kDone ? json(job->status) : json(nullptr)},
                   {"scene", state == PlanJob::State::kDone && job->scene_plan != nullptr}});
  }
  return ok(json{{"plans", std::move(out)}});
}

nlohmann::ordered_json PlanRoutes::newest() const {
  std::vector<std::shared_ptr<PlanJob>> jobs = plans_.kept();
  if (jobs.empty()) return nullptr;
  const PlanJob& job = *jobs.front();
  const PlanJob::State state = plans_.state(job);
  return {{"plan_id", job.id},
          {"state", stateName(state)},
          {"status", state == PlanJob::State::kDone ? nlohmann::ordered_json(job.status) : nullptr}};
}

namespace {
constexpr std::int64_t kMaxMotionFrames = 60;
}  // namespace

Response PlanRoutes::motion(const Request& req) {
  std::shared_ptr<PlanJob> job = plans_.find(req.params.at("id"));
  if (plans_.state(*job) != PlanJob::State::kDone || !job->scene_plan)
    throw HttpError(409, "conflict", "plan '" + job->id + "' is not a finished plan on the scene");
  const ScenePlanResult& plan = *job->scene_plan;
  const std::string& text = req.params.at("motion");
  const std::optional<std::int64_t> index_of = integerFromText(text);
  if (!index_of || *index_of < 0 || *index_of >= static_cast<std::int64_t>(plan.motions.size())) {
    throw HttpError(404, "not_found",
                    "plan '" + job->id + "' has no motion '" + text.substr(0, 32) + "' (it has " +
                        std::to_string(plan.motions.size()) + ")",
                    "motion");
  }
  const int index = static_cast<int>(*index_of);
  const ActionMotion& m = plan.motions[static_cast<std::size_t>(index)];
  using nlohmann::ordered_json;
  ordered_json moves = ordered_json::array();
  for (const MotionSegment& seg : m.segments) {
    if (seg.kind != MotionSegment::Kind::kMove) continue;
    ordered_json path = ordered_json::array();
    for (const Eigen::VectorXd& q : seg.path) path.push_back(std::vector<double>(q.data(), q.data() + q.size()));
    moves.push_back(std::move(path));
  }
  // The swept volume out to the motion's place and back (Session::sweptVolume),
  // in the session of the scene as it is now.
  ordered_json swept = ordered_json::array();
  const std::string& place = m.to != job->scene_request.problem.home_location ? m.to : m.from;
  std::shared_ptr<const SceneState> state = scenes_.get(job->scene_name).current();
  if (state->session && place != job->scene_request.problem.home_location) {
    try {
      swept = hullsJson(state->session->sweptVolume(m.manipulator, place));
    } catch (const NotFoundError&) {
      // the manipulator or place is no longer in the scene: no volume
    }
  }
  // With ?frames=N: the arm's links at N configurations evenly along its
  // moves, for playing the motion back.
  ordered_json frames = ordered_json::array();
  const std::optional<std::int64_t> wanted = integerFromText(req.queryValue("frames", "0"));
  if (!wanted || *wanted < 0 || *wanted > kMaxMotionFrames)
    kBodyReader.fail("frames", "expected an integer in [0, " + std::to_string(kMaxMotionFrames) + "], got '" +
                                   req.queryValue("frames").substr(0, 32) + "'");
  std::vector<const Eigen::VectorXd*> points;
  for (const MotionSegment& seg : m.segments)
    if (seg.kind == MotionSegment::Kind::kMove)
      for (const Eigen::VectorXd& q : seg.path) points.push_back(&q);
  if (*wanted > 0 && !points.empty() && state->session) {
    const std::int64_t n = *wanted;
    const double last = static_cast<double>(points.size() - 1);
    for (std::int64_t k = 0; k < n; ++k) {
      // Evenly along the path points, straight between them (the paths are
      // piecewise linear in joint space).
      const double s = n == 1 ? 0.0 : last * static_cast<double>(k) / static_cast<double>(n - 1);
      const auto a = static_cast<std::size_t>(std::floor(s));
      const std::size_t b = std::min(a + 1, points.size() - 1);
      const Eigen::VectorXd q = *points[a] + (s - static_cast<double>(a)) * (*points[b] - *points[a]);
      JointsByRobot joints;
      for (std::size_t j = 0; j < m.joint_names.size(); ++j)
        joints[m.robot][m.joint_names[j]] = q[static_cast<Eigen::Index>(j)];
      try {
        for (const Session::SceneVolume& v : state->session->armVolumes(joints))
          if (v.name == m.manipulator) frames.push_back(hullsJson(v.volume));
      } catch (const Error&) {
        break;  // the robot's joints are no longer the scene's: no frames
      }
    }
  }
  ordered_json out{{"motion", index},
                   {"action", m.action},
                   {"manipulator", m.manipulator},
                   {"robot", m.robot},
                   {"from", m.from},
                   {"to", m.to},
                   {"seconds", m.seconds},
                   {"joint_names", m.joint_names},
                   {"moves", std::move(moves)},
                   {"swept", {{"hulls", std::move(swept)}}},
                   {"frames", std::move(frames)}};
  return Response::json(200, out.dump());
}

Response PlanRoutes::cancel(const Request& req) {
  const std::string& id = req.params.at("id");
  auto job = plans_.findKept(id);
  if (plans_.clustered()) {
    // Wherever it runs (this replica's heartbeat or another's passes it on).
    bool asked = plans_.cancelInCluster(id);
    if (job) asked = plans_.cancel(*job) || asked;
    if (!asked && !job && !plans_.stored(id)) plans_.find(id);  // 404
    return ok(json{{"plan_id", id}, {"cancelled", asked}});
  }
  if (!job && plans_.stored(id)) return ok(json{{"plan_id", id}, {"cancelled", false}});  // long done
  job = plans_.find(id);
  bool was_running = plans_.cancel(*job);
  return ok(json{{"plan_id", job->id}, {"cancelled", was_running}});
}

}  // namespace kvp::server
