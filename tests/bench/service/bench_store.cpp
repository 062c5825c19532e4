// What the durable store costs a request: one write of a plan record (the
// body of GET /v1/plans/{id}, sized like a small and a large scene plan),
// of a scene version, and of an id count, in SQLite (WAL, synchronous=FULL:
// each write is on disk when it returns) side by side with the memory
// store. The files live in $TMPDIR (default /tmp): on tmpfs the fsync is
// free, so say which when quoting figures.
//
//   bench_store [--benchmark_filter=...]

#include <benchmark/benchmark.h>
#include <unistd.h>

#include <filesystem>
#include <memory>
#include <string>

#include "server/store.h"

namespace {

namespace fs = std::filesystem;

std::unique_ptr<kvp::server::Store> open(int kind, fs::path& dir) {
  if (kind == 0) return kvp::server::openStore("memory");
  dir = fs::temp_directory_path() / ("kvp_bench_store_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  return kvp::server::openStore("sqlite:" + (dir / "kvp.db").string());
}

const char* kindName(int kind) { return kind == 0 ? "memory" : "sqlite"; }

void BM_PutPlan(benchmark::State& state) {
  fs::path dir;
  auto store = open(static_cast<int>(state.range(0)), dir);
  const std::string body(static_cast<std::size_t>(state.range(1)), 'x');
  std::uint64_t n = 0;
  for (auto _ : state) store->putPlan({"p" + std::to_string(++n), "done", body});
  state.SetLabel(std::string(kindName(static_cast<int>(state.range(0)))) + ", " +
                 std::to_string(state.range(1) / 1024) + " KiB body");
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations()) * state.range(1));
  store.reset();
  if (!dir.empty()) fs::remove_all(dir);
}
BENCHMARK(BM_PutPlan)->ArgsProduct({{0, 1}, {2 << 10, 200 << 10}})->Unit(benchmark::kMicrosecond);

void BM_PutScene(benchmark::State& state) {
  fs::path dir;
  auto store = open(static_cast<int>(state.range(0)), dir);
  const std::string document(50 << 10, 'x');
  std::int64_t version = 0;
  for (auto _ : state) store->putScene("default", ++version, document);
  state.SetLabel(std::string(kindName(static_cast<int>(state.range(0)))) + ", 50 KiB document, newest 100 kept");
  store.reset();
  if (!dir.empty()) fs::remove_all(dir);
}
BENCHMARK(BM_PutScene)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

void BM_NextId(benchmark::State& state) {
  fs::path dir;
  auto store = open(static_cast<int>(state.range(0)), dir);
  for (auto _ : state) benchmark::DoNotOptimize(store->next("plan"));
  state.SetLabel(kindName(static_cast<int>(state.range(0))));
  store.reset();
  if (!dir.empty()) fs::remove_all(dir);
}
BENCHMARK(BM_NextId)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

void BM_GetPlan(benchmark::State& state) {
  fs::path dir;
  auto store = open(static_cast<int>(state.range(0)), dir);
  const std::string body(20 << 10, 'x');
  for (int i = 1; i <= 1000; ++i) store->putPlan({"p" + std::to_string(i), "done", body});
  int i = 0;
  for (auto _ : state) benchmark::DoNotOptimize(store->plan("p" + std::to_string(1 + (i++ % 1000))));
  state.SetLabel(std::string(kindName(static_cast<int>(state.range(0)))) + ", 20 KiB body, 1000 plans");
  store.reset();
  if (!dir.empty()) fs::remove_all(dir);
}
BENCHMARK(BM_GetPlan)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
