// Detection on one 640x480 RGB-D frame of the bartender scene (rendered from
// its camera with noise, holes and clutter), with the time of each stage;
// and rendering that frame. Run: build/bench/bin/vision_bench
#include <benchmark/benchmark.h>

#include <filesystem>
#include <map>
#include <memory>

#include "cli/scene_camera.h"
#include "vision/detect.h"

namespace {

namespace fs = std::filesystem;
using namespace kvp;

const cli::RenderedScene& frame(int clutter) {
  static std::map<int, cli::RenderedScene> frames;
  auto it = frames.find(clutter);
  if (it != frames.end()) return it->second;
  static std::shared_ptr<const Session> session = [] {
    SessionOptions o;
    o.cache_folder = (fs::temp_directory_path() / "kvp_vision_bench_volumes").string();
    fs::create_directories(o.cache_folder);
    return Session::create(
        std::make_shared<const Scene>(Scene::fromFile(std::string(KVP_SOURCE_DIR) + "/models/bartender/scene.json")),
        o);
  }();
  cli::SceneRenderOptions o;
  o.clutter = clutter;
  o.empty = {{"bottle0", true}, {"bottle2", true}};
  return frames.emplace(clutter, cli::renderScene(*session, "camera", o)).first->second;
}

void BM_Detect(benchmark::State& state) {
  const cli::RenderedScene& r = frame(static_cast<int>(state.range(0)));
  std::map<std::string, double> stages;
  std::size_t bottles = 0;
  for (auto _ : state) {
    const vision::DetectResult d = vision::detect(r.frame, r.camera, vision::VisionConfig{});
    for (const auto& [name, ms] : d.stages) stages[name] += ms;
    bottles = d.detections.size();
    benchmark::DoNotOptimize(d.detections.data());
  }
  for (const auto& [name, ms] : stages)
    state.counters[name + " ms"] = benchmark::Counter(ms / static_cast<double>(state.iterations()));
  state.counters["bottles"] = static_cast<double>(bottles);
  state.SetLabel(std::to_string(r.camera.width) + "x" + std::to_string(r.camera.height) + ", " +
                 std::to_string(state.range(0)) + " clutter");
}
BENCHMARK(BM_Detect)->Arg(0)->Arg(4)->Unit(benchmark::kMillisecond);

void BM_Render(benchmark::State& state) {
  const cli::RenderedScene& r = frame(4);
  for (auto _ : state) {
    vision::Frame f = vision::render(r.camera, r.bodies);
    benchmark::DoNotOptimize(f.depth.data);
  }
  state.SetLabel(std::to_string(r.bodies.size()) + " objects");
}
BENCHMARK(BM_Render)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
