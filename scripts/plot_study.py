#!/usr/bin/env python3
"""Error against wall time, log-log, one curve per setting, from `rootdem study`'s CSV.

Usage: python3 scripts/plot_study.py study.csv [out.png]
(`rootdem study` itself writes the same figure as study_work_precision.{png,svg}; this script is
for collaborators who want to restyle it.)
Each curve starts at the reference (tightest settings, error 0 is drawn at the axis floor) and
follows one setting as it is loosened. Panels: tip deviation (<d>), |ΔS| (rad), |ΔH| / H_ref
against the penetration test's wall time (when the CSV has the H columns; rows without a
penetration test are skipped), max grain-root overlap (R_r).
"""
import csv
import math
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

path = sys.argv[1]
out = sys.argv[2] if len(sys.argv) > 2 else path.rsplit(".", 1)[0] + ".png"
rows = list(csv.DictReader(open(path)))
ref = rows[0]
# (label, error of a row or None, wall time of a row)
metrics = [("tip deviation / <d>", lambda r: float(r["tip_deviation_d"]), "wall_time_s"),
           ("|ΔS| (rad)", lambda r: float(r["abs_delta_s_rad"]), "wall_time_s")]
if "abs_delta_h_n" in ref and math.isfinite(float(ref["h_n"])) and float(ref["h_n"]) != 0:
    h0 = abs(float(ref["h_n"]))
    metrics.append(("|ΔH| / H_ref (penetration test)", lambda r: float(r["abs_delta_h_n"]) / h0,
                    "h_wall_time_s"))
metrics.append(("max grain-root overlap / R_r", lambda r: float(r["max_root_overlap_r"]), "wall_time_s"))
fig, axes = plt.subplots(1, len(metrics), figsize=(5 * len(metrics), 4))
for ax, (label, err, wall) in zip(axes, metrics):
    ok = [r for r in rows if math.isfinite(err(r)) and math.isfinite(float(r[wall]))]
    floor = min([err(r) for r in ok if err(r) > 0] or [1e-6]) / 3
    for setting in dict.fromkeys(r["setting"] for r in ok[1:]):
        pts = [ref] + [r for r in ok if r["setting"] == setting]
        if setting == "defaults":
            pts = pts[1:]
        x = [float(r[wall]) for r in pts]
        y = [max(err(r), floor) for r in pts]
        ax.loglog(x, y, "o-" if setting != "defaults" else "k*", ms=6 if setting != "defaults" else 12,
                  label=setting)
        for r in pts[1:]:
            if setting != "defaults":
                ax.annotate(r["value"], (float(r[wall]), max(err(r), floor)), fontsize=7)
    ax.set_xlabel("wall time (s)")
    ax.set_ylabel(label)
    ax.grid(True, which="both", alpha=0.3)
axes[0].legend(fontsize=8)
fig.tight_layout()
fig.savefig(out, dpi=120)
print(out)
