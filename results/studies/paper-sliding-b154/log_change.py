#!/usr/bin/env python3
"""The change of S between two aggregates of the same runs, in units a 3-seed cell can carry.

Usage: log_change.py A/aggregate.h5 B/aggregate.h5

At 3 seeds a cell's own spread of S (2 degrees of freedom) is too noisy to standardize a
pair by, so this reads the change on the log scale, where the seed spread is nearly the same in
every cell (S falls 100-fold over K_b, its spread with it): d = ln S_B − ln S_A per pair (same
seed, protocol, β, K_b), and σ = the pooled within-cell sd of ln S_A over the cells' seeds
(Σ (n_c − 1) dof). The criterion of issue 11 item 3, |ΔS| below the statistical error of a
10-seed cell, reads |mean d| < σ/√10; issue 10's bar is half of it. Intervals: Student-t of the
pairs' mean (pairs of one seed share a packing, so the pairs are not all independent: the
interval is a little narrow). Prints the pooled line and one per third of the K_b range.
"""
import math
import statistics
import sys

import h5py


def runs(path):
    with h5py.File(path) as f:
        r = f["runs"]
        key = zip(r["seed"][:], r["protocol"].asstr()[:], r["beta"][:], r["kb_n_m"][:])
        return {(int(s), p, float(b), float(k)): float(v)
                for (s, p, b, k), v in zip(key, r["shape_parameter_rad"][:])}


def t975(dof):
    z = 1.959963984540054
    return z + (z**3 + z) / (4 * dof) + (5 * z**5 + 16 * z**3 + 3 * z) / (96 * dof**2)


def same_kb(a, b):
    return abs(a - b) <= 1e-9 * max(a, b)


def main(a_path, b_path):
    a, b = runs(a_path), runs(b_path)
    pairs = []
    for (s, p, beta, kb), sa in a.items():
        sb = [v for (s2, p2, b2, k2), v in b.items()
              if (s2, p2, b2) == (s, p, beta) and same_kb(k2, kb)]
        if sb and sa > 0 and sb[0] > 0:
            pairs.append(((beta, p, kb), s, math.log(sb[0]) - math.log(sa), math.log(sa)))
    cells = {}
    for cell, _, _, la in pairs:
        cells.setdefault(cell, []).append(la)
    ss = sum(sum((x - statistics.fmean(v)) ** 2 for x in v) for v in cells.values() if len(v) > 1)
    dof = sum(len(v) - 1 for v in cells.values() if len(v) > 1)
    sigma = math.sqrt(ss / dof)
    se10 = sigma / math.sqrt(10)
    print(f"{len(pairs)} pairs in {len(cells)} cells; within-cell sd of ln S_A sigma = {sigma:.3f} "
          f"({dof} dof); one SE of a 10-seed cell = {se10:.3f}, half = {se10 / 2:.3f}")
    kbs = sorted({c[2] for c in cells})
    thirds = [kbs[: len(kbs) // 3], kbs[len(kbs) // 3: 2 * len(kbs) // 3], kbs[2 * len(kbs) // 3:]]
    groups = [("all", kbs)] + list(zip(["soft third", "middle third", "stiff third"], thirds))
    for name, ks in groups:
        d = [x for c, _, x, _ in pairs if any(same_kb(c[2], k) for k in ks)]
        m = statistics.fmean(d)
        hw = t975(len(d) - 1) * statistics.stdev(d) / math.sqrt(len(d))
        verdict = ("within 1 SE" if abs(m) + hw < se10 else
                   "estimate within 1 SE" if abs(m) < se10 else "beyond 1 SE")
        print(f"{name:>12}: {len(d):3d} pairs, mean d = {m:+.3f} ± {hw:.3f} "
              f"({(math.exp(m) - 1) * 100:+.1f} % of S), {m / sigma:+.3f} sigma: {verdict}")


if __name__ == "__main__":
    main(*sys.argv[1:3])
