#!/usr/bin/python3
"""Converts a settled-bed CSV of ../shared/data (id, x, y, z, vx, vy, vz, omegax, omegay, omegaz, radius) into a
LIGGGHTS data file (atom_style granular) for the box 0..NX s x 0..NY s x 0..(NZ+2) s, widened by 2.2 mm.
usage: csv_to_liggghts.py CSV NX NY NZ > data.lmp"""
import sys

path, nx, ny, nz = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
s, pad, rho = 2.2e-3, 2.2e-3, 2500.0
rows = [l.split(",") for l in open(path) if l.strip() and not l.startswith("#") and not l.startswith("id")]
out = sys.stdout
out.write("LIGGGHTS data file from %s\n\n%d atoms\n1 atom types\n\n" % (path, len(rows)))
out.write("%.17g %.17g xlo xhi\n%.17g %.17g ylo yhi\n%.17g %.17g zlo zhi\n\nAtoms\n\n"
          % (-pad, nx * s + pad, -pad, ny * s + pad, -pad, (nz + 2) * s + pad))
for r in rows:
    out.write("%s 1 %.17g %.17g %s %s %s\n" % (r[0], 2 * float(r[10]), rho, r[1], r[2], r[3]))
out.write("\nVelocities\n\n")
for r in rows:
    out.write("%s %s %s %s %s %s %s\n" % (r[0], r[4], r[5], r[6], r[7], r[8], r[9].strip()))
