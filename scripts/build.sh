#!/usr/bin/env bash
# Configures and builds the release preset (portable -O3) into build/release.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/deps.sh
cmake --preset release >/dev/null
cmake --build --preset release -j "$(nproc)"
