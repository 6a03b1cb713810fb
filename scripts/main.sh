#!/usr/bin/env bash
# The main job: installs what is missing, builds, runs the embedded default scene (1000 frictional spheres settling
# in a box) end to end, then prints its time-step report, an energy table and writes an energy chart.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
mkdir -p out
./build/release/arkdem timestep default
./build/release/arkdem run default -o out/default.h5 --overwrite
/usr/bin/python3 scripts/energy_report.py out/default.h5 out/default_energy.png
