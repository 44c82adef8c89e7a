#!/usr/bin/env bash
# russ test command: installs what is missing, builds everything, runs every test suite (CTest).
# Usage: scripts/test.sh [extra ctest args]
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$here/scripts/setup.sh"
jobs=$(nproc 2>/dev/null || echo 2)
ctest --test-dir "$here/build" --output-on-failure -j "$jobs" "$@"
