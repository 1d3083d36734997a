#!/usr/bin/env python3
"""Redraw the root trajectory (paper figure 2 style) of one rootdem growth file with h5py and
matplotlib only: positions in units of the mean grain diameter <d>, relative to the soil surface.

usage: plot_run.py RUN/growth.h5 OUT.png
"""
import sys

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

path, out = sys.argv[1], sys.argv[2]
with h5py.File(path, "r") as f:
    assert f.attrs["file_kind"] == "growth", "not a growth file"
    el = f["root/elements"]
    base, end = el["base"][:], el["end"][:]
    d = float(f["run"].attrs["mean_diameter_m"])
    surface = float(f["run"].attrs["surface_y_m"])
    kb = float(f["root"].attrs["kb_n_m"])
    stop = f["run"].attrs["stop_reason"]
    pos, rad = f["grains/position"][:], f["grains/radius"][:]
# Centre line without the fixed first element: bases of elements 1..n, then the tip.
x = list(base[1:, 0]) + [end[-1, 0]]
y = list(base[1:, 1]) + [end[-1, 1]]
x0 = x[0]
fig, ax = plt.subplots(figsize=(5, 6))
for (px, py), r in zip(pos, rad):
    ax.add_patch(plt.Circle(((px - x0) / d, (py - surface) / d), r / d, color="0.85"))
ax.plot([(v - x0) / d for v in x], [(v - surface) / d for v in y], "C3-", lw=2)
ax.set_aspect("equal")
ax.autoscale_view()
ax.set_xlabel("x / <d> (from the root's start)")
ax.set_ylabel("(y - y_surface) / <d>")
ax.set_title(f"K_b = {kb:.3g} N m/rad ({stop})")
fig.savefig(out, dpi=100)
print(f"{len(x)} centre-line points, {len(rad)} grains, stop_reason {stop}")
