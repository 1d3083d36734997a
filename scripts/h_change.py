#!/usr/bin/env python3
"""What one changed setting did to the penetration tests: NEW − OLD, paired run by run.

    scripts/h_change.py OLD.h5 NEW.h5 > change.md

OLD and NEW are aggregate.h5 files of two H jobs that differ in one setting (for example the
contact stiffness k_n of the deposits and tests). A test pairs with the test of the same seed,
protocol and β in the other file (a seed draws the same grains in both jobs, so the draw's share
of H cancels); a packing with the packing of the same seed and protocol. Prints, as Markdown,
the mean over the pairs of the change of Φ and the relative change (%) of the window H and the
cap force, pooled and per β, each with its 95 % Student-t interval over the pairs.
"""
import math
import sys

import h5py
import numpy as np

from h_separation import t_quantile, table


def tests(path):
    with h5py.File(path, "r") as f:
        pens = {(int(r["seed"]), r["protocol"], float(r["beta"])): r for r in table(f, "penetrations")}
        packs = {(int(r["seed"]), r["protocol"]): float(r["packing_fraction"])
                 for r in table(f, "packings")}
    return pens, packs


def row(name, d):
    d = np.asarray([x for x in d if np.isfinite(x)], dtype=float)
    n = len(d)
    if n < 2:
        return f"| {name} | {n} | — |"
    h = t_quantile(0.975, n - 1) * d.std(ddof=1) / math.sqrt(n)
    m = d.mean()
    return f"| {name} | {n} | {m:+.4g} [{m - h:+.4g}, {m + h:+.4g}] |"


def relative(a, b, keys, col):
    return [100.0 * (float(b[k][col]) / float(a[k][col]) - 1.0) for k in keys]


def main(old, new):
    (a, pa), (b, pb) = tests(old), tests(new)
    keys = sorted(set(a) & set(b))
    packs = sorted(set(pa) & set(pb))
    if not keys:
        sys.exit(f"h_change.py: no penetration test of {new} has a partner in {old}")
    seeds = sorted({k[0] for k in keys})
    print(f"NEW = {new}, OLD = {old}: {len(keys)} paired tests, {len(packs)} paired packings, "
          f"seeds {seeds[0]}-{seeds[-1]} ({len(seeds)}); made by scripts/h_change.py.\n")
    print("| NEW − OLD | pairs | mean [95 % t] |")
    print("|---|---|---|")
    print(row("Φ", [pb[k] - pa[k] for k in packs]))
    for col, name in (("penetration_resistance_n", "window H (%)"),
                      ("penetration_resistance_cap_n", "cap force (%)")):
        print(row(name, relative(a, b, keys, col)))
        for beta in sorted({k[2] for k in keys}):
            print(row(f"{name}, β = {beta}", relative(a, b, [k for k in keys if k[2] == beta], col)))


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(*sys.argv[1:])
