// kvp-fake-vision: a vision node on DDS, built on libkvpdriver. Publishes
// Detections of the scene's objects (their scene poses) at --rate Hz from
// one sensor, answers SenseRequests "pred(object)" from a truth file, and can
// add objects at given times.
//
// Truth file (JSON): {"<attribute>": {"<object>": true|false, ...}, ...},
// e.g. {"isEmptyBottle": {"bottle0": true, "bottle1": false}}. Objects must
// be in the scene or added with --add-object. A request the truth file does
// not answer gets the value "unknown" with confidence 0.
//
// --add-object NAME:TYPE:LOCATION@T  from T s after start, NAME (of object
//   type TYPE) is detected at the named LOCATION.
// --move NAME:LOCATION@T, --move NAME:X,Y,Z@T  from T s after start, NAME (a
//   scene object or one of --add-object) is detected at the named LOCATION's
//   pose, or at X,Y,Z (metres, world frame; its orientation kept). Several
//   moves of one object: the latest one due wins.
// --with-attributes  detections also carry the truth file's attributes (then
//   the server needs no sense requests).
//
// Exit codes: 0 on SIGINT/SIGTERM or after --exit-after; 2 on bad input.

#include <CLI/CLI.hpp>
#include <Eigen/Geometry>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <csignal>
#include <fstream>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <regex>
#include <sstream>
#include <thread>

#include "core/error.h"
#include "driver/driver.h"
#include "kvp/scene.h"

namespace {

std::atomic<bool> g_stop{false};
void onSignal(int) { g_stop.store(true); }
using Clock = std::chrono::steady_clock;

struct Added {
  std::string name, type, location;
  double at = 0.0;
};

struct Move {
  std::string name;
  std::optional<std::string> location;     // a named location, or
  kvp::Vec3 position = kvp::Vec3::Zero();  // a position (m, world frame)
  double at = 0.0;
};

// object -> attribute -> value
using Truth = std::map<std::string, std::map<std::string, bool>>;

// A finite number written in full (std::stod alone accepts "1.5x" as 1.5).
double parseNumber(const std::string& text, const std::string& option, const std::string& what) {
  std::size_t used = 0;
  double v = 0.0;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (text.empty() || used != text.size() || !std::isfinite(v))
    throw kvp::ValidationError(option + ": " + what + " '" + text + "' is not a number");
  return v;
}

double parseSeconds(const std::string& text, const std::string& option) {
  const double t = parseNumber(text, option, "time");
  if (t < 0.0) throw kvp::ValidationError(option + ": time " + text + " s is negative");
  return t;
}

Added parseAdded(const std::string& text, const kvp::Scene& scene) {
  static const std::regex form(R"(^([A-Za-z_][A-Za-z0-9_]*):([A-Za-z_][A-Za-z0-9_]*):([A-Za-z_][A-Za-z0-9_]*)@(.*)$)");
  std::smatch m;
  if (!std::regex_match(text, m, form))
    throw kvp::ValidationError("--add-object '" + text + "': expected NAME:TYPE:LOCATION@SECONDS");
  Added a{m[1], m[2], m[3], parseSeconds(m[4], "--add-object '" + text + "'")};
  if (scene.findObject(a.name) >= 0) throw kvp::ValidationError("--add-object " + a.name + ": already in the scene");
  if (scene.findObjectType(a.type) < 0)
    throw kvp::ValidationError("--add-object " + a.name + ": no object type '" + a.type + "'");
  if (scene.findLocation(a.location) < 0)
    throw kvp::ValidationError("--add-object " + a.name + ": no location '" + a.location + "'");
  return a;
}

Move parseMove(const std::string& text, const kvp::Scene& scene, const std::vector<Added>& added) {
  static const std::regex form(R"(^([A-Za-z_][A-Za-z0-9_]*):([^@]+)@(.*)$)");
  static const std::regex name(R"(^[A-Za-z_][A-Za-z0-9_]*$)");
  const std::string option = "--move '" + text + "'";
  std::smatch m;
  if (!std::regex_match(text, m, form))
    throw kvp::ValidationError(option + ": expected NAME:LOCATION@SECONDS or NAME:X,Y,Z@SECONDS");
  Move move{m[1], std::nullopt, kvp::Vec3::Zero(), parseSeconds(m[3], option)};
  bool known = scene.findObject(move.name) >= 0;
  for (const Added& a : added) known |= a.name == move.name;
  if (!known) throw kvp::ValidationError(option + ": no object '" + move.name + "' in the scene or --add-object");
  const std::string where = m[2];
  if (std::regex_match(where, name)) {
    if (scene.findLocation(where) < 0) throw kvp::ValidationError(option + ": no location '" + where + "'");
    move.location = where;
    return move;
  }
  std::vector<std::string> parts;
  std::stringstream in(where);
  for (std::string part; std::getline(in, part, ',');) parts.push_back(part);
  if (parts.size() != 3 || where.back() == ',')
    throw kvp::ValidationError(option + ": '" + where + "' is neither a location name nor X,Y,Z (3 numbers)");
  for (int i = 0; i < 3; ++i) move.position[i] = parseNumber(parts[static_cast<std::size_t>(i)], option, "coordinate");
  return move;
}

Truth readTruth(const std::string& file, const kvp::Scene& scene, const std::vector<Added>& added) {
  std::ifstream in(file);
  if (!in) throw kvp::NotFoundError("truth file " + file + ": cannot open");
  std::stringstream text;
  text << in.rdbuf();
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text.str());
  } catch (const nlohmann::json::parse_error& e) {
    throw kvp::ParseError(std::string("truth file: ") + e.what(), kvp::Location{file, 0, 0, ""});
  }
  if (!j.is_object()) throw kvp::ValidationError("expected an object {attribute: {object: bool}}", {file, 0, 0, ""});
  Truth truth;
  for (const auto& [attribute, objects] : j.items()) {
    if (!objects.is_object()) throw kvp::ValidationError("expected an object {object: bool}", {file, 0, 0, attribute});
    for (const auto& [object, value] : objects.items()) {
      const std::string where = attribute + "." + object;
      bool known = scene.findObject(object) >= 0;
      for (const Added& a : added) known |= a.name == object;
      if (!known)
        throw kvp::ValidationError("no object '" + object + "' in the scene or --add-object", {file, 0, 0, where});
      if (!value.is_boolean())
        throw kvp::ValidationError("expected true or false, got " + value.dump(), {file, 0, 0, where});
      truth[object][attribute] = value.get<bool>();
    }
  }
  return truth;
}

kvp::dds::Pose toDds(const kvp::Pose& p) {
  const Eigen::Quaterniond q(p.rotation());
  return {p.translation().x(), p.translation().y(), p.translation().z(), q.x(), q.y(), q.z(), q.w()};
}

}  // namespace

int main(int argc, char** argv) {
  std::string scene_file, truth_file, sensor;
  int domain = 0;
  double rate = 10.0, exit_after = -1;
  bool with_attributes = false;
  std::vector<std::string> add, moves;
  CLI::App app{"kvp-fake-vision: detections and sensing from a truth file, on DDS"};
  app.add_option("--scene", scene_file, "scene file (JSON)")->required()->check(CLI::ExistingFile);
  app.add_option("--truth", truth_file, "truth file (JSON)")->required()->check(CLI::ExistingFile);
  app.add_option("--dds-domain", domain, "DDS domain id")->required()->check(CLI::Range(0, 232));
  app.add_option("--add-object", add, "NAME:TYPE:LOCATION@SECONDS (repeatable)");
  app.add_option("--move", moves, "NAME:LOCATION@SECONDS or NAME:X,Y,Z@SECONDS (repeatable)");
  app.add_option("--rate", rate, "Detections rate (Hz)")->check(CLI::Range(0.1, 100.0));
  app.add_option("--sensor", sensor, "sensor name (default: the scene's first sensor)");
  app.add_flag("--with-attributes", with_attributes, "detections carry the truth file's attributes");
  app.add_option("--exit-after", exit_after, "exit after S s (tests)")->check(CLI::PositiveNumber);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  std::signal(SIGINT, onSignal);
  std::signal(SIGTERM, onSignal);
  try {
    const kvp::Scene scene = kvp::Scene::fromFile(scene_file, kvp::SceneOptions::withoutRobots());
    std::vector<Added> added;
    for (const std::string& a : add) added.push_back(parseAdded(a, scene));
    std::vector<Move> moved;
    for (const std::string& m : moves) moved.push_back(parseMove(m, scene, added));
    // The latest move due wins: apply them in time order.
    std::stable_sort(moved.begin(), moved.end(), [](const Move& a, const Move& b) { return a.at < b.at; });
    const Truth truth = readTruth(truth_file, scene, added);
    if (sensor.empty()) sensor = scene.sensors().empty() ? "fake-vision" : scene.sensors().front().name;

    kvp::driver::DriverCallbacks callbacks;
    callbacks.on_sense_request = [&truth](const kvp::dds::SenseRequest& r) -> std::optional<kvp::dds::SenseResult> {
      static const std::regex unary(R"(^\s*([A-Za-z_][A-Za-z0-9_]*)\s*\(\s*([A-Za-z_][A-Za-z0-9_]*)\s*\)\s*$)");
      std::smatch m;
      kvp::dds::SenseResult out{r.request_id, r.fluent, "unknown", 0.0};
      if (std::regex_match(r.fluent, m, unary)) {
        auto o = truth.find(m[2]);
        if (o != truth.end()) {
          auto a = o->second.find(m[1]);
          if (a != o->second.end()) out.value = a->second ? "true" : "false", out.confidence = 1.0;
        }
      }
      std::cout << "sense " << r.request_id << " " << r.fluent << " -> " << out.value << std::endl;
      return out;
    };
    kvp::driver::Driver driver({domain, "kvp-fake-vision", {}}, std::move(callbacks));
    std::cout << "kvp-fake-vision: ready on DDS domain " << domain << ", sensor " << sensor << std::endl;

    auto detection = [&](const std::string& name, const std::string& type, const kvp::Pose& pose) {
      kvp::dds::Detection d{name, type, toDds(pose), {}, 1.0};
      if (with_attributes)
        if (auto it = truth.find(name); it != truth.end())
          for (const auto& [attribute, value] : it->second)
            d.attributes.push_back({attribute, value ? "true" : "false"});
      return d;
    };
    const Clock::time_point begin = Clock::now();
    auto next = begin;
    while (!g_stop.load()) {
      const double now = std::chrono::duration<double>(Clock::now() - begin).count();
      if (exit_after > 0 && now >= exit_after) break;
      auto locationPose = [&](const std::string& l) {
        return scene.locations()[static_cast<std::size_t>(scene.findLocation(l))].pose;
      };
      auto poseNow = [&](const std::string& name, kvp::Pose pose) {
        for (const Move& m : moved) {
          if (m.name != name || now < m.at) continue;
          if (m.location)
            pose = locationPose(*m.location);
          else
            pose.translation() = m.position;
        }
        return pose;
      };
      kvp::dds::Detections out{sensor, {}, 0};
      for (const kvp::SceneObject& o : scene.objects())
        out.objects.push_back(
            detection(o.name, scene.objectTypes()[static_cast<std::size_t>(o.type)].name, poseNow(o.name, o.pose)));
      for (const Added& a : added)
        if (now >= a.at) out.objects.push_back(detection(a.name, a.type, poseNow(a.name, locationPose(a.location))));
      driver.publishDetections(out);
      next += std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / rate));
      std::this_thread::sleep_until(next);
    }
  } catch (const kvp::Error& e) {
    std::cerr << "kvp-fake-vision: error: " << e.what() << "\n";
    return 2;
  }
  return 0;
}
