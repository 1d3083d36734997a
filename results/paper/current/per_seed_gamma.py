#!/usr/bin/env python3
"""γ of each seed's own S curve over K_b ≤ H⟨d⟩ at (β, protocol), from aggregate.h5 alone, and
their mean with a Student-t 95 % interval over seeds: the seed spread of γ, which the pooled
curve's fit interval (scatter of the K_b points about one mean curve) does not measure.

Usage: per_seed_gamma.py AGGREGATE.h5 [BETA] [PROTOCOL]   (default 1.54 dense)
H⟨d⟩ is the curve's (`/curves` h_times_mean_diameter_n_m), as the report's fixed-range γ uses.
"""
import sys

import h5py
import numpy as np
from scipy import stats

path = sys.argv[1]
beta = float(sys.argv[2]) if len(sys.argv) > 2 else 1.54
protocol = sys.argv[3] if len(sys.argv) > 3 else "dense"
f = h5py.File(path, "r")
r, c = f["runs"], f["curves"]
text = lambda d: [x.decode() if isinstance(x, bytes) else x for x in d[()]]
k = [i for i, (b, p) in enumerate(zip(c["beta"][()], text(c["protocol"]))) if b == beta and p == protocol]
hd = c["h_times_mean_diameter_n_m"][k[0]]
rows = [
    (s, kb, S)
    for s, b, p, kb, S in zip(r["seed"][()], r["beta"][()], text(r["protocol"]), r["kb_n_m"][()], r["shape_parameter_rad"][()])
    if b == beta and p == protocol and np.isfinite(S) and S > 0
]
gammas = []
for seed in sorted({s for s, _, _ in rows}):
    pts = [(kb, S) for s, kb, S in rows if s == seed and kb <= hd]
    if len(pts) < 3:
        continue
    x, y = np.log([p[0] for p in pts]), np.log([p[1] for p in pts])
    g = -np.polyfit(x, y, 1)[0]
    gammas.append(g)
    print(f"seed {seed}: γ = {g:.3f} over {len(pts)} K_b ≤ H⟨d⟩ = {hd:.3e} N m")
n = len(gammas)
m, sd = np.mean(gammas), np.std(gammas, ddof=1)
hw = stats.t.ppf(0.975, n - 1) * sd / np.sqrt(n)
print(f"β {beta} {protocol}: {n} seeds, γ = {m:.3f} ± {hw:.3f} (95 % t, {n - 1} dof), sd {sd:.3f}")
