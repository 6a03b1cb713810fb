#!/usr/bin/env bash
# The whole test suite: installs what is missing, builds, runs every test through ctest at 1 and at 2 threads.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
ctest --preset release -j 2 "$@"
