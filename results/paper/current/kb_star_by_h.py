#!/usr/bin/env python3
"""K_b*/(H⟨d⟩) at (β, protocol) under three definitions of H, from aggregate.h5 alone: the
report's (the rod's cap force over each root's θ band, averaged over the curve's cells), the cap
force over the bands of the roots that stay in the soil (the deep bands, K_b at and above the
first cell with no emerged root), and the window H (the rod's total force over its steady
window, `/penetrations` h_times_mean_diameter_n_m, mean over the tests). K_b* is the curve's
two-regime break (`/curves` kb_star_n_m, with its profile interval). The paper's H is "the
force needed to push a rigid rod into the soil"; which force it is does not change γ (a constant
factor) but sets K_b*/(H⟨d⟩).

Usage: kb_star_by_h.py AGGREGATE.h5 [BETA] [PROTOCOL]   (default 1.54 dense)
"""
import sys

import h5py
import numpy as np

path = sys.argv[1]
beta = float(sys.argv[2]) if len(sys.argv) > 2 else 1.54
protocol = sys.argv[3] if len(sys.argv) > 3 else "dense"
f = h5py.File(path, "r")
text = lambda d: [x.decode() if isinstance(x, bytes) else x for x in d[()]]
mine = lambda g: [i for i, (b, p) in enumerate(zip(g["beta"][()], text(g["protocol"]))) if b == beta and p == protocol]
c, cells, pen = f["curves"], f["cells"], f["penetrations"]
k = mine(c)[0]
star = [c[n][k] for n in ("kb_star_n_m", "kb_star_lo_n_m", "kb_star_hi_n_m")]
ks = [i for i in mine(cells) if cells["seeds"][i] > 0]
kb = cells["kb_n_m"][()][ks]
emerged = cells["emerged_count"][()][ks]
hd_cells = cells["h_times_mean_diameter_n_m"][()][ks]
first_deep = next(j for j in range(len(ks)) if emerged[j:].sum() == 0)
defs = {
    "cap force over each root's band, mean over cells (the report's)": c["h_times_mean_diameter_n_m"][k],
    f"cap force over the deep bands (K_b >= {kb[first_deep]:.3g} N m, {len(ks) - first_deep} cells)": hd_cells[first_deep:].mean(),
    f"window H, the rod's total force ({len(mine(pen))} tests)": pen["h_times_mean_diameter_n_m"][()][mine(pen)].mean(),
}
print(f"β {beta} {protocol}: K_b* = {star[0]:.3e} [{star[1]:.3e}, {star[2]:.3e}] N m")
for name, hd in defs.items():
    print(f"  H⟨d⟩ = {hd:.3e} N m ({name}): K_b*/(H⟨d⟩) = {star[0] / hd:.2f} [{star[1] / hd:.2f}, {star[2] / hd:.2f}]")
