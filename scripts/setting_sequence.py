#!/usr/bin/env python3
"""The default's own error of one setting, from three or more ensembles along a sequence of it
(issue 10 item 5), by regression rather than from one pair of settings.

Usage: scripts/setting_sequence.py REF X1=FOLDER1 X2=FOLDER2 ... [--draws N]

REF is the ensemble at the default (x = 1); each Xk=FOLDERk the same job at a setting whose
error coordinate is x = Xk. The error coordinate is the quantity the error is first order in,
relative to the default's: for the contact stiffness x = k_n(default) / k_n (k_n × 0.5 is
x = 2, k_n × 2 is x = 0.5, the rigid limit x = 0); for the time step x = dt / dt(default).

Model, per run (seed, protocol, β, K_b), first order in x: S(x) = S₀ + c x, so the default's
error is ε(1) = S(1) − S₀ = c and the error at x is c x. For each (seed, cell) with all points
present, c is the least-squares slope over the points, divided by the cell's seed spread of S
in REF (as `rootdem compare`'s S_std row: a bias of δ sd in every cell shows as δ). Printed:
- c pooled over the (seed, cell) groups with its 95 % Student-t interval (the groups as
  independent, as the S_std row treats its pairs), and a 95 % seed bootstrap (whole seeds
  resampled, the cells of one seed share their packings);
- against the bar of issue 10, half the standard error of a 10-seed cell, ½/√10 sd: whether
  the default is within it, and the largest x whose error c x is (interval included);
- with three or more distinct x, the curvature: the quadratic term of S = S₀ + c x + q x², in
  the same units, which says whether first order describes the points.
Markdown on stdout. Reads only each folder's summary.csv.
"""
import math
import random
import statistics
import sys

from setting_change import growth_rows, t975

BAR = 0.5 / math.sqrt(10)


def points(ref, others):
    """{(seed, cell): [(x, S)]} for the groups present at every x; cell = (β, protocol, K_b)."""
    folders = [(1.0, growth_rows(ref))] + [(x, growth_rows(f)) for x, f in others]
    groups = {}
    for key, runs in folders[0][1].items():
        for kb, s_ref in runs:
            pts = [(1.0, s_ref)]
            for x, rows in folders[1:]:
                match = [s for k, s in rows.get(key, []) if abs(k - kb) <= 1e-9 * max(k, kb)]
                if match:
                    pts.append((x, match[0]))
            if len(pts) == len(folders):
                groups[(key[0], (key[2], key[1], kb))] = pts
    return groups


def cell_spreads(ref):
    """{cell: seed spread of S in REF}, cells with two or more seeds and a spread."""
    cells = {}
    for (seed, protocol, beta), runs in growth_rows(ref).items():
        for kb, s in runs:
            cells.setdefault((beta, protocol, kb), []).append(s)
    return {c: statistics.stdev(v) for c, v in cells.items() if len(v) >= 2 and statistics.stdev(v) > 0}


def slope(pts):
    """Least-squares slope dS/dx over the points."""
    xm = statistics.fmean(x for x, _ in pts)
    sxx = sum((x - xm) ** 2 for x, _ in pts)
    return sum((x - xm) * s for x, s in pts) / sxx


def curvature(pts):
    """Quadratic coefficient q of S = a + c x + q x² (exact through three points)."""
    xs = [x for x, _ in pts]
    m = [[1.0, x, x * x] for x in xs]
    # Normal equations, 3 × 3, by Cramer's rule.
    a = [[sum(r[i] * r[j] for r in m) for j in range(3)] for i in range(3)]
    b = [sum(r[i] * s for r, (_, s) in zip(m, pts)) for i in range(3)]

    def det(mm):
        return (
            mm[0][0] * (mm[1][1] * mm[2][2] - mm[1][2] * mm[2][1])
            - mm[0][1] * (mm[1][0] * mm[2][2] - mm[1][2] * mm[2][0])
            + mm[0][2] * (mm[1][0] * mm[2][1] - mm[1][1] * mm[2][0])
        )

    a2 = [row[:2] + [b[i]] for i, row in enumerate(a)]
    return det(a2) / det(a)


def interval(values):
    n = len(values)
    m = statistics.fmean(values)
    return m, t975(n - 1) * statistics.stdev(values) / math.sqrt(n)


def seed_bootstrap(per_seed, draws, rng):
    """95 % percentile interval of the pooled mean, whole seeds resampled."""
    seeds = sorted(per_seed)
    means = []
    for _ in range(draws):
        pick = [per_seed[rng.choice(seeds)] for _ in seeds]
        flat = [v for vs in pick for v in vs]
        means.append(statistics.fmean(flat))
    means.sort()
    return means[int(0.025 * draws)], means[int(0.975 * draws) - 1]


def main(argv):
    draws = 4000
    if "--draws" in argv:
        k = argv.index("--draws")
        draws = int(argv[k + 1])
        argv = argv[:k] + argv[k + 2 :]
    if len(argv) < 3:
        sys.exit("usage: setting_sequence.py REF X1=FOLDER1 X2=FOLDER2 ... [--draws N]")
    ref = argv[1]
    others = []
    for a in argv[2:]:
        x, _, folder = a.partition("=")
        others.append((float(x), folder))
    groups = points(ref, others)
    sd = cell_spreads(ref)
    slopes, curv, per_seed = [], [], {}
    for (seed, cell), pts in groups.items():
        if cell not in sd:
            continue
        c = slope(pts) / sd[cell]
        slopes.append(c)
        per_seed.setdefault(seed, []).append(c)
        if len({x for x, _ in pts}) >= 3:
            curv.append(curvature(pts) / sd[cell])
    if len(slopes) < 3:
        sys.exit(f"setting_sequence.py: only {len(slopes)} (seed, cell) groups in common")
    xs = ", ".join(f"{x:g} ({f})" for x, f in [(1.0, ref)] + others)
    print(f"**Error of the default along x = {xs}**\n")
    m, hw = interval(slopes)
    lo, hi = seed_bootstrap(per_seed, draws, random.Random(1))
    within = abs(m) + hw <= BAR
    worst = max(abs(m - hw), abs(m + hw))
    x_ok = BAR / worst if worst > 0 else math.inf
    print("| groups | seeds | ε(default) = c (sd) [95 % t] | [95 % seed bootstrap] | bar ± ½/√10 sd | default within? | largest x within (t) |")
    print("|---|---|---|---|---|---|---|")
    print(
        f"| {len(slopes)} | {len(per_seed)} | {m:+.3f} [{m - hw:+.3f}, {m + hw:+.3f}] "
        f"| [{lo:+.3f}, {hi:+.3f}] | ± {BAR:.3f} | {'yes' if within else 'no'} | {x_ok:.2f} |"
    )
    if curv:
        qm, qhw = interval(curv)
        print(f"\ncurvature q (sd per x², {len(curv)} groups): {qm:+.3f} [{qm - qhw:+.3f}, {qm + qhw:+.3f}]"
              f"{' (0 inside: first order is consistent with the points)' if abs(qm) <= qhw else ' (0 outside: not first order)'}")


if __name__ == "__main__":
    main(sys.argv)
