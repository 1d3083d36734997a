#!/usr/bin/env python3
"""Error against wall time, log-log, one curve per setting, from `rootdem study`'s CSV.

Usage: python3 scripts/plot_study.py study.csv [out.png]
Each curve starts at the reference (tightest settings, error 0 is drawn at the axis floor) and
follows one setting as it is loosened. Panels: tip deviation (<d>), |ΔS| (rad), max grain-root
overlap (R_r).
"""
import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

path = sys.argv[1]
out = sys.argv[2] if len(sys.argv) > 2 else path.rsplit(".", 1)[0] + ".png"
rows = list(csv.DictReader(open(path)))
ref = rows[0]
metrics = [("tip_deviation_d", "tip deviation / <d>"), ("abs_delta_s_rad", "|ΔS| (rad)"),
           ("max_root_overlap_r", "max grain-root overlap / R_r")]
fig, axes = plt.subplots(1, len(metrics), figsize=(5 * len(metrics), 4))
for ax, (key, label) in zip(axes, metrics):
    floor = min([float(r[key]) for r in rows if float(r[key]) > 0] or [1e-6]) / 3
    for setting in dict.fromkeys(r["setting"] for r in rows[1:]):
        pts = [ref] + [r for r in rows if r["setting"] == setting]
        if setting == "defaults":
            pts = pts[1:]
        x = [float(r["wall_time_s"]) for r in pts]
        y = [max(float(r[key]), floor) for r in pts]
        ax.loglog(x, y, "o-" if setting != "defaults" else "k*", ms=6 if setting != "defaults" else 12,
                  label=setting)
        for r in pts[1:]:
            if setting != "defaults":
                ax.annotate(r["value"], (float(r["wall_time_s"]), max(float(r[key]), floor)), fontsize=7)
    ax.set_xlabel("wall time (s)")
    ax.set_ylabel(label)
    ax.grid(True, which="both", alpha=0.3)
axes[0].legend(fontsize=8)
fig.tight_layout()
fig.savefig(out, dpi=120)
print(out)
