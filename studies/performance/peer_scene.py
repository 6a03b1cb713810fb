#!/usr/bin/python3
"""Writes the peer benchmark scene of ../shared/physics-references.md as an arkdem scene file.

N = nx*ny*nz spheres, r = 1 mm, rho = 2500, E = 1e7 Pa, nu = 0.3, simple-cubic lattice of spacing 2.2 mm with
centres at ((i+.5)s, (j+.5)s, (k+.5)s), velocities from the deterministic sin hash (amplitude 0.1 m/s), six
frictional walls x = 0, nx s; y = 0, ny s; z = 0, (nz+2) s; gravity 9.81 along -z; Hertz-Mindlin e = 0.5, mu = 0.5
for particles and walls alike; dt = 0.2 T_Rayleigh; skin 0.5 r; nothing saved during the run.

usage: peer_scene.py [--no-energy-balance] NX NY NZ STEPS INTEGRATOR [NVECTOR] > scene.json
       peer_scene.py [--no-energy-balance] --dense CSV NX NY NZ STEPS INTEGRATOR > scene.json   (the settled bed of
       ../shared/data)
--no-energy-balance: "energy_balance": false (no elastic and dissipated energies booked, as LIGGGHTS books none;
the trajectory is the same: docs/scene-format.md).
"""
import json
import sys

args = sys.argv[1:]
balance = "--no-energy-balance" not in args
args = [a for a in args if a != "--no-energy-balance"]
dense = None
if args[0] == "--dense":
    dense, args = args[1], args[2:]
nx, ny, nz, steps = (int(a) for a in args[0:4])
sys.argv = [sys.argv[0]] + args
integrator = sys.argv[5]
nvector = sys.argv[6] if len(sys.argv) > 6 else "arkdem"
s, r = 2.2e-3, 1e-3
dt = 0.2 * 8.654263773319336e-05  # 0.2 T_Rayleigh (arkdem timestep reports the same)
walls = []
for axis, hi in ((0, nx * s), (1, ny * s), (2, (nz + 2) * s)):
    n = [0, 0, 0]
    n[axis] = 1
    walls.append({"type": "plane", "point": [0, 0, 0], "normal": list(n)})
    p = [0, 0, 0]
    p[axis] = hi
    n[axis] = -1
    walls.append({"type": "plane", "point": p, "normal": list(n)})
integ = integrator if integrator in ("verlet", "leapfrog") else {"name": integrator, "nvector": nvector}
scene = {
    "materials": [{"name": "m", "density": 2500, "youngs_modulus": 1e7, "poisson_ratio": 0.3}],
    "interactions": [
        {"materials": ["m", "m"], "model": "hertz_mindlin", "restitution": 0.5, "sliding_friction": 0.5},
        {"materials": ["m", "rigid"], "model": "hertz_mindlin", "restitution": 0.5, "sliding_friction": 0.5}],
    "generators": [{"type": "lattice", "packing": "sc", "counts": [nx, ny, nz], "spacing": s,
                    "origin": [0.5 * s, 0.5 * s, 0.5 * s], "radius": r, "material": "m",
                    "random_velocity": {"amplitude": 0.1, "kind": "sin_hash"}}],
    "walls": walls,
    "neighbor": {"skin": 0.5 * r},
    "simulator": {"simulation_step": {"fraction_of_recommended": 0.2}, "saving_step": steps * dt,
                  "end_time": steps * dt, "external_acceleration": [0, 0, -9.81], "integrator": integ},
}
if not balance:
    scene["simulator"]["energy_balance"] = False
if dense:
    # The settled bed: same material, law, walls (box 0..nx s, 0..ny s, 0..(nz+2) s) and step.
    scene["generators"] = [{"type": "file", "path": dense, "material": "m"}]
json.dump(scene, sys.stdout, indent=1)
