#!/usr/bin/env bash
# The tests of the code that runs threads, built by the tsan preset (cmake --preset tsan && cmake --build
# --preset tsan): the trace read ahead on a thread of its own (trace_test), set-partitioned simulation
# (partition_test), rendering and the thesis sweep on several (render_test, thesis_test). Any report of a data race fails the run.
set -euo pipefail
cd "$(dirname "$0")/.."
export TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1"
for t in trace_test partition_test render_test thesis_test; do
  echo "-- $t under ThreadSanitizer"
  "./build/tsan/bin/$t"
done
