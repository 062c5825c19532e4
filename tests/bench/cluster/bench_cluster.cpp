// What replicas on one PostgreSQL store cost and give (docs/deploy.md):
//
//   1. the queueing overhead per plan: the median latency of a tiny plan
//      (domains/lights p01, a few hundred µs of planning) on one kvp-server
//      alone (the in-process queue, store memory) against one replica on
//      PostgreSQL (a job row, a claim, a result row, NOTIFYs), both over
//      HTTP on loopback, side by side in one run;
//   2. plan throughput on the bartender scene with 1, 2 and 3 replicas (one
//      worker each), and one replica with two workers, for `seconds` of
//      `clients` concurrent clients each: plans per second, and the ratio
//      to one replica.
//
// Every server is a real kvp-server process; PostgreSQL is started for the
// run (initdb, pg_ctl on a free loopback port). Figures are this machine's:
// say its cores when quoting them.
//
//   bench_cluster [seconds=10] [clients=6] [samples=300]

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <string>
#include <thread>
#include <vector>

#include "../../cluster/cluster.h"

namespace {

using namespace kvp::cluster;
using Clock = std::chrono::steady_clock;

const json kTinyPlan = {{"domain", "domains/lights/domain.kvp"}, {"problem", "domains/lights/p01.kvp"}};
const json kScenePlan = {{"domain", "bartender/domain.kvp"}, {"problem", "scene"}};

double millisSince(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

double percentile(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(p * static_cast<double>(v.size() - 1))];
}

// `samples` tiny plans, one at a time, on `port`: their latencies (ms).
std::vector<double> latencies(int port, int samples) {
  std::vector<double> out;
  for (int i = 0; i < samples + 20; ++i) {
    const auto t = Clock::now();
    Answer a = call(port, "POST", "/v1/plan", kTinyPlan);
    if (a.status != 200) throw std::runtime_error("plan failed: " + a.body.dump());
    if (i >= 20) out.push_back(millisSince(t));  // the first 20 warm up
  }
  return out;
}

// Plans per second from `clients` clients spread over `ports` for `seconds`.
double throughput(const std::vector<int>& ports, int clients, int seconds, int& failed) {
  for (int port : ports)  // each replica's first plan prepares its caches
    if (call(port, "POST", "/v1/plan", kScenePlan).status != 200) throw std::runtime_error("warm-up plan failed");
  std::atomic<int> done{0}, bad{0};
  const auto until = Clock::now() + std::chrono::seconds(seconds);
  std::vector<std::thread> threads;
  const auto start = Clock::now();
  for (int c = 0; c < clients; ++c) {
    threads.emplace_back([&, c] {
      const int port = ports[static_cast<std::size_t>(c) % ports.size()];
      while (Clock::now() < until) {
        Answer a = call(port, "POST", "/v1/plan", kScenePlan, 120);
        (a.status == 200 && a.body.value("status", "") == "solved" ? done : bad)++;
      }
    });
  }
  for (auto& t : threads) t.join();
  failed = bad;
  return done / (millisSince(start) / 1000.0);
}

}  // namespace

int main(int argc, char** argv) {
  const int seconds = argc > 1 ? std::atoi(argv[1]) : 10;
  const int clients = argc > 2 ? std::atoi(argv[2]) : 6;
  const int samples = argc > 3 ? std::atoi(argv[3]) : 300;
  if (!kvp::test::havePostgres()) {
    std::cerr << "bench_cluster: no PostgreSQL server binaries (deploy/setup.sh)\n";
    return 1;
  }
  try {
    kvp::test::Postgres pg("bench_cluster");
    const fs::path dir = kvp::test::freshDir("bench_cluster");
    std::string why;

    // 1. Queueing overhead: alone and on PostgreSQL, interleaved in blocks.
    std::vector<double> alone, replica;
    {
      Replica a("alone", "memory", dir);
      Replica r("r0", pg.uri(), dir);
      if (!a.ready(why) || !r.ready(why)) throw std::runtime_error(why);
      for (int block = 0; block < 3; ++block) {
        auto x = latencies(a.port(), samples / 3), y = latencies(r.port(), samples / 3);
        alone.insert(alone.end(), x.begin(), x.end());
        replica.insert(replica.end(), y.begin(), y.end());
      }
    }
    std::printf(
        "\n### Queueing overhead per plan (domains/lights p01, %zu plans each, one at a time, HTTP on loopback)\n\n",
        alone.size());
    std::printf("| server | median ms | p90 ms |\n|---|---|---|\n");
    std::printf("| alone (in-process queue, store memory) | %.2f | %.2f |\n", percentile(alone, 0.5),
                percentile(alone, 0.9));
    std::printf("| one replica on PostgreSQL (job row, claim, result) | %.2f | %.2f |\n", percentile(replica, 0.5),
                percentile(replica, 0.9));
    std::printf("\nOverhead of the database queue: **%.2f ms** median per plan.\n",
                percentile(replica, 0.5) - percentile(alone, 0.5));

    // 2. Throughput with 1, 2, 3 replicas (one worker each), and 1 with two.
    struct Row {
      std::string what;
      double per_s;
      int failed;
    };
    std::vector<Row> rows;
    std::vector<std::unique_ptr<Replica>> replicas;
    for (int i = 1; i <= 3; ++i) {
      replicas.push_back(std::make_unique<Replica>("r" + std::to_string(i), pg.uri(), dir));
      if (!replicas.back()->ready(why)) throw std::runtime_error(why);
      std::vector<int> ports;
      for (const auto& r : replicas) ports.push_back(r->port());
      int failed = 0;
      const double rate = throughput(ports, clients, seconds, failed);
      rows.push_back({std::to_string(i) + " replica" + (i > 1 ? "s" : "") + ", 1 worker each", rate, failed});
    }
    replicas.clear();
    {
      Replica two("w2", pg.uri(), dir, {}, 2);
      if (!two.ready(why)) throw std::runtime_error(why);
      int failed = 0;
      const double rate = throughput({two.port()}, clients, seconds, failed);
      rows.push_back({"1 replica, 2 workers", rate, failed});
    }
    std::printf("\n### Plan throughput, bartender scene (dfs, arranged), %d clients, %d s each, %u cores\n\n", clients,
                seconds, std::thread::hardware_concurrency());
    std::printf("| replicas | plans/s | ratio to 1 | failed |\n|---|---|---|---|\n");
    for (const Row& r : rows)
      std::printf("| %s | %.1f | %.2f | %d |\n", r.what.c_str(), r.per_s, r.per_s / rows.front().per_s, r.failed);
    fs::remove_all(dir);
  } catch (const std::exception& e) {
    std::cerr << "bench_cluster: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
