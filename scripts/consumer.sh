#!/usr/bin/env bash
# Installs a build of raycurve into a scratch prefix and builds tests/consumer against it twice: with
# CMake (find_package(raycurve)) and with pkg-config (`pkg-config raycurve`), running each.
# Usage: scripts/consumer.sh [BUILD_DIR] (default build/release).
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build/release}
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT
cmake --install "$build" --prefix "$scratch/prefix" >/dev/null
for f in bin/raycurve share/man/man1/raycurve.1 share/man/man1/raycurve-run.1 lib/libraycurve_core.a \
         lib/libraycurve_sim.a lib/libraycurve_base.a lib/cmake/raycurve/raycurveConfig.cmake lib/pkgconfig/raycurve.pc \
         include/raycurve/curve.hpp include/raycurve/sim/hierarchy.hpp; do
  [ -e "$scratch/prefix/$f" ] || { echo "consumer.sh: the install lacks $f" >&2; exit 1; }
done
cmake -S tests/consumer -B "$scratch/cmake" -DCMAKE_PREFIX_PATH="$scratch/prefix" \
      -DCMAKE_EXPORT_COMPILE_COMMANDS=ON >/dev/null
cmake --build "$scratch/cmake" >/dev/null
# raycurve's own flags stay its own: none reaches the consumer's compile line.
if grep -E -e '-march|-Werror|-Wpedantic|-fsanitize' "$scratch/cmake/compile_commands.json"; then
  echo "consumer.sh: raycurve's own compile flags reached the consumer (above)" >&2
  exit 1
fi
"$scratch/cmake/consumer"
export PKG_CONFIG_PATH="$scratch/prefix/lib/pkgconfig"
# shellcheck disable=SC2046
c++ -o "$scratch/consumer-pc" tests/consumer/main.cpp $(pkg-config --cflags --libs raycurve)
"$scratch/consumer-pc"
echo "consumer.sh: the installed package builds and runs with CMake and with pkg-config"
