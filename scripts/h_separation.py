#!/usr/bin/env python3
"""The protocols' penetration resistance H over the seeds of one or more aggregate.h5 files.

    scripts/h_separation.py [--kb FROM TO] AGG.h5 [AGG.h5 ...] > h.md

Merges the files' /packings and /penetrations (the runs of one job split over several output
folders, e.g. seeds 1-8 in one and 9-14 in another) and prints, as Markdown, what report.md
prints for one folder (src/aggregate/report.rs, h_section and protocol_separation):

* per β and protocol: Φ, the window H (total rod force over the steady window), the cap force
  over the same window, the force-depth slope, each as mean ± 95 % Student-t half-width over the
  packings (seeds);
* per β and pair of protocols: the mean over seeds of the difference A − B of the two tests on
  the same seed (a seed draws the same grains for every protocol, so the draw's share of H
  cancels), with its 95 % t-interval; "separated" when it excludes 0.

* with `--kb FROM TO` (a job's K_b range, N m): per β and protocol, the cap force's H⟨d⟩ over the
  tests (mean, smallest, largest) and the span of K_b/(H⟨d⟩) that range covers, with the cell's
  mean H⟨d⟩ (FROM / mean … TO / mean: the x a cell of the collapse gets) and for every test
  (FROM / smallest … TO / largest: the span each test's own H⟨d⟩ covers): how issue 10 item 7
  derives a job's K_b range from measured H (the cap force over the steady window stands in for
  the band H that normalises K_b, which needs the roots' θ bands).

A run that appears in two files must be identical in both (same id, bit-for-bit the same
values): the script stops otherwise, so a merge never mixes two programs' physics silently.
"""
import math
import sys

import h5py
import numpy as np

LEVEL = 0.95


def t_quantile(p, dof):
    """Student-t quantile by bisection on the CDF (Simpson integration of the density)."""
    c = math.exp(math.lgamma((dof + 1) / 2) - math.lgamma(dof / 2)) / math.sqrt(dof * math.pi)

    def cdf(x):
        t = np.linspace(0.0, x, 20001)
        f = c * (1 + t * t / dof) ** (-(dof + 1) / 2)
        h = x / 20000
        return 0.5 + h / 3 * (f[0] + f[-1] + 4 * f[1:-1:2].sum() + 2 * f[2:-1:2].sum())

    lo, hi = 0.0, 1000.0
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if cdf(mid) < p else (lo, mid)
    return 0.5 * (lo + hi)


def mean_half(values):
    v = np.asarray([x for x in values if np.isfinite(x)], dtype=float)
    if len(v) < 2:
        return (v.mean() if len(v) else math.nan), math.nan, len(v)
    se = v.std(ddof=1) / math.sqrt(len(v))
    return v.mean(), t_quantile(0.5 * (1 + LEVEL), len(v) - 1) * se, len(v)


def table(f, name):
    g = f[name]
    out = {}
    for k, d in g.items():
        out[k] = d.asstr()[()] if h5py.check_string_dtype(d.dtype) else d[()]
    n = len(out["id"])
    return [{k: v[i] for k, v in out.items()} for i in range(n)]


def merged(paths, name):
    rows = {}
    for p in paths:
        with h5py.File(p, "r") as f:
            for r in table(f, name):
                old = rows.get(r["id"])
                if old is not None and not same_run(old, r):
                    sys.exit(f"{p}: /{name} run {r['id']} differs from the same run in an earlier file")
                rows[r["id"]] = r
    return list(rows.values())


def same_run(a, b):
    # Wall times differ between two computations of the same run; nothing else may.
    keys = [k for k in a if k != "wall_time_s"]
    return all(
        (a[k] == b[k]) or (isinstance(a[k], float) and math.isnan(a[k]) and math.isnan(b[k]))
        for k in keys
    )


def fmt(x):
    if not np.isfinite(x):
        return "—"
    return f"{x:.4g}"


def interval(m, h):
    return f"{fmt(m)} [{fmt(m - h)}, {fmt(m + h)}]"


def separated(m, h):
    if not np.isfinite(h):
        return "—"
    return "yes" if abs(m) > h else "no"


def coverage(pens, betas, protocols, kb):
    """K_b/(H⟨d⟩) spanned by the range `kb` for every test, H the cap force over the window."""
    lo, hi = kb
    print(f"\n| β | protocol | tests | cap H⟨d⟩ (N m): mean | smallest | largest | "
          f"K_b/(H⟨d⟩) of K_b = {fmt(lo)} … {fmt(hi)} N m, mean H⟨d⟩ | the same, every test |")
    print("|---|---|---|---|---|---|---|---|")
    for b in betas:
        for p in protocols:
            hd = [float(r["penetration_resistance_cap_n"]) * float(r["mean_diameter_m"])
                  for r in pens if r["beta"] == b and r["protocol"] == p]
            hd = [x for x in hd if np.isfinite(x) and x > 0]
            if not hd:
                continue
            m = float(np.mean(hd))
            print(f"| {b} | {p} | {len(hd)} | {fmt(m)} | {fmt(min(hd))} | {fmt(max(hd))} | "
                  f"{fmt(lo / m)} … {fmt(hi / m)} | {fmt(lo / min(hd))} … {fmt(hi / max(hd))} |")


def main(paths, kb=None):
    packs = merged(paths, "packings")
    pens = merged(paths, "penetrations")
    protocols = []
    for r in packs + pens:
        if r["protocol"] not in protocols:
            protocols.append(r["protocol"])
    betas = sorted({float(r["beta"]) for r in pens})
    seeds = sorted({int(r["seed"]) for r in pens})
    phi = {(int(r["seed"]), r["protocol"]): float(r["packing_fraction"]) for r in packs}
    print(f"Files: {', '.join(paths)}; seeds {seeds[0]}-{seeds[-1]} ({len(seeds)}); "
          f"{len(packs)} packings, {len(pens)} penetration tests. ± = 95 % Student-t half-width over the "
          "packings; made by scripts/h_separation.py.\n")
    print("| β | protocol | tests | Φ | H window (N) | H cap (N) | force-depth slope (N/m) |")
    print("|---|---|---|---|---|---|---|")
    for b in betas:
        for p in protocols:
            rs = [r for r in pens if r["beta"] == b and r["protocol"] == p]
            if not rs:
                continue
            cells = [mean_half([phi.get((int(r["seed"]), p), math.nan) for r in rs])]
            for k in ("penetration_resistance_n", "penetration_resistance_cap_n",
                      "force_depth_slope_n_per_m"):
                cells.append(mean_half([float(r[k]) for r in rs]))
            shown = " | ".join(f"{fmt(m)} ± {fmt(h)}" for m, h, _ in cells)
            print(f"| {b} | {p} | {len(rs)} | {shown} |")
    print("\n| β | A − B | seeds | ΔH window (N) [95 %] | separated | Δ cap force (N) [95 %] | separated |")
    print("|---|---|---|---|---|---|---|")
    for b in betas:
        for i, pa in enumerate(protocols):
            for pb in protocols[i + 1:]:
                def of(p, s, k):
                    for r in pens:
                        if r["beta"] == b and r["protocol"] == p and int(r["seed"]) == s:
                            return float(r[k])
                    return math.nan

                def diffs(k):
                    return [of(pa, s, k) - of(pb, s, k) for s in seeds]

                mh, hh, n = mean_half(diffs("penetration_resistance_n"))
                mc, hc, _ = mean_half(diffs("penetration_resistance_cap_n"))
                if n == 0:
                    continue
                print(f"| {b} | {pa} − {pb} | {n} | {interval(mh, hh)} | {separated(mh, hh)} | "
                      f"{interval(mc, hc)} | {separated(mc, hc)} |")
    if kb is not None:
        coverage(pens, betas, protocols, kb)


def parse(argv):
    """(paths, kb range or None); a bad --kb stops with a one-line error."""
    kb = None
    if argv[:1] == ["--kb"]:
        try:
            kb = (float(argv[1]), float(argv[2]))
        except (IndexError, ValueError):
            sys.exit("h_separation.py: --kb needs two numbers, FROM TO (N m)")
        if not (0 < kb[0] < kb[1] and math.isfinite(kb[1])):
            sys.exit(f"h_separation.py: --kb {argv[1]} {argv[2]}: need 0 < FROM < TO")
        argv = argv[3:]
    if not argv:
        sys.exit(__doc__)
    return argv, kb


if __name__ == "__main__":
    main(*parse(sys.argv[1:]))
