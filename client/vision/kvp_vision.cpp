// kvp-vision: the vision node (docs/vision.md, "The node"). Reads RGB-D
// frames — the newest pair <prefix>rgb.png + <prefix>depth.png of a folder it
// watches, or an OpenNI2 RGB-D device through OpenCV's VideoCapture — finds
// the bottles in each (engine/vision), matches them to the scene's objects,
// publishes them on kvp/vision/detections and answers kvp/sense/request
// "<empty_fluent>(object)" from the latest frame: "true" when that bottle is
// empty, "false" when full, "unknown" (confidence 0) when the latest frame
// does not show it — never a guess. Before its first frame it does not
// answer (the server asks again until its sense timeout).
//
// Bottles the scene does not know get names of their own (<type>_v<k>),
// followed from frame to frame within VisionConfig::match_tolerance and
// forgotten after 10 s unseen (at most 64 kept): kvp-server adds them as new
// objects.
//
// Exit codes: 0 on SIGINT/SIGTERM or after --exit-after; 2 on bad input.

#include <CLI/CLI.hpp>
#include <Eigen/Geometry>
#include <algorithm>
#include <atomic>
#include <cctype>
#include <chrono>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <iostream>
#include <map>
#include <mutex>
#include <opencv2/videoio.hpp>
#include <optional>
#include <thread>
#include <utility>
#include <vector>

#include "cli/scene_camera.h"
#include "core/error.h"
#include "driver/driver.h"
#include "vision/detect.h"

namespace {

namespace fs = std::filesystem;
using namespace kvp;
using Clock = std::chrono::steady_clock;

std::atomic<bool> g_stop{false};
void onSignal(int) { g_stop.store(true); }

// The newest frame pair in a folder, and when it was written.
struct FramePair {
  std::string rgb, depth;
  fs::file_time_type written;
};

std::optional<FramePair> newestPair(const fs::path& dir) {
  std::optional<FramePair> best;
  std::error_code ec;
  fs::directory_iterator it(dir, ec), end;
  for (; !ec && it != end; it.increment(ec)) {
    const fs::directory_entry& e = *it;
    const std::string name = e.path().filename().string();
    for (const char* ending : {"rgb.png", "rgb.jpg"}) {
      const std::string end(ending);
      if (name.size() < end.size() || name.compare(name.size() - end.size(), end.size(), end) != 0) continue;
      const fs::path depth = dir / (name.substr(0, name.size() - end.size()) + "depth.png");
      if (!fs::is_regular_file(depth, ec)) continue;
      const auto written = std::max(fs::last_write_time(e.path(), ec), fs::last_write_time(depth, ec));
      if (!best || written > best->written) best = FramePair{e.path().string(), depth.string(), written};
    }
  }
  return best;
}

// "pred(object)" as (pred, object), names [A-Za-z_][A-Za-z0-9_]*, spaces
// allowed around them; nullopt otherwise. By hand: the text comes from the
// network, and std::regex recurses per character.
std::optional<std::pair<std::string, std::string>> unaryFluent(const std::string& text) {
  std::size_t i = 0;
  auto spaces = [&] {
    while (i < text.size() && std::isspace(static_cast<unsigned char>(text[i]))) ++i;
  };
  auto name = [&]() -> std::optional<std::string> {
    const std::size_t start = i;
    if (i >= text.size() || !(std::isalpha(static_cast<unsigned char>(text[i])) || text[i] == '_')) return std::nullopt;
    while (i < text.size() && (std::isalnum(static_cast<unsigned char>(text[i])) || text[i] == '_')) ++i;
    return text.substr(start, i - start);
  };
  spaces();
  auto pred = name();
  spaces();
  if (!pred || i >= text.size() || text[i++] != '(') return std::nullopt;
  spaces();
  auto object = name();
  spaces();
  if (!object || i >= text.size() || text[i++] != ')') return std::nullopt;
  spaces();
  if (i != text.size()) return std::nullopt;
  return std::make_pair(*pred, *object);
}

// A bottle the scene does not know, under the name the node gave it.
struct NewBottle {
  vision::KnownObject at;
  Clock::time_point seen;
};
// Names of new bottles are kept while they are seen: one unseen this long
// is forgotten, and at most this many are kept (the oldest seen goes).
constexpr double kForgetNewAfter = 10.0;  // s
constexpr std::size_t kMaxNewBottles = 64;

// What the node saw last: object -> detection.
struct Seen {
  std::mutex mutex;
  std::map<std::string, vision::Detection> latest;
  bool any = false;
};

}  // namespace

int main(int argc, char** argv) {
  std::string scene_file, sensor, camera_file, config_file, frames_dir;
  int device = -1, domain = 0;
  double rate = 5.0, exit_after = -1;
  bool with_attributes = false;
  CLI::App app{"kvp-vision: bottles in RGB-D frames, full or empty, on DDS"};
  app.add_option("--scene", scene_file, "scene file (JSON): the objects detections are matched to")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--sensor", sensor, "the scene's sensor this camera is (default: the first)");
  app.add_option("--camera", camera_file, "camera file (default: <frames>/camera.json, else the sensor's)");
  app.add_option("--config", config_file, "vision configuration (JSON)");
  auto* frames =
      app.add_option("--frames", frames_dir, "folder of frames: the newest <prefix>rgb.png + <prefix>depth.png");
  auto* dev = app.add_option("--device", device, "an OpenNI2 RGB-D device (OpenCV VideoCapture index)");
  frames->excludes(dev);
  app.add_option("--dds-domain", domain, "DDS domain id")->required()->check(CLI::Range(0, 232));
  app.add_option("--rate", rate, "frames read and detections published per second")->check(CLI::Range(0.1, 60.0));
  app.add_flag("--with-attributes", with_attributes, "detections also carry <empty_fluent> (no sense requests needed)");
  app.add_option("--exit-after", exit_after, "exit after S s (tests)")->check(CLI::PositiveNumber);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  if (frames_dir.empty() && device < 0) {
    std::cerr << "kvp-vision: error: give --frames DIR or --device N\n";
    return 2;
  }
  std::signal(SIGINT, onSignal);
  std::signal(SIGTERM, onSignal);
  try {
    const Scene scene = Scene::fromFile(scene_file, SceneOptions::withoutRobots());
    const vision::VisionConfig config =
        config_file.empty() ? vision::VisionConfig{} : vision::VisionConfig::fromFile(config_file);
    if (camera_file.empty() && !frames_dir.empty() && fs::is_regular_file(fs::path(frames_dir) / "camera.json"))
      camera_file = (fs::path(frames_dir) / "camera.json").string();
    const vision::Camera camera =
        camera_file.empty() ? cli::sceneCamera(scene, sensor) : vision::Camera::fromFile(camera_file);
    if (sensor.empty()) sensor = scene.sensors().empty() ? "kvp-vision" : scene.sensors().front().name;
    if (!frames_dir.empty() && !fs::is_directory(frames_dir))
      throw NotFoundError("--frames: no such folder '" + frames_dir + "'");
    std::optional<cv::VideoCapture> capture;
    if (device >= 0) {
      if (std::abs(camera.depth_scale - 0.001) > 1e-9)
        throw ValidationError("--device: OpenNI2 depth is in millimetres; the camera's depth_scale is " +
                              std::to_string(camera.depth_scale) + ", not 0.001");
      capture.emplace(device, cv::CAP_OPENNI2);
      if (!capture->isOpened())
        throw NotFoundError("--device " + std::to_string(device) +
                            ": no OpenNI2 RGB-D device there (or OpenCV without OpenNI2)");
    }

    Seen seen;
    driver::DriverCallbacks callbacks;
    callbacks.on_sense_request = [&](const dds::SenseRequest& r) -> std::optional<dds::SenseResult> {
      const std::optional<std::pair<std::string, std::string>> m = unaryFluent(r.fluent);
      if (!m || m->first != config.empty_fluent) return std::nullopt;
      dds::SenseResult out{r.request_id, r.fluent, "unknown", 0.0};
      std::lock_guard lock(seen.mutex);
      if (!seen.any) {
        // No frame yet: no answer (the server asks again), rather than "unknown".
        std::cout << "sense " << r.request_id << " " << r.fluent << ": no frame yet, not answered" << std::endl;
        return std::nullopt;
      }
      auto it = seen.latest.find(m->second);
      if (it != seen.latest.end()) {
        out.value = it->second.full ? "false" : "true";
        out.confidence = it->second.confidence;
      }
      std::cout << "sense " << r.request_id << " " << r.fluent << " -> " << out.value
                << (it == seen.latest.end() ? " (not in the latest frame)" : "") << std::endl;
      return out;
    };
    driver::Driver node({domain, "kvp-vision", {}}, std::move(callbacks));
    std::cout << "kvp-vision: ready on DDS domain " << domain << ", sensor " << sensor << ", camera " << camera.width
              << "x" << camera.height << std::endl;

    const std::vector<vision::KnownObject> scene_bottles = cli::knownObjects(scene, config.object_type);
    std::vector<NewBottle> new_bottles;
    int named = 0;  // new bottles named so far
    std::map<std::string, Eigen::Quaterniond> orientation;
    for (const SceneObject& o : scene.objects()) orientation[o.name] = Eigen::Quaterniond(o.pose.rotation());
    std::optional<fs::file_time_type> last_written;
    dds::Detections published{sensor, {}, 0};
    const Clock::time_point begin = Clock::now();
    auto next = begin;
    while (!g_stop.load()) {
      if (exit_after > 0 && std::chrono::duration<double>(Clock::now() - begin).count() >= exit_after) break;
      std::optional<vision::Frame> frame;
      std::string source;
      try {
        if (capture) {
          vision::Frame f;
          cv::Mat depth_mm;
          if (capture->grab() && capture->retrieve(depth_mm, cv::CAP_OPENNI_DEPTH_MAP) &&
              capture->retrieve(f.rgb, cv::CAP_OPENNI_BGR_IMAGE)) {
            depth_mm.convertTo(f.depth, CV_16UC1);
            source = "device " + std::to_string(device);
            frame = f;
          }
        } else if (auto pair = newestPair(frames_dir); pair && pair->written != last_written) {
          last_written = pair->written;
          source = pair->rgb;
          frame = vision::readFrame(pair->rgb, pair->depth);
        }
        if (frame) {
          vision::DetectResult d = vision::detect(*frame, camera, config);
          const Clock::time_point now = Clock::now();
          std::erase_if(new_bottles, [&](const NewBottle& b) {
            return std::chrono::duration<double>(now - b.seen).count() > kForgetNewAfter;
          });
          std::vector<vision::KnownObject> known = scene_bottles;
          for (const NewBottle& b : new_bottles) known.push_back(b.at);
          vision::associate(d.detections, known, config);
          std::map<std::string, vision::Detection> latest;
          for (vision::Detection& det : d.detections) {
            auto mine = std::find_if(new_bottles.begin(), new_bottles.end(),
                                     [&](const NewBottle& b) { return b.at.name == det.object; });
            if (mine != new_bottles.end()) {
              mine->at.position = det.position, mine->seen = now;
            } else if (det.object.empty()) {
              if (new_bottles.size() >= kMaxNewBottles)
                new_bottles.erase(
                    std::min_element(new_bottles.begin(), new_bottles.end(),
                                     [](const NewBottle& a, const NewBottle& b) { return a.seen < b.seen; }));
              det.object = config.object_type + "_v" + std::to_string(++named);
              new_bottles.push_back({{det.object, det.position}, now});
            }
            latest[det.object] = det;
          }
          published.objects.clear();
          for (const auto& [name, det] : latest) {
            auto q = orientation.count(name) ? orientation[name] : Eigen::Quaterniond::Identity();
            dds::Detection out{name,
                               config.object_type,
                               {det.position.x(), det.position.y(), det.position.z(), q.x(), q.y(), q.z(), q.w()},
                               {},
                               det.confidence};
            if (with_attributes) out.attributes.push_back({config.empty_fluent, det.full ? "false" : "true"});
            published.objects.push_back(out);
          }
          std::cout << "frame " << source << ": " << latest.size() << " bottle(s):";
          for (const auto& [name, det] : latest) std::cout << " " << name << "=" << det.content();
          std::cout << std::endl;
          std::lock_guard lock(seen.mutex);
          seen.latest = std::move(latest);
          seen.any = true;
        }
      } catch (const kvp::Error& e) {
        // A bad frame is skipped (and said); the node goes on with the next.
        std::cerr << "kvp-vision: frame " << source << " skipped: " << e.what() << std::endl;
      } catch (const std::exception& e) {  // OpenCV, the file system, memory
        std::cerr << "kvp-vision: frame " << source << " skipped: " << e.what() << std::endl;
      }
      if (seen.any) node.publishDetections(published);
      next += std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / rate));
      if (next < Clock::now()) next = Clock::now();  // behind (a slow frame): no burst to catch up
      std::this_thread::sleep_until(next);
    }
  } catch (const kvp::Error& e) {
    std::cerr << "kvp-vision: error: " << e.what() << "\n";
    return 2;
  }
  return 0;
}
