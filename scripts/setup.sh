#!/usr/bin/env bash
# Installs every Debian package raycurve needs. Idempotent: packages already present are skipped, so a
# second run does nothing and prints nothing. Quiet unless something fails (then apt's log is shown).
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config git
  libbenchmark-dev libpfm4-dev libhwloc-dev catch2 nlohmann-json3-dev libcli11-dev
  libpng-dev libteem-dev libnifti-dev zlib1g-dev
  python3 python3-matplotlib python3-jsonschema
  libvolpack1-dev help2man
  slurmctld slurmd slurm-client munge
  clang libclang-rt-14-dev clang-format
  valgrind
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
[ ${#missing[@]} -eq 0 ] && exit 0

if [ "$(id -u)" -eq 0 ]; then sudo=(); else sudo=(sudo); fi
log=$(mktemp)
trap 'rm -f "$log"' EXIT
export DEBIAN_FRONTEND=noninteractive
if ! "${sudo[@]}" apt-get update -qq >"$log" 2>&1 ||
   ! "${sudo[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}" >>"$log" 2>&1; then
  echo "setup.sh: installing ${missing[*]} failed:" >&2
  cat "$log" >&2
  exit 1
fi
