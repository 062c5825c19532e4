// DDS samples as any process on the domain may send them: the bytes decode
// (FuzzedDataProvider) into a run of client/dds/types.h samples — names near
// and past the length bounds, NaN, infinities and huge numbers, vectors of
// mismatched lengths, quaternions near unit length — and each is checked with
// dds::validate, as kvp_dds hands them to the server. A
// kvp::ValidationError is the expected refusal.
//
// Detections that pass go on as kvp-server takes them: into an object table
// under DdsBridge's rules (server/dds_bridge.cpp: kMaxObjects, attributes
// merged by name up to kMaxObjectAttributes), then each detected object
// through editForDetection against the bartender scene, one after another on
// the scene each edit makes. editForDetection never throws for a bad
// detection (server/scene_detections.h), so any exception from it is a
// finding; so is an edit that contradicts itself, or a pose validate accepts
// and scenePose refuses.
#include <fuzzer/FuzzedDataProvider.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "dds/validate.h"
#include "fuzz_target.h"
#include "kvp/scene.h"
#include "server/scene_detections.h"

namespace {

namespace dds = kvp::dds;
using kvp::server::DdsBridge;
using kvp::server::ObjectInfo;

constexpr int kMaxSamples = 32;  // per input
constexpr int kMaxEdits = 64;    // editForDetection calls per input

const kvp::Scene& bartender() {
  static const kvp::Scene scene = kvp::Scene::fromFile(KVP_SOURCE_DIR "/models/bartender/scene.json");
  return scene;
}

[[noreturn]] void finding(const std::string& what) {
  std::fprintf(stderr, "fuzz_dds: %s\n", what.c_str());
  std::abort();
}

// The names the scene and the server know, so that samples reach past the
// first checks: robots, joints, objects, types, locations, attributes.
const std::vector<std::string>& knownNames() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> out{
        "arm_left", "arm_right", "camera",       "bottle", "isEmptyBottle", "true", "false", "bottle4",
        "b9",       "0bad",      "shoulder_pan", "elbow",  "wrist_1",       "c1",   "r1",    "isEmptyBottle(bottle0)"};
    for (const auto& o : bartender().objects()) out.push_back(o.name);
    for (const auto& l : bartender().locations()) out.push_back(l.name);
    return out;
  }();
  return names;
}

std::string text(FuzzedDataProvider& in) {
  switch (in.ConsumeIntegralInRange(0, 4)) {
    case 0: return knownNames()[in.ConsumeIntegralInRange<std::size_t>(0, knownNames().size() - 1)];
    case 1: return in.ConsumeRandomLengthString(300);
    case 2: {  // at and just past the name bound
      const auto n = in.ConsumeIntegralInRange<std::size_t>(dds::kMaxNameLength - 1, dds::kMaxNameLength + 1);
      return std::string(n, in.ConsumeIntegral<char>());
    }
    case 3: {  // at and just past the text bound
      const auto n = in.ConsumeIntegralInRange<std::size_t>(dds::kMaxTextLength - 1, dds::kMaxTextLength + 1);
      return std::string(n, in.ConsumeIntegral<char>());
    }
    default: return "";
  }
}

// A name the scene knows half of the time: detections get past validate.
std::string name(FuzzedDataProvider& in) {
  return in.ConsumeBool() ? knownNames()[in.ConsumeIntegralInRange<std::size_t>(0, knownNames().size() - 1)] : text(in);
}

double number(FuzzedDataProvider& in) {
  using L = std::numeric_limits<double>;
  static const double kSpecial[] = {
      L::quiet_NaN(), L::infinity(), -L::infinity(),  0.0,   -0.0,  1.0,   -1.0,   0.5,         L::max(),
      -L::max(),      L::min(),      L::denorm_min(), 1e300, 1.001, 0.999, 1.0009, L::epsilon()};
  switch (in.ConsumeIntegralInRange(0, 3)) {
    case 0: return kSpecial[in.ConsumeIntegralInRange<std::size_t>(0, std::size(kSpecial) - 1)];
    case 1: return in.ConsumeFloatingPoint<double>();
    case 2: return in.ConsumeFloatingPointInRange(-2.0, 2.0);
    default: return in.ConsumeProbability<double>();
  }
}

// Half of the time 0 to 4; otherwise up to just past `max`.
std::size_t count(FuzzedDataProvider& in, std::size_t max) {
  return in.ConsumeBool() ? in.ConsumeIntegralInRange<std::size_t>(0, 4)
                          : in.ConsumeIntegralInRange<std::size_t>(0, max + 2);
}

std::vector<std::string> names(FuzzedDataProvider& in, std::size_t max) {
  std::vector<std::string> out(count(in, max));
  for (std::size_t i = 0; i < out.size(); ++i) out[i] = in.ConsumeBool() ? "j" + std::to_string(i) : text(in);
  return out;
}

// Usually one value per name (what a well-behaved sender writes).
std::vector<double> values(FuzzedDataProvider& in, std::size_t n) {
  std::vector<double> out(in.ConsumeBool() ? n : count(in, dds::kMaxJoints));
  for (auto& v : out) v = in.ConsumeBool() ? in.ConsumeFloatingPointInRange(-3.2, 3.2) : number(in);
  return out;
}

dds::Pose pose(FuzzedDataProvider& in) {
  dds::Pose p;
  switch (in.ConsumeIntegralInRange(0, 2)) {
    case 0: {  // at a scene location, a little off
      const auto& locations = bartender().locations();
      const auto& l = locations[in.ConsumeIntegralInRange<std::size_t>(0, locations.size() - 1)];
      const Eigen::Quaterniond q(l.pose.linear());
      p = {l.pose.translation().x() + in.ConsumeFloatingPointInRange(-0.02, 0.02),
           l.pose.translation().y(),
           l.pose.translation().z(),
           q.x(),
           q.y(),
           q.z(),
           q.w()};
      break;
    }
    case 1: {  // any numbers, normalised when that is possible
      p = {number(in), number(in), number(in), number(in), number(in), number(in), number(in)};
      const double norm = std::sqrt(p.qx * p.qx + p.qy * p.qy + p.qz * p.qz + p.qw * p.qw);
      if (std::isfinite(norm) && norm > 0) {
        p.qx /= norm;
        p.qy /= norm;
        p.qz /= norm;
        p.qw /= norm;
      }
      break;
    }
    default: p = {number(in), number(in), number(in), number(in), number(in), number(in), number(in)};
  }
  return p;
}

dds::Detections detections(FuzzedDataProvider& in) {
  dds::Detections d{name(in), {}, in.ConsumeIntegral<std::uint64_t>()};
  d.objects.resize(count(in, dds::kMaxDetected));
  for (auto& o : d.objects) {
    o.object = name(in);
    o.type = in.ConsumeBool() ? "bottle" : text(in);
    o.pose = pose(in);
    o.attributes.resize(count(in, dds::kMaxAttributes));
    for (auto& a : o.attributes) {
      a.name = in.ConsumeBool() ? "isEmptyBottle" : text(in);
      a.value = in.ConsumeBool() ? (in.ConsumeBool() ? "true" : "false") : text(in);
    }
    o.confidence = in.ConsumeBool() ? in.ConsumeProbability<double>() : number(in);
  }
  return d;
}

template <class Sample>
bool valid(const Sample& sample) {
  try {
    dds::validate(sample);
    return true;
  } catch (const kvp::ValidationError&) {
    return false;
  }
}

// What the server makes of valid detections, as one input's run goes on.
struct World {
  std::map<std::string, ObjectInfo> objects;  // DdsBridge's object table
  kvp::Scene scene = bartender();
  std::set<std::string> held;
  std::map<std::string, std::string> plan_places;
  int edits = 0;

  void take(const dds::Detections& d) {
    for (const dds::Detection& o : d.objects) {
      if (!kvp::server::scenePose(o.pose)) finding("validate accepted a pose that scenePose refuses");
      auto it = objects.find(o.object);
      if (it == objects.end()) {
        if (objects.size() >= DdsBridge::kMaxObjects) continue;
        it = objects.emplace(o.object, ObjectInfo{}).first;
      }
      ObjectInfo& info = it->second;
      info.object = o.object;
      info.type = o.type;
      info.sensor = d.sensor;
      info.pose = o.pose;
      info.confidence = o.confidence;
      for (const dds::Attribute& a : o.attributes) {
        if (info.attributes.size() >= DdsBridge::kMaxObjectAttributes && !info.attributes.count(a.name)) continue;
        info.attributes[a.name] = a.value;
      }
      if (edits++ < kMaxEdits) edit(info);
    }
  }

  void edit(const ObjectInfo& info) {
    const bool known = scene.findObject(info.object) >= 0;
    kvp::server::DetectionEdit e = kvp::server::editForDetection(scene, info, held, plan_places);
    if ((e.added || e.moved) && !e.scene) finding("'" + info.object + "': added or moved without a scene");
    if (e.added && known) finding("'" + info.object + "': added, but the scene knew it");
    if (e.refuse_object && (e.scene || known)) finding("'" + info.object + "': refused for good, yet edited or known");
    if (e.scene && e.scene->findObject(info.object) < 0) finding("'" + info.object + "': edited scene lacks it");
    if (e.scene) scene = std::move(*e.scene);
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  FuzzedDataProvider in(data, size);
  World world;
  for (std::size_t n = count(in, 3); n > 0; --n) world.held.insert(text(in));
  for (std::size_t n = count(in, 3); n > 0; --n) world.plan_places[text(in)] = text(in);
  for (int s = 0; s < kMaxSamples && in.remaining_bytes() > 0; ++s) {
    switch (in.ConsumeIntegralInRange(0, 6)) {
      case 0: {
        dds::JointState j{text(in), names(in, dds::kMaxJoints), {}, {}, in.ConsumeIntegral<std::uint64_t>()};
        j.positions = values(in, j.names.size());
        j.velocities = in.ConsumeBool() ? std::vector<double>{} : values(in, j.names.size());
        valid(j);
        break;
      }
      case 1: {
        dds::JointTrajectory t{text(in), text(in), names(in, dds::kMaxJoints), {}};
        t.points.resize(count(in, 8));
        double time = 0.0;
        for (auto& p : t.points) {
          p.positions = values(in, t.names.size());
          if (in.ConsumeBool()) p.velocities = values(in, t.names.size());
          if (in.ConsumeBool()) p.accelerations = values(in, t.names.size());
          p.time_from_start = in.ConsumeBool() ? (time += in.ConsumeFloatingPointInRange(0.0, 1.0)) : number(in);
        }
        valid(t);
        break;
      }
      case 2: valid(dds::GripperCommand{text(in), text(in), in.ConsumeBool()}); break;
      case 3: {
        const auto state = static_cast<dds::CommandState>(
            in.ConsumeIntegralInRange<int>(0, static_cast<int>(dds::CommandState::kRejected)));
        valid(dds::CommandStatus{text(in), text(in), state, number(in), text(in), in.ConsumeIntegral<std::uint64_t>()});
        break;
      }
      case 4: {
        const dds::Detections d = detections(in);
        if (valid(d)) world.take(d);
        break;
      }
      case 5: valid(dds::SenseRequest{text(in), text(in)}); break;
      default: valid(dds::SenseResult{text(in), text(in), text(in), number(in)}); break;
    }
  }
  return 0;
}
