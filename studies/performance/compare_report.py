#!/usr/bin/python3
"""Table and chart for liggghts_compare.sh: medians and ranges per (N, threads, code), ratio arkdem/LIGGGHTS."""
import csv
import sys
from collections import defaultdict
from statistics import median

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt

path, steps, chart = sys.argv[1], int(sys.argv[2]), sys.argv[3]
runs = defaultdict(list)
contacts = defaultdict(list)
for row in csv.DictReader(open(path)):
    key = (int(row["N"]), int(row["threads"]), row["code"])
    runs[key].append(float(row["loop_s"]))
    contacts[key].append(float(row["contacts_per_particle"]))
print(f"{'N':>8} {'thr':>3} {'arkdem Mps/s':>13} {'(range)':>15} {'LIGGGHTS Mps/s':>15} {'(range)':>15} "
      f"{'ratio':>6} {'contacts a/L':>14} {'agree':>6}")
series = defaultdict(list)
for n, th in sorted({(k[0], k[1]) for k in runs}):
    a, l = runs[(n, th, "arkdem")], runs[(n, th, "liggghts")]
    rate = lambda ts: n * steps / median(ts) / 1e6
    rng = lambda ts: f"{n * steps / max(ts) / 1e6:.2f}-{n * steps / min(ts) / 1e6:.2f}"
    ca, cl = median(contacts[(n, th, "arkdem")]), median(contacts[(n, th, "liggghts")])
    ok = abs(ca - cl) <= 0.1 * cl
    print(f"{n:>8} {th:>3} {rate(a):>13.2f} {rng(a):>15} {rate(l):>15.2f} {rng(l):>15} {rate(a) / rate(l):>6.2f} "
          f"{ca:>6.3f}/{cl:<6.3f} {'yes' if ok else 'NO':>6}")
    series[("arkdem", th)].append((n, rate(a)))
    series[("LIGGGHTS", th)].append((n, rate(l)))
fig, ax = plt.subplots(figsize=(6.5, 4))
for (code, th), pts in sorted(series.items()):
    ax.plot([p[0] for p in pts], [p[1] for p in pts], "o-" if code == "arkdem" else "s--",
            label=f"{code}, {th} thread{'s' if th > 1 else ''}")
ax.set_xscale("log")
ax.set_xlabel("particles N")
ax.set_ylabel("million particle-steps per second")
ax.set_title(f"Peer scene, {steps} steps, medians")
ax.grid(alpha=0.3)
ax.legend(fontsize=8)
fig.tight_layout()
fig.savefig(chart, dpi=120)
print(f"chart: {chart}")
