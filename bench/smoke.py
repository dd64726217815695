#!/usr/bin/env python3
"""Runs one raycurve-bench-* program briefly and checks that every benchmark it registers ran.

Usage: smoke.py BENCHMARK_PROGRAM

Not a measurement (benchmarks are timed by hand, on a quiet machine): a check, under ctest, that no
benchmark's setup is broken. Each benchmark runs for a minimal time, with RAYCURVE_BENCH_SMOKE=1 in its
environment, which makes a benchmark of a fixed iteration count (the simulator's targets) run one. It
fails, with one line naming the benchmark, when the program exits with an error, when a registered
benchmark is missing from the results, or when one reports an error; only the benchmarks of hardware
counter groups may skip with their reason (a machine without a PMU, or without rdpmc, has none to read).
"""

import json
import os
import subprocess
import sys


def fail(message):
    print(f"smoke.py: {message}", file=sys.stderr)
    sys.exit(1)


def run(program, *args):
    try:
        env = dict(os.environ, RAYCURVE_BENCH_SMOKE="1")
        done = subprocess.run([program, *args], capture_output=True, text=True, check=False, env=env)
    except OSError as e:
        fail(f"{program}: cannot run it: {e.strerror}")
    if done.returncode != 0:
        last = (done.stderr.strip().splitlines() or ["(no output)"])[-1]
        fail(f"{program} {' '.join(args)}: exit status {done.returncode}: {last}")
    return done.stdout


def main(argv):
    if len(argv) != 2 or argv[1].startswith("-"):
        print("usage: smoke.py BENCHMARK_PROGRAM", file=sys.stderr)
        return 2
    program = argv[1]
    registered = run(program, "--benchmark_list_tests=true").split()
    if not registered:
        fail(f"{program}: registers no benchmark")
    out = run(program, "--benchmark_min_time=0.001", "--benchmark_format=json")
    try:
        results = json.loads(out)["benchmarks"]
    except (ValueError, KeyError, TypeError):
        fail(f"{program}: its JSON output has no list of benchmarks")
    ran = {r.get("run_name", r.get("name")) for r in results}
    for name in registered:
        if name not in ran:
            fail(f"{program}: benchmark {name} did not run")
    for r in results:
        if r.get("error_occurred"):
            name = r.get("run_name", r.get("name"))
            if "hardware_group" not in name:
                fail(f"{program}: benchmark {name} failed: {r.get('error_message', '')}")
    print(f"{program}: {len(registered)} benchmarks ran")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
