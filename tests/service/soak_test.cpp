// Soak (label soak): the real kvp-server with the bartender scene and a SQLite
// store under mixed traffic at a steady rate — health every tick, scene
// reads, symbolic plans, scene plans, checks, and scene edits that add,
// patch and delete an object — for KVP_SOAK_SECONDS (60 by default; the
// closing figures are from 600). Every answer must be the expected one, and
// the server's resident memory (VmRSS, sampled every tick) must not grow over
// the second half of the run by more than kGrowthBound: by then the plans
// kept in memory (--max-stored-plans 50) and the caches are full, so what
// grows after that is a leak. The samples are printed.

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "core/number_text.h"
#include "kvp_client.h"
#include "server_process.h"

namespace kvp::test {
namespace {

namespace fs = std::filesystem;
using client::ApiError;
using client::Client;
using client::PlanRequest;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

constexpr double kGrowthBound = 32.0;  // MiB over the second half
constexpr auto kTick = std::chrono::milliseconds(50);

// VmRSS of `pid` in MiB, or -1.
double rssMiB(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("VmRSS:", 0) == 0) return std::strtod(line.c_str() + 6, nullptr) / 1024.0;
  }
  return -1.0;
}

double soakSeconds() {
  const char* text = std::getenv("KVP_SOAK_SECONDS");
  if (!text || !*text) return 60.0;
  const std::optional<std::int64_t> n = integerFromText(text);
  if (!n || *n < 10 || *n > 86'400) throw std::invalid_argument("KVP_SOAK_SECONDS: expected 10..86400 s");
  return static_cast<double>(*n);
}

TEST(Soak, MixedTrafficKeepsAnsweringAndMemoryLevels) {
  const fs::path dir = freshDir("soak");
  ServerProcess server({"--model-root", sourcePath("models"), "--scene", sourcePath("models/bartender/scene.json"),
                        "--cache-folder", std::string(KVP_BINARY_DIR) + "/service_test_cache", "--store",
                        "sqlite:" + (dir / "kvp.db").string(), "--max-stored-plans", "50", "--log-level", "warn"},
                       dir);
  client::ClientOptions options;
  options.timeout_s = 60;
  Client c(server.url(), options);
  bool ready = false;
  for (int i = 0; i < 1200 && !ready; ++i) {
    try {
      c.ready();
      ready = true;
    } catch (const ApiError&) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  }
  ASSERT_TRUE(ready) << server.log();

  PlanRequest symbolic;
  symbolic.domain = "bartender-symbolic";
  symbolic.problem = readFile(sourcePath("models/domains/bartender-symbolic/p01.kvp"));
  PlanRequest on_scene;
  on_scene.domain = "bartender";
  on_scene.problem = "scene";
  on_scene.timeout_ms = 5'000;

  std::map<std::string, int> done, unexpected;
  std::vector<std::string> first_errors;
  auto expect = [&](const std::string& what, auto call) {
    try {
      call();
      ++done[what];
    } catch (const std::exception& e) {
      ++unexpected[what];
      if (first_errors.size() < 10) first_errors.push_back(what + ": " + e.what());
    }
  };

  const double seconds = soakSeconds();
  const auto start = Clock::now();
  const auto end = start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
  std::vector<std::pair<double, double>> rss;  // (s, MiB)
  bool added = false;
  for (long tick = 0; Clock::now() < end; ++tick) {
    const auto next = start + tick * kTick;
    expect("health", [&] {
      if (c.health().value("status", "") != "ok") throw std::runtime_error("health is not ok");
    });
    if (tick % 4 == 0) expect("scene", [&] { c.scene(); });
    if (tick % 4 == 1) {
      expect("plan", [&] {
        auto r = c.plan(symbolic);
        if (r.status != "solved") throw std::runtime_error("plan " + r.status);
        c.getPlan(r.plan_id);
      });
    }
    if (tick % 8 == 2) {
      expect("check", [&] { c.check({{"query", "in_view"}, {"target", "far_left"}, {"sensor", "camera"}}); });
    }
    if (tick % 8 == 3) {
      // A new object, its attribute changed, then gone: a version each.
      expect("edit", [&] {
        if (!added) {
          c.addObject({{"name", "bottle9"}, {"type", "bottle"}, {"at", "handoff"}});
          c.patchObject("bottle9", {{"attributes", {{"isEmptyBottle", tick % 16 == 3}}}});
        } else {
          c.deleteObject("bottle9");
        }
        added = !added;
      });
    }
    if (tick % 40 == 5) {
      expect("scene plan", [&] {
        auto r = c.plan(on_scene);
        if (r.status != "solved" && r.status != "limit") throw std::runtime_error("scene plan " + r.status);
      });
    }
    if (tick % 20 == 0)
      rss.emplace_back(std::chrono::duration<double>(Clock::now() - start).count(), rssMiB(server.pid()));
    std::this_thread::sleep_until(next + kTick);
  }
  rss.emplace_back(std::chrono::duration<double>(Clock::now() - start).count(), rssMiB(server.pid()));

  std::printf("soak: %.0f s;", seconds);
  for (const auto& [what, n] : done) std::printf(" %s %d,", what.c_str(), n);
  std::printf(" unexpected answers %d\nsoak RSS (s: MiB):", static_cast<int>(unexpected.size()));
  const std::size_t every = std::max<std::size_t>(1, rss.size() / 30);  // about 30 of them
  for (std::size_t i = 0; i < rss.size(); ++i) {
    if (i % every == 0 || i + 1 == rss.size()) std::printf(" %.0f: %.1f", rss[i].first, rss[i].second);
  }
  std::printf("\n");

  for (const auto& [what, n] : unexpected) ADD_FAILURE() << n << " unexpected answers to " << what;
  for (const std::string& e : first_errors) ADD_FAILURE() << e;
  EXPECT_GT(done["plan"], 0);
  EXPECT_GT(done["scene plan"], 0);
  ASSERT_GE(rss.size(), 4u);
  ASSERT_GT(rss.front().second, 0.0) << "no VmRSS for the server";
  // The second half: from the sample nearest the middle to the end.
  const auto middle = std::find_if(rss.begin(), rss.end(), [&](const auto& s) { return s.first >= seconds / 2; });
  ASSERT_NE(middle, rss.end());
  const double growth = rss.back().second - middle->second;
  EXPECT_LE(growth, kGrowthBound) << "RSS grew " << growth << " MiB from " << middle->first << " s to "
                                  << rss.back().first << " s";
  EXPECT_EQ(c.health().value("status", ""), "ok");
  std::error_code ec;
  if (!::getenv("KVP_KEEP")) fs::remove_all(dir, ec);
}

}  // namespace
}  // namespace kvp::test
