#!/usr/bin/env bash
# The C++ sources as clang-format writes them (.clang-format): every .cpp and .hpp that git tracks or would
# track (untracked, not ignored) formatted in place, or, with --check, each file that differs named and
# the exit status 1 (a CI stage).
# Usage: scripts/format.sh [--check]
set -euo pipefail
cd "$(dirname "$0")/.."
mapfile -t files < <(git ls-files --cached --others --exclude-standard '*.cpp' '*.hpp')
if [ "${1:-}" = "--check" ]; then
  if ! clang-format --dry-run --Werror "${files[@]}" 2>/dev/null; then
    clang-format --dry-run "${files[@]}" 2>&1 | sed -n 's/^\([^:]*\):[0-9]*:[0-9]*: warning: code should be clang-formatted.*/\1/p' |
      sort -u | sed 's/^/format.sh: not as clang-format writes it: /' >&2
    echo "format.sh: run scripts/format.sh to format them" >&2
    exit 1
  fi
  echo "format.sh: ${#files[@]} files as clang-format writes them"
else
  clang-format -i "${files[@]}"
fi
