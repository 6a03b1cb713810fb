#!/usr/bin/python3
"""Energy table and chart of an arkdem result file: kinetic, elastic, dissipated, work of the external field and
the balance residual (kinetic + elastic + dissipated + removed - initial - work), which measures how well the run
conserves energy."""
import sys

import h5py
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np


def main(path, chart):
    with h5py.File(path, "r") as f:
        t = f["time"][:]
        e = {k: f["energy/" + k][:] for k in ("kinetic_translational", "kinetic_rotational", "elastic",
                                              "dissipated", "external_work", "removed_by_domain")}
        for k in ("elastic_bond", "released_by_breakage"):  # bonds (older files lack them)
            e[k] = f["energy/" + k][:] if "energy/" + k in f else np.zeros_like(t)
        status = f["run/status"][()].decode() if isinstance(f["run/status"][()], bytes) else f["run/status"][()]
        steps = int(f["run/steps"][()])
        wall = float(f["run/wall_time"][()])
        n = f["particles/radius"].shape[0]
    if np.isnan(e["elastic"]).all() and np.isnan(e["dissipated"]).all():
        sys.exit(f"{path}: the run booked no energy balance (its scene has \"energy_balance\": false): "
                 "no elastic and dissipated energies to report")
    mech = e["kinetic_translational"] + e["kinetic_rotational"] + e["elastic"] + e["elastic_bond"]
    residual = (mech + e["dissipated"] + e["removed_by_domain"] + e["released_by_breakage"] - mech[0]
                - e["external_work"])
    flow = mech[0] + np.abs(e["external_work"]) + e["dissipated"]
    print(f"\n{path}: {n} particles, status {status}, {steps} steps, {wall:.2f} s in the loop "
          f"({steps * n / max(wall, 1e-12):.3g} particle-steps/s)")
    print(f"{'t [s]':>10} {'kinetic [J]':>12} {'rotational':>12} {'elastic*':>12} {'dissipated':>12} "
          f"{'ext. work':>12} {'residual':>10}")
    for k in np.unique(np.linspace(0, len(t) - 1, 11).astype(int)):
        print(f"{t[k]:10.4f} {e['kinetic_translational'][k]:12.4e} {e['kinetic_rotational'][k]:12.4e} "
              f"{e['elastic'][k] + e['elastic_bond'][k]:12.4e} {e['dissipated'][k]:12.4e} {e['external_work'][k]:12.4e} "
              f"{residual[k] / max(flow[k], 1e-300):10.2%}")
    print("(* contacts and bonds; the residual also counts energy released by bond breakage)")
    fig, ax = plt.subplots(figsize=(7, 4.2))
    ax.plot(t, e["kinetic_translational"], label="kinetic (translation)")
    ax.plot(t, e["kinetic_rotational"], label="kinetic (rotation)")
    ax.plot(t, e["elastic"], label="elastic")
    if e["elastic_bond"].any() or e["released_by_breakage"].any():
        ax.plot(t, e["elastic_bond"], label="elastic (bonds)")
        ax.plot(t, e["released_by_breakage"], label="released by breakage")
    ax.plot(t, e["dissipated"], label="dissipated")
    ax.plot(t, e["external_work"], "--", label="work of gravity")
    ax.plot(t, residual, ":", color="k", label="balance residual")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("energy [J]")
    ax.set_title(f"Energy history, {n} spheres ({status})")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(chart, dpi=120)
    print(f"chart: {chart}")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
