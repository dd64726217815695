// Counter overhead: what starting, stopping and reading a perf_event group costs, through the same code
// the suite measures with. Software events everywhere; the hardware group as well where the machine has a
// PMU (otherwise that benchmark reports why it was skipped). Target: a group read well under a microsecond,
// which only the user-space read (rdpmc) can give where a null system call costs about that (this VM:
// syscall/getppid ~1.1 us, read_raw/software_group ~1.7 us).
#include <benchmark/benchmark.h>

#include <sys/syscall.h>
#include <unistd.h>

#include <string>
#include <vector>

#include "raycurve/counters.hpp"

namespace {

using namespace raycurve;

void read_software_group(benchmark::State& state) {
  CounterGroup g(software_events());
  if (!g.ok()) {
    state.SkipWithError(g.reason().c_str());
    return;
  }
  g.start();
  for (auto _ : state) benchmark::DoNotOptimize(g.read());
  g.stop();
}

// The allocation-free read the suite's hot loop can afford: one system call, nothing built.
void read_raw_software_group(benchmark::State& state) {
  CounterGroup g(software_events());
  if (!g.ok()) {
    state.SkipWithError(g.reason().c_str());
    return;
  }
  std::vector<uint64_t> values(g.size());
  uint64_t enabled = 0, running = 0;
  g.start();
  for (auto _ : state) benchmark::DoNotOptimize(g.read_raw(values.data(), enabled, running));
  g.stop();
}

// One system call that does nothing, for scale: what the kernel entry alone costs on this machine.
void getppid_syscall(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(syscall(SYS_getppid));
}

void start_stop_software_group(benchmark::State& state) {
  CounterGroup g(software_events());
  if (!g.ok()) {
    state.SkipWithError(g.reason().c_str());
    return;
  }
  for (auto _ : state) {
    g.start();
    g.stop();
  }
}

// The hardware group of the PMU's table, or why there is none (the benchmark is then skipped with it).
CounterGroup hardware_group(std::string& why) {
  const CounterSupport s = counter_support();
  if (!s.reason.empty()) {
    why = "no hardware counters: " + s.reason;
    return CounterGroup(EventList{});
  }
  CounterGroup g(hardware_events(s), hardware_counter_limit(s));
  if (!g.ok()) why = g.reason();
  return g;
}

void read_hardware_group(benchmark::State& state) {
  std::string why;
  CounterGroup g = hardware_group(why);
  if (!why.empty()) {
    state.SkipWithError(why.c_str());
    return;
  }
  g.start();
  std::vector<uint64_t> values(g.size());
  uint64_t enabled = 0, running = 0;
  for (auto _ : state) benchmark::DoNotOptimize(g.read_raw(values.data(), enabled, running));
  g.stop();
}

// The same group read from user space with rdpmc (hardware events only; skipped with the reason elsewhere).
void read_user_hardware_group(benchmark::State& state) {
  std::string why;
  CounterGroup g = hardware_group(why);
  if (why.empty() && !g.user_readable()) why = "the kernel does not allow rdpmc for this group";
  if (!why.empty()) {
    state.SkipWithError(why.c_str());
    return;
  }
  std::vector<uint64_t> values(g.size());
  g.start();
  for (auto _ : state) benchmark::DoNotOptimize(g.read_user(values.data()));
  g.stop();
}

}  // namespace

BENCHMARK(read_software_group)->Name("read/software_group");
BENCHMARK(read_raw_software_group)->Name("read_raw/software_group");
BENCHMARK(getppid_syscall)->Name("syscall/getppid");
BENCHMARK(start_stop_software_group)->Name("start_stop/software_group");
BENCHMARK(read_hardware_group)->Name("read_raw/hardware_group");
BENCHMARK(read_user_hardware_group)->Name("read_user/hardware_group");

BENCHMARK_MAIN();
