#!/usr/bin/env bash
# Cost of collision saving on the peer scene (physics-references.md) and on a settled bed: the same scene run with
# and without "save_collisions", alternated, REPS repetitions; medians of the loop time (which includes writing the
# collision chunks), collisions recorded, result file size.
# usage: studies/performance/collision_overhead.sh [REPS] [STEPS] [THREADS] [SIZES...]   (default 3 2000 1 1e4 dense1e4)
# Writes out/performance/collision_overhead.csv and prints a table.
set -euo pipefail
cd "$(dirname "$0")/../.."
reps=${1:-3}; steps=${2:-2000}; threads=${3:-1}
shift $(( $# > 3 ? 3 : $# )) || true
sizes=("$@")
[ ${#sizes[@]} -gt 0 ] || sizes=(1e4 dense1e4)
shared=$(cd "$(dirname "$0")/../../../shared" 2>/dev/null && pwd || true)
exe=build/release/arkdem
mkdir -p out/performance
csv=out/performance/collision_overhead.csv
echo "scene,threads,collisions_saved,rep,steps,loop_s,collisions,file_bytes" > "$csv"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
source studies/performance/common.sh
for size in "${sizes[@]}"; do
  read -r nx ny nz <<<"$(dims "$size")"
  if [[ $size == dense* ]]; then
    src=$(dense_bed "$size" "$shared" "$tmp")
    [ -n "$src" ] || continue
    /usr/bin/python3 studies/performance/peer_scene.py --dense "$src" "$nx" "$ny" "$nz" "$steps" verlet > "$tmp/off.json"
  else
    /usr/bin/python3 studies/performance/peer_scene.py "$nx" "$ny" "$nz" "$steps" verlet > "$tmp/off.json"
  fi
  /usr/bin/python3 -c "
import json, sys
s = json.load(open('$tmp/off.json')); s['simulator']['save_collisions'] = True
json.dump(s, open('$tmp/on.json', 'w'))"
  for rep in $(seq "$reps"); do
    for mode in off on; do
      out=$("$exe" run "$tmp/$mode.json" -o "$tmp/r.h5" --overwrite --threads "$threads")
      t=$(sed -n 's/.*loop wall time: \([0-9.]*\) s.*/\1/p' <<<"$out")
      c=$(sed -n 's/^collisions recorded: \([0-9]*\).*/\1/p' <<<"$out")
      echo "$size,$threads,$mode,$rep,$steps,$t,${c:-0},$(stat -c %s "$tmp/r.h5")" >> "$csv"
    done
  done
done
/usr/bin/python3 - "$csv" <<'PY'
import csv, statistics, sys
rows = list(csv.DictReader(open(sys.argv[1])))
print(f"{'scene':>9} {'thr':>3} {'loop off [s]':>12} {'loop on [s]':>11} {'overhead':>8} {'collisions':>10} {'MB on':>7}")
for scene in dict.fromkeys(r['scene'] for r in rows):
    sel = [r for r in rows if r['scene'] == scene]
    off = statistics.median(float(r['loop_s']) for r in sel if r['collisions_saved'] == 'off')
    on = [r for r in sel if r['collisions_saved'] == 'on']
    t_on = statistics.median(float(r['loop_s']) for r in on)
    print(f"{scene:>9} {sel[0]['threads']:>3} {off:12.3f} {t_on:11.3f} {100 * (t_on / off - 1):7.1f}% "
          f"{on[0]['collisions']:>10} {int(on[0]['file_bytes']) / 1e6:7.2f}")
PY
