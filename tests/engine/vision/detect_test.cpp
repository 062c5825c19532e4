// The detector scored on frames rendered from scenes (cli/scene_camera.h):
// the bartender scene and generated bars, with glass of several tints, fill
// levels, clutter, depth noise and holes and a lighting gradient. The
// targets of docs/vision.md: recall and precision >= 0.95, content right
// >= 0.95, position error median <= 1.5 cm and max <= 3 cm.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <memory>

#include "cli/scene_camera.h"
#include "core/error.h"
#include "kvp/scene_generate.h"
#include "vision/detect.h"

namespace kvp::cli {
namespace {

namespace fs = std::filesystem;

std::shared_ptr<const Session> sessionOf(const Scene& scene) {
  SessionOptions o;
  o.cache_folder = (fs::temp_directory_path() / "kvp_vision_test_volumes").string();
  fs::create_directories(o.cache_folder);
  return Session::create(std::make_shared<const Scene>(scene), o);
}

std::shared_ptr<const Session> bartender() {
  static auto s = sessionOf(Scene::fromFile(std::string(KVP_SOURCE_DIR) + "/models/bartender/scene.json"));
  return s;
}

std::shared_ptr<const Session> generated(int bottles, int arms, std::uint64_t seed) {
  const fs::path dir = fs::temp_directory_path() / "kvp_vision_test_scenes";
  fs::create_directories(dir);
  BartenderSceneOptions o;
  o.bottles = bottles, o.arms = arms, o.seed = seed;
  o.models_dir = std::string(KVP_SOURCE_DIR) + "/models/bartender";
  return sessionOf(Scene::fromJson(generateBartenderScene(o, dir.string()), "generated.json", dir.string()));
}

// A bottle counts when the whole of it is in the image (its box's corners
// project inside): those partly out of view may be found or not.
bool wholeInView(const vision::Camera& c, const vision::Vec3& base) {
  for (double dx : {-0.04, 0.04})
    for (double dy : {-0.04, 0.04})
      for (double dz : {0.0, 0.31}) {
        const auto p = c.project(base + vision::Vec3(dx, dy, dz));
        if (!p || p->u < 1 || p->v < 1 || p->u > c.width - 2 || p->v > c.height - 2) return false;
      }
  return true;
}

struct Score {
  int expected = 0, found = 0, detections = 0, false_detections = 0, content_right = 0, content_scored = 0;
  std::vector<double> errors;
  void add(const RenderedScene& r, const vision::DetectResult& d) {
    std::vector<bool> used(d.detections.size(), false);
    for (const RenderedObject& o : r.objects) {
      if (!o.bottle) continue;
      const bool counted = wholeInView(r.camera, o.position);
      expected += counted;
      // The nearest detection within 5 cm.
      int best = -1;
      double best_d = 0.05;
      for (std::size_t i = 0; i < d.detections.size(); ++i) {
        const double e = (d.detections[i].position - o.position).head<2>().norm();
        if (!used[i] && e < best_d) best = static_cast<int>(i), best_d = e;
      }
      if (best < 0) continue;
      used[static_cast<std::size_t>(best)] = true;
      if (!counted) continue;
      ++found;
      errors.push_back(best_d);
      ++content_scored;
      content_right += d.detections[static_cast<std::size_t>(best)].full == !o.empty;
    }
    detections += static_cast<int>(d.detections.size());
    for (bool u : used) false_detections += !u;
  }
  double median() {
    if (errors.empty()) return 1e9;
    std::sort(errors.begin(), errors.end());
    return errors[errors.size() / 2];
  }
};

TEST(Detect, FindsBottlesAndTellsFullFromEmptyOnRenderedBars) {
  Score score;
  int frames = 0;
  auto run = [&](const Session& session, const std::string& sensor, std::uint64_t seed, int clutter) {
    SceneRenderOptions o;
    o.seed = seed;
    o.clutter = clutter;
    o.render.gradient = 0.2 + 0.1 * static_cast<double>(seed % 4);
    o.render.depth_noise = 0.001 * static_cast<double>(1 + seed % 3);
    o.render.hole_fraction = 0.02;
    // Half the bottles empty, by seed.
    for (const SceneObject& obj : session.scene().objects())
      o.empty[obj.name] = (std::hash<std::string>{}(obj.name) + seed) % 2 == 0;
    const RenderedScene r = renderScene(session, sensor, o);
    const vision::DetectResult d = vision::detect(r.frame, r.camera, vision::VisionConfig{});
    score.add(r, d);
    ++frames;
  };
  for (std::uint64_t seed = 1; seed <= 6; ++seed) run(*bartender(), "camera", seed, static_cast<int>(seed % 4));
  for (std::uint64_t seed = 1; seed <= 2; ++seed) {
    const auto s = generated(8, 3, seed);
    for (const Sensor& c : s->scene().sensors()) run(*s, c.name, seed, 2);
  }
  const auto big = generated(12, 4, 3);
  for (const Sensor& c : big->scene().sensors()) run(*big, c.name, 7, 3);

  ASSERT_GT(score.expected, 30);
  const double recall = static_cast<double>(score.found) / score.expected;
  const double precision =
      score.detections ? 1.0 - static_cast<double>(score.false_detections) / score.detections : 0.0;
  const double content = static_cast<double>(score.content_right) / std::max(1, score.content_scored);
  const double median = score.median();
  const double worst = score.errors.empty() ? 1e9 : score.errors.back();
  std::printf(
      "vision: %d frames, %d bottles in full view: recall %.3f, precision %.3f, content %.3f, "
      "position error median %.1f mm, max %.1f mm\n",
      frames, score.expected, recall, precision, content, median * 1000, worst * 1000);
  EXPECT_GE(recall, 0.95);
  EXPECT_GE(precision, 0.95);
  EXPECT_GE(content, 0.95);
  EXPECT_LE(median, 0.015);
  EXPECT_LE(worst, 0.03);
}

// Something in front of a bottle's top (a shelf reaching over it): the
// bottle is found where it stands, or said to be partly seen.
TEST(Detect, ABottleHalfHiddenUnderAShelfIsFoundOrSaidPartlySeen) {
  SceneRenderOptions o;
  o.render.depth_noise = 0.001;
  RenderedScene r = renderScene(*bartender(), "camera", o);
  const RenderedObject& b0 = r.objects.front();  // bottle0 at far_left
  vision::RenderBody shelf;
  geometry::Pose at = geometry::Pose::Identity();
  at.translation() = b0.position + vision::Vec3(0.0, 0.06, 0.45);  // over the bottle's +y half
  shelf.volume.bodies.push_back(geometry::ConvexBody::box(vision::Vec3(0.3, 0.1, 0.02)).transformed(at));
  shelf.colour = {90, 90, 90};
  r.bodies.push_back(shelf);
  const vision::Frame frame = vision::render(r.camera, r.bodies, o.render);
  const vision::DetectResult d = vision::detect(frame, r.camera, vision::VisionConfig{});
  bool seen = false;
  for (const vision::Detection& det : d.detections) {
    const double e = (det.position - b0.position).head<2>().norm();
    if (e < 0.1) {
      seen = true;
      EXPECT_TRUE(e <= 0.03 || det.partial) << "error " << e << " m and not flagged partial";
    }
  }
  // Not seen at all is allowed only if most of it is hidden: it is not.
  EXPECT_TRUE(seen);
}

// A bottle at the image's border: never reported somewhere else.
TEST(Detect, ABottlePartlyOutOfViewIsNeverMisplaced) {
  SceneRenderOptions o;
  RenderedScene r = renderScene(*bartender(), "camera", o);
  // Turn the camera so that far_left's bottle sits on the left border.
  for (double shift : {0.0, 0.02, 0.04, 0.06}) {
    vision::Camera c = r.camera;
    c.cx = r.camera.cx - 8.0 - shift * 400;
    const vision::Frame frame = vision::render(c, r.bodies, o.render);
    const vision::DetectResult d = vision::detect(frame, c, vision::VisionConfig{});
    for (const vision::Detection& det : d.detections) {
      double nearest = 1e9;
      for (const RenderedObject& obj : r.objects)
        if (obj.bottle) nearest = std::min(nearest, (det.position - obj.position).head<2>().norm());
      EXPECT_TRUE(nearest <= 0.03 || det.partial) << "a detection " << nearest << " m from every bottle";
    }
  }
}

TEST(Detect, NoBottlesNoDetectionsAndNoSurfaceAnError) {
  SceneRenderOptions o;
  RenderedScene r = renderScene(*bartender(), "camera", o);
  // Only the counter and the rack (the obstacles come first): nothing is a bottle.
  std::vector<vision::RenderBody> bare(r.bodies.begin(), r.bodies.begin() + 2);
  const vision::DetectResult d =
      vision::detect(vision::render(r.camera, bare, o.render), r.camera, vision::VisionConfig{});
  EXPECT_TRUE(d.detections.empty());
  EXPECT_NEAR(d.surface_z, 0.9, 0.005);
  // Depth that is all one wall seen edge-on: readings, no surface.
  vision::Frame wall = vision::render(r.camera, bare, o.render);
  for (int v = 0; v < wall.depth.rows; ++v)
    for (int u = 0; u < wall.depth.cols; ++u)
      wall.depth.at<std::uint16_t>(v, u) = static_cast<std::uint16_t>(300 + 4 * u + 3 * v);
  vision::VisionConfig strict;
  strict.surface_tolerance = 0.001;
  EXPECT_THROW(vision::detect(wall, r.camera, strict), ValidationError);
}

TEST(Associate, NearestFirstEachOnceWithinTheTolerance) {
  std::vector<vision::Detection> d(3);
  d[0].position = {0.0, 0.0, 0.9};
  d[1].position = {0.03, 0.0, 0.9};
  d[2].position = {1.0, 0.0, 0.9};
  const std::vector<vision::KnownObject> known{{"a", {0.035, 0.0, 0.9}}, {"b", {-0.02, 0.0, 0.9}}};
  vision::associate(d, known, vision::VisionConfig{});
  EXPECT_EQ(d[1].object, "a");  // 5 mm: the nearest pair goes first
  EXPECT_EQ(d[0].object, "b");
  EXPECT_EQ(d[2].object, "");  // 1 m from everything: a new bottle
}

}  // namespace
}  // namespace kvp::cli
