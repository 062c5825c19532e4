#include "server/routes_plan.h"

#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "core/error.h"
#include "core/timing.h"
#include "knowledge/parser.h"
#include "knowledge/report.h"
#include "knowledge/search/search.h"
#include "knowledge/task.h"
#include "knowledge/validate.h"
#include "server/request_body.h"

namespace kvp::server {

using nlohmann::json;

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

Response PlanRoutes::post(const Request& req) {
  json body = parseBody(req);
  kBodyReader.checkFields(body, "", {"domain", "problem", "goal", "search", "limits", "wait", "validate"});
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

  auto job = plans_.newJob();
  if (pr.scene) {
    auto state = scenes_.current();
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
  // A waiting request holds an HTTP thread (PlanQueue::reserveWait).
  std::unique_ptr<PlanQueue::WaitSlot> waiting;
  if (pr.wait) waiting = plans_.reserveWait();
  plans_.submit(job);
  if (!pr.wait) return Response::json(202, withId(*job, PlanJob::State::kQueued, "{}"));
  plans_.wait(*job);
  return Response::json(job->http_status,
                        job->http_status == 200 ? withId(*job, PlanJob::State::kDone, job->body) : job->body);
}

Response PlanRoutes::get(const Request& req) {
  auto job = plans_.find(req.params.at("id"));
  std::string format = req.queryValue("format", "json");
  if (format != "json" && format != "text" && format != "dot") {
    kBodyReader.fail("format", "unknown format '" + format + "' (expected json, text or dot)");
  }
  PlanJob::State state = plans_.state(*job);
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

Response PlanRoutes::cancel(const Request& req) {
  auto job = plans_.find(req.params.at("id"));
  bool was_running = plans_.cancel(*job);
  return ok(json{{"plan_id", job->id}, {"cancelled", was_running}});
}

}  // namespace kvp::server
