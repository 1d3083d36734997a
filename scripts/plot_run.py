#!/usr/bin/env python3
"""Redraw the root trajectory (paper figure 2 style) of one rootdem growth file with the
rootdem_reader package (python/; `pip install ./python`, or used from the source tree) and
matplotlib: positions in units of the mean grain diameter <d>, relative to the soil surface.

usage: plot_run.py RUN/growth.h5 OUT.png
"""
import os
import sys

try:
    import rootdem_reader as rr
except ImportError:  # not installed: the copy in this source tree
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "python"))
    import rootdem_reader as rr

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

path, out = sys.argv[1], sys.argv[2]
run = rr.open_run(path)
assert run.kind == "growth", "not a growth file"
info = run.group_attrs("run")
d, surface = float(info["mean_diameter_m"]), float(info["surface_y_m"])
kb = float(run.group_attrs("root")["kb_n_m"])
stop = info["stop_reason"]
grains = run.grains()
# Centre line without the fixed first element: bases of elements 1..n, then the tip.
line = run.centre_line()
x0 = line[0, 0]
fig, ax = plt.subplots(figsize=(5, 6))
for px, py, r in zip(grains["x"], grains["y"], grains["radius"]):
    ax.add_patch(plt.Circle(((px - x0) / d, (py - surface) / d), r / d, color="0.85"))
ax.plot((line[:, 0] - x0) / d, (line[:, 1] - surface) / d, "C3-", lw=2)
ax.set_aspect("equal")
ax.autoscale_view()
ax.set_xlabel("x / <d> (from the root's start)")
ax.set_ylabel("(y - y_surface) / <d>")
ax.set_title(f"K_b = {kb:.3g} N m/rad ({stop})")
fig.savefig(out, dpi=100)
print(f"{len(line)} centre-line points, {grains.rows} grains, stop_reason {stop}")
