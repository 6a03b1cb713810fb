#!/usr/bin/env bash
# arkdem against LIGGGHTS on the peer scene (physics-references.md), the two codes alternated, REPS repetitions,
# medians and ranges of the loop time, particle-steps/s, the ratio arkdem/LIGGGHTS, and the final particle contacts
# per particle of both (they must agree within 10 %: the check that the scenes are the same), and each code's
# two-thread speed-up from the 1- and 2-thread runs of the same repetition.
# usage: studies/performance/liggghts_compare.sh [REPS] [STEPS] [SIZES...]
#   sizes: 1e3 1e4 1e5 1e6 (the lattice start), dense1e4 dense1e5 (the settled beds of ../shared/data);
#   default 1e3 1e4 1e5 dense1e4 dense1e5
#   ARKDEM_BUILD=native (environment) times the -march=native build (build/native, configured and built if missing);
#   the default is the portable release build. The report names the build it timed.
#   ARKDEM_ENERGY_BALANCE=off (environment) runs arkdem's scenes with "energy_balance": false (no elastic and
#   dissipated energies booked, as LIGGGHTS books none; the same trajectory); the default (on) books them; both:
#   each repetition runs arkdem both ways next to the same LIGGGHTS run, and the runs without the balance go to a
#   second table and chart (..._nobalance.csv / .png, beside a copy of the LIGGGHTS rows). The report says which.
#   ARKDEM_BENCH_TAG=name (environment) adds _name to the output files, so that runs of different sizes or builds
#   do not overwrite each other.
# Prints the cores' cache-line round trip before and after the runs (benchmarks/core_latency.cpp; in the report's
# label): on this virtual machine it moves between about 110 and 400 ns with the host's placement of the vCPUs,
# and the two-thread figures with it.
# Writes out/performance/liggghts_compare[_TAG].csv and the chart out/performance/liggghts_compare[_TAG].png.
set -euo pipefail
cd "$(dirname "$0")/../.."
reps=${1:-3}
steps=${2:-2000}
shift $(( $# > 2 ? 2 : $# )) || true
sizes=("$@")
[ ${#sizes[@]} -gt 0 ] || sizes=(1e3 1e4 1e5 dense1e4 dense1e5)
shared=$(cd "$(dirname "$0")/../../../shared" 2>/dev/null && pwd || true)
if ! command -v liggghts >/dev/null; then
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq liggghts >/dev/null
fi
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_btl_vader_single_copy_mechanism=none
build=${ARKDEM_BUILD:-release}
case $build in release|native) ;; *) echo "ARKDEM_BUILD must be release or native, not '$build'" >&2; exit 2;; esac
exe=build/$build/arkdem
if [ ! -x "$exe" ]; then cmake --preset "$build" >/dev/null && cmake --build --preset "$build" -j"$(nproc)" --target arkdem >/dev/null; fi
label=$([ "$build" = native ] && echo "native build (-march=native)" || echo "portable build (release preset)")
balance=${ARKDEM_ENERGY_BALANCE:-on}
case $balance in on|both) scene_opts=();; off) scene_opts=(--no-energy-balance);;
  *) echo "ARKDEM_ENERGY_BALANCE must be on, off or both, not '$balance'" >&2; exit 2;; esac
mkdir -p out/performance
stem=out/performance/liggghts_compare${ARKDEM_BENCH_TAG:+_$ARKDEM_BENCH_TAG}
csv=$stem.csv
echo "scene,threads,code,rep,steps,loop_s,contacts_per_particle,steal_pct" > "$csv"
csv_nb=${stem}_nobalance.csv
[ "$balance" = both ] && echo "scene,threads,code,rep,steps,loop_s,contacts_per_particle,steal_pct" > "$csv_nb"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# the contact kernel's width on this machine (a portable build runs 4-lane AVX2 or 8-lane AVX-512 code where the
# processor has it)
/usr/bin/python3 studies/performance/peer_scene.py 2 2 2 1 verlet > "$tmp/probe.json"
lanes=$("$exe" run "$tmp/probe.json" -o "$tmp/probe.h5" | sed -n 's/.*contact kernel \([0-9]*\) lane.*/\1/p')
# the cores' cache-line round trip (benchmarks/core_latency.cpp): where the host put the two vCPUs, which the
# two-thread figures depend on; measured before and after the runs
latency_exe=build/$build/benchmarks/arkdem_core_latency
[ -x "$latency_exe" ] || cmake --build --preset "$build" -j"$(nproc)" --target arkdem_core_latency >/dev/null
round_trip() { "$latency_exe" | sed -n 's/^core-to-core round trip: \([0-9n/a]*\).*/\1/p'; }
trip_before=$(round_trip)
echo "core-to-core round trip before the runs: $trip_before ns"
base_label="$label, contact kernel of $lanes lanes"
label="$base_label, energy balance $([ "$balance" = both ] && echo on || echo "$balance")"
echo "arkdem: $exe, $label"
source studies/performance/common.sh
# The host's share of the time over a run (a virtual machine's steal time: its CPUs were ready but the host ran
# something else): stolen / (stolen + busy) jiffies of /proc/stat between two marks, in per cent. This machine's
# speed moves by up to 2.5x within minutes; part of that shows as steal time, not all (docs/performance.md).
cpu_mark() { awk '/^cpu /{print $2 + $3 + $4 + $7 + $8, $9}' /proc/stat; }
steal_since() {  # steal_since "BUSY0 STEAL0"
  local b0 s0 b1 s1; read -r b0 s0 <<<"$1"; read -r b1 s1 <<<"$(cpu_mark)"
  awk -v b="$((b1 - b0))" -v s="$((s1 - s0))" 'BEGIN {printf "%.1f", (b + s > 0) ? 100 * s / (b + s) : 0}'
}
for size in "${sizes[@]}"; do
  read -r nx ny nz <<<"$(dims "$size")"
  n=$((nx * ny * nz))
  deck=studies/performance/peer_liggghts.in
  extra=()
  if [[ $size == dense* ]]; then
    src=$(dense_bed "$size" "$shared" "$tmp")
    [ -n "$src" ] || continue
    /usr/bin/python3 studies/performance/peer_scene.py "${scene_opts[@]}" --dense "$src" "$nx" "$ny" "$nz" "$steps" verlet > "$tmp/s.json"
    /usr/bin/python3 studies/performance/peer_scene.py --no-energy-balance --dense "$src" "$nx" "$ny" "$nz" "$steps" verlet > "$tmp/s_nb.json"
    /usr/bin/python3 studies/performance/csv_to_liggghts.py "$src" "$nx" "$ny" "$nz" > "$tmp/data.lmp"
    deck=studies/performance/peer_liggghts_dense.in
    extra=(-var data "$tmp/data.lmp")
  else
    /usr/bin/python3 studies/performance/peer_scene.py "${scene_opts[@]}" "$nx" "$ny" "$nz" "$steps" verlet > "$tmp/s.json"
    /usr/bin/python3 studies/performance/peer_scene.py --no-energy-balance "$nx" "$ny" "$nz" "$steps" verlet > "$tmp/s_nb.json"
  fi
  # one and two threads alternated within each repetition: the speed-up pairs runs minutes apart at most
  for rep in $(seq "$reps"); do
    for th in 1 2; do
      for scene in s $([ "$balance" = both ] && echo s_nb); do
        mark=$(cpu_mark)
        out=$("$exe" run "$tmp/$scene.json" -o "$tmp/r.h5" --overwrite --threads "$th")
        st=$(steal_since "$mark")
        t=$(sed -n 's/.*loop wall time: \([0-9.]*\) s.*/\1/p' <<<"$out")
        c=$(sed -n 's/.*(\([0-9.]*\) particle contacts per particle).*/\1/p' <<<"$out")
        echo "$size,$th,arkdem,$rep,$steps,$t,$c,$st" >> "$([ "$scene" = s ] && echo "$csv" || echo "$csv_nb")"
      done
      if [ "$th" = 1 ]; then run=(liggghts); else run=(mpirun --oversubscribe -np "$th" liggghts); fi
      mark=$(cpu_mark)
      log=$("${run[@]}" -in "$deck" -var nx "$nx" -var ny "$ny" -var nz "$nz" -var steps "$steps" "${extra[@]}" \
              -log none -echo none 2>&1)
      st=$(steal_since "$mark")
      t=$(sed -n 's/^Loop time of \([0-9.e+-]*\) on.*/\1/p' <<<"$log")
      c=$(awk -v n="$n" '$1 == '"$steps"' && NF == 4 {printf "%.4f", $4 / n}' <<<"$log")
      echo "$size,$th,liggghts,$rep,$steps,$t,$c,$st" >> "$csv"
      [ "$balance" = both ] && echo "$size,$th,liggghts,$rep,$steps,$t,$c,$st" >> "$csv_nb"
    done
  done
done
trip_after=$(round_trip)
echo "core-to-core round trip after the runs: $trip_after ns"
trips="core round trip $trip_before / $trip_after ns"
label="$label, $trips"
base_label="$base_label, $trips"
/usr/bin/python3 studies/performance/compare_report.py "$csv" "$stem.png" "$label"
if [ "$balance" = both ]; then
  echo
  /usr/bin/python3 studies/performance/compare_report.py "$csv_nb" "${stem}_nobalance.png" "$base_label, energy balance off"
fi
