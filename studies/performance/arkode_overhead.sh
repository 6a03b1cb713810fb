#!/usr/bin/env bash
# ARKODE overhead: cost per right-hand-side evaluation of the ARKODE path (classic RK4, fixed step) against the
# cost per force evaluation of the velocity-Verlet loop, on the peer scene, with the project's N_Vector and with
# Debian's serial N_Vector. Alternates the variants, REPS repetitions, prints medians.
# usage: studies/performance/arkode_overhead.sh [REPS]   (needs build/release; see scripts/build.sh)
set -euo pipefail
cd "$(dirname "$0")/../.."
reps=${1:-3}
exe=build/release/arkdem
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
printf "%-8s %-7s %-26s %10s %10s %14s\n" N threads variant evals "median s" "us per eval"
for cfg in "20 20 25 400" "50 50 40 100"; do
  set -- $cfg
  n=$(($1 * $2 * $3))
  for th in 1 2; do
    declare -A times=()
    for rep in $(seq "$reps"); do
      for variant in verlet "arkode:RK4 arkdem" "arkode:RK4 serial"; do
        set -- $cfg
        read -r integ vec <<<"$variant"
        /usr/bin/python3 studies/performance/peer_scene.py "$1" "$2" "$3" "$4" "$integ" "${vec:-arkdem}" > "$tmp/s.json"
        out=$("$exe" run "$tmp/s.json" -o "$tmp/r.h5" --overwrite --threads "$th")
        wall=$(sed -n 's/.*loop wall time: \([0-9.]*\) s.*/\1/p' <<<"$out")
        evals=$(sed -n 's/.*force evaluations: \([0-9]*\).*/\1/p' <<<"$out")
        times["$variant"]+="$wall "
        echo "$evals" > "$tmp/evals_${variant// /_}"
      done
    done
    for variant in verlet "arkode:RK4 arkdem" "arkode:RK4 serial"; do
      evals=$(cat "$tmp/evals_${variant// /_}")
      med=$(tr ' ' '\n' <<<"${times[$variant]}" | grep . | sort -g | awk '{a[NR]=$1} END {print (NR%2 ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2)}')
      printf "%-8s %-7s %-26s %10s %10.3f %14.2f\n" "$n" "$th" "$variant" "$evals" "$med" "$(awk -v m="$med" -v e="$evals" 'BEGIN{print 1e6*m/e}')"
    done
    unset times
  done
done
