#!/usr/bin/python3
"""Table and chart for liggghts_compare.sh: medians and ranges per (scene, threads, code), ratio arkdem/LIGGGHTS.
usage: compare_report.py CSV CHART.png [BUILD LABEL]   (CSV columns: scene, threads, code, rep, steps, loop_s,
contacts_per_particle, and in tables from the twelfth session on steal_pct: the host's share of the run's CPU time)"""
import csv
import sys
from collections import defaultdict
from statistics import median

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt

path, chart = sys.argv[1], sys.argv[2]
build = sys.argv[3] if len(sys.argv) > 3 else "portable build"
print(f"arkdem {build}")
runs = defaultdict(list)
contacts = defaultdict(list)
steps_of = {}
SIZES = {"1e3": 1000, "1e4": 10000, "1e5": 100000, "1e6": 1000000, "dense1e4": 10000, "dense1e5": 100000}
for row in csv.DictReader(open(path)):
    key = (row["scene"], int(row["threads"]), row["code"])
    runs[key].append(float(row["loop_s"]))
    steps_of[row["scene"]] = int(row["steps"])
    contacts[key].append(float(row["contacts_per_particle"]))
print(f"{'scene':>9} {'thr':>3} {'arkdem Mps/s':>13} {'(range)':>15} {'LIGGGHTS Mps/s':>15} {'(range)':>15} "
      f"{'ratio':>6} {'contacts a/L':>14} {'agree':>6}")
series = defaultdict(list)
for scene, th in sorted({(k[0], k[1]) for k in runs}, key=lambda k: (k[0].startswith("dense"), SIZES[k[0]], k[1])):
    n, steps = SIZES[scene], steps_of[scene]
    a, l = runs[(scene, th, "arkdem")], runs[(scene, th, "liggghts")]
    rate = lambda ts: n * steps / median(ts) / 1e6
    rng = lambda ts: f"{n * steps / max(ts) / 1e6:.2f}-{n * steps / min(ts) / 1e6:.2f}"
    ca, cl = median(contacts[(scene, th, "arkdem")]), median(contacts[(scene, th, "liggghts")])
    ok = abs(ca - cl) <= 0.1 * cl
    print(f"{scene:>9} {th:>3} {rate(a):>13.2f} {rng(a):>15} {rate(l):>15.2f} {rng(l):>15} {rate(a) / rate(l):>6.2f} "
          f"{ca:>6.3f}/{cl:<6.3f} {'yes' if ok else 'NO':>6}")
    kind = "dense" if scene.startswith("dense") else "dilute"
    series[("arkdem", th, kind)].append((n, rate(a)))
    series[("LIGGGHTS", th, kind)].append((n, rate(l)))
# Two-thread speed-up per code: the 1- and 2-thread runs of one repetition are minutes apart (the script alternates
# them), so each repetition gives a ratio; the median of those ratios, and their range.
reps_of = defaultdict(dict)
for row in csv.DictReader(open(path)):
    reps_of[(row["scene"], row["code"], int(row["threads"]))][row["rep"]] = float(row["loop_s"])
print("two-thread speed-up, median of the per-repetition ratios t(1 thread) / t(2 threads) (range):")
for scene in sorted({k[0] for k in runs}, key=lambda s: (s.startswith("dense"), SIZES[s])):
    cells = []
    for code in ("arkdem", "liggghts"):
        one, two = reps_of.get((scene, code, 1), {}), reps_of.get((scene, code, 2), {})
        ratios = [one[r] / two[r] for r in one if r in two and two[r] > 0]
        cells.append(f"{code} {median(ratios):.2f} ({min(ratios):.2f}-{max(ratios):.2f})" if ratios else f"{code} -")
    print(f"{scene:>9}   " + "   ".join(cells))
# The same pairing for the codes: within a repetition the two codes run back to back on the same scene and thread
# count, so a host that drifts over minutes moves both; the median of the per-repetition ratios is the steadier
# figure where the drift between repetitions is large (the table's ratio of medians mixes repetitions).
print("arkdem / LIGGGHTS, median of the per-repetition ratios t(LIGGGHTS) / t(arkdem) (range):")
for scene in sorted({k[0] for k in runs}, key=lambda s: (s.startswith("dense"), SIZES[s])):
    cells = []
    for th in sorted({k[2] for k in reps_of if k[0] == scene}):
        a, l = reps_of.get((scene, "arkdem", th), {}), reps_of.get((scene, "liggghts", th), {})
        ratios = [l[r] / a[r] for r in a if r in l and a[r] > 0]
        cells.append(f"{th} thread(s) {median(ratios):.2f} ({min(ratios):.2f}-{max(ratios):.2f})" if ratios else
                     f"{th} thread(s) -")
    print(f"{scene:>9}   " + "   ".join(cells))
# The host's steal time (a virtual machine's CPUs ready to run while the host ran something else), per run: where
# it is large the run is slowed by the host, not by its code. The medians per configuration, and the paired ratios
# again from only the repetitions in which both codes' runs lost less than STEAL_MAX per cent.
STEAL_MAX = 5.0
steal = defaultdict(dict)
for row in csv.DictReader(open(path)):
    if row.get("steal_pct") not in (None, ""):
        steal[(row["scene"], row["code"], int(row["threads"]))][row["rep"]] = float(row["steal_pct"])
if steal:
    print(f"host steal time per run, median % (range); paired ratios t(LIGGGHTS) / t(arkdem) from the repetitions "
          f"in which both runs lost under {STEAL_MAX:.0f} %:")
    for scene in sorted({k[0] for k in runs}, key=lambda s: (s.startswith("dense"), SIZES[s])):
        cells = []
        for th in sorted({k[2] for k in reps_of if k[0] == scene}):
            sa, sl = steal.get((scene, "arkdem", th), {}), steal.get((scene, "liggghts", th), {})
            if not sa or not sl:
                continue
            a, l = reps_of.get((scene, "arkdem", th), {}), reps_of.get((scene, "liggghts", th), {})
            calm = [l[r] / a[r] for r in a if r in l and r in sa and r in sl and sa[r] < STEAL_MAX and sl[r] < STEAL_MAX]
            st = lambda d: f"{median(d.values()):.0f} ({min(d.values()):.0f}-{max(d.values()):.0f})"
            cells.append(f"{th} thr: steal arkdem {st(sa)} LIGGGHTS {st(sl)}; calm pairs " +
                         (f"{median(calm):.2f} ({len(calm)} of {len(a)})" if calm else f"none of {len(a)}"))
        print(f"{scene:>9}   " + "   ".join(cells))
fig, ax = plt.subplots(figsize=(6.5, 4))
for (code, th, kind), pts in sorted(series.items()):
    ax.plot([p[0] for p in pts], [p[1] for p in pts], ("o-" if code == "arkdem" else "s--") if kind == "dilute" else
            ("^-" if code == "arkdem" else "v--"), label=f"{code}, {th} thread{'s' if th > 1 else ''}, {kind}")
ax.set_xscale("log")
ax.set_xlabel("particles N")
ax.set_ylabel("million particle-steps per second")
ax.set_title(f"Peer scene (lattice start) and settled beds, medians\narkdem {build}", fontsize=10)
ax.grid(alpha=0.3)
ax.legend(fontsize=8)
fig.tight_layout()
fig.savefig(chart, dpi=120)
print(f"chart: {chart}")
