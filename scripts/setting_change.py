#!/usr/bin/env python3
"""What one changed setting does to an ensemble's results, from two folders' summary.csv and
aggregate.h5 alone, for aggregates written before session 11 (no /theta_phases) whose run files
are gone. Newer aggregate.h5 files: `rootdem compare REF/aggregate.h5 NEW/aggregate.h5
[--headline]` gives the exact paired statistics, including the paired bootstrap this script
can only bound.

Usage: scripts/setting_change.py REF NEW

REF may be several folders joined by "+" (REF1+REF2: a reference run in pieces, say two sets of
K_b; an argument naming an existing folder is taken whole, "+" in its path or not); their growth
rows are pooled, and the headline part is left out.

REF and NEW are aggregated folders of the same job but for one setting (say `[growth]
dt_safety`), on the same seeds (NEW may have fewer). Prints markdown:

1. Runs paired on (seed, protocol, β, K_b to a relative 1e-9): the mean paired change of S
   pooled over all pairs with its 95 % Student-t interval, and the same with each pair divided
   by its cell's seed spread of S in REF (a bias of δ sd in every cell shows as δ), judged
   against half the standard error of a 10-seed cell, ½/√10 sd, as issue 10 asks: "resolved
   below the bar" when the whole interval lies inside ± that bound. The same statistics as
   `rootdem compare` (its S and S_std rows). Then the same standardized change by subset: each
   β, each third of the K_b values (soft, middle, stiff) within each β, each protocol, judged
   against ½ SE and against the statistical error of a 10-seed cell itself, 1/√10 sd (issue 11
   item 3's criterion).
2. Every headline number of NEW beside REF with NEW − REF and a conservative 95 % interval: the
   two folders' seed-bootstrap intervals combined in quadrature, side by side (lower end of
   NEW with upper end of REF and the other way round). The two folders share their packings, so
   their errors are positively correlated and the true interval is narrower: this bounds the
   change, it does not resolve a small one.
"""
import csv
import math
import os
import statistics
import sys

import h5py

from paper_comparison import col, fmt

Z975 = statistics.NormalDist().inv_cdf(0.975)


def t975(dof):
    """Student-t 97.5 % quantile (Cornish-Fisher to 1/ν², within 1e-3 of the table for ν ≥ 5)."""
    z = Z975
    return z + (z**3 + z) / (4 * dof) + (5 * z**5 + 16 * z**3 + 3 * z) / (96 * dof**2)


def pieces(arg):
    """The folders an argument names: itself if it is one, else its parts between "+"."""
    return [arg] if os.path.isdir(arg) else arg.split("+")


def growth_rows(arg):
    """{(seed, protocol, β): [(K_b, S)]} of the done growths of the folders `arg` names."""
    rows = {}
    for folder in pieces(arg):
        for key, runs in folder_rows(folder).items():
            rows.setdefault(key, []).extend(runs)
    return rows


def folder_rows(folder):
    rows = {}
    with open(f"{folder}/summary.csv") as f:
        for r in csv.DictReader(f):
            if r["kind"] != "growth" or r["status"] not in ("done", "taken_over"):
                continue
            # The bulk S the report uses (since session 25); older files have only the file's.
            s = float(r.get("shape_parameter_bulk_rad") or r["shape_parameter_rad"])
            if math.isfinite(s):
                key = (int(r["seed"]), r["protocol"], float(r["beta"]))
                rows.setdefault(key, []).append((float(r["kb_n_m"]), s))
    return rows


def pairs(ref, new):
    """[(cell, s_ref, s_new)] with cell = (β, protocol, K_b of REF)."""
    out = []
    for key, runs in ref.items():
        for kb, s in runs:
            match = [t for k, t in new.get(key, []) if abs(k - kb) <= 1e-9 * max(k, kb)]
            if match:
                out.append(((key[2], key[1], kb), s, match[0]))
    return out


def mean_interval(d):
    n = len(d)
    m = statistics.fmean(d)
    hw = t975(n - 1) * statistics.stdev(d) / math.sqrt(n) if n > 2 else float("nan")
    return m, hw


def standardized(p, keep=lambda cell: True):
    """Each pair's change divided by its cell's seed spread of S in REF, for the cells `keep`
    accepts (cells of fewer than 2 pairs or no spread are left out)."""
    cells = {}
    for c, a, b in p:
        if keep(c):
            cells.setdefault(c, []).append((a, b))
    std = []
    for v in cells.values():
        if len(v) >= 2:
            sd = statistics.stdev([a for a, _ in v])
            if sd > 0:
                std.extend((b - a) / sd for a, b in v)
    return std


def s_table(p):
    diffs = [b - a for _, a, b in p]
    m, hw = mean_interval(diffs)
    cells = {c for c, _, _ in p}
    std = standardized(p)
    ms, hws = mean_interval(std)
    bar = 0.5 / math.sqrt(10)
    verdict = (
        "resolved below the bar"
        if abs(ms) + hws <= bar
        else ("a bias above the bar" if abs(ms) - hws > bar else "not resolved at the bar")
    )
    print(f"| pairs | cells | ΔS pooled (rad) | ΔS in cell seed spreads (sd) | bar ½/√10 sd | verdict |")
    print("|---|---|---|---|---|---|")
    print(
        f"| {len(diffs)} | {len(cells)} | {m:+.4f} ± {hw:.4f} | {ms:+.3f} ± {hws:.3f} "
        f"({len(std)} pairs) | ± {bar:.3f} | {verdict} |"
    )


def within(m, hw, bar):
    """"yes": the whole interval inside ± bar; "estimate only": the estimate alone; else "no"."""
    return "yes" if abs(m) + hw <= bar else ("estimate only" if abs(m) <= bar else "no")


def subsets(p):
    """(name, cell filter) for each β, each third of its K_b values, each protocol."""
    out = []
    for beta in sorted({c[0] for c, _, _ in p}):
        out.append((f"β = {beta:g}", lambda c, b=beta: c[0] == b))
        kbs = sorted({c[2] for c, _, _ in p if c[0] == beta})
        thirds = [kbs[i * len(kbs) // 3 : (i + 1) * len(kbs) // 3] for i in range(3)]
        for name, ks in zip(["soft", "middle", "stiff"], thirds):
            if ks:
                label = f"β = {beta:g}, {name} K_b {ks[0]:.3g} … {ks[-1]:.3g} N m"
                out.append((label, lambda c, b=beta, ks=set(ks): c[0] == b and c[2] in ks))
    for protocol in sorted({c[1] for c, _, _ in p}):
        out.append((protocol, lambda c, q=protocol: c[1] == q))
    return out


def subset_table(p):
    half, one = 0.5 / math.sqrt(10), 1 / math.sqrt(10)
    print(f"| pairs of | pairs | ΔS (sd) [95 %] | within ½ SE (± {half:.3f}) | within 1 SE (± {one:.3f}) |")
    print("|---|---|---|---|---|")
    for name, keep in [("all", lambda c: True)] + subsets(p):
        std = standardized(p, keep)
        if len(std) < 3:
            continue
        m, hw = mean_interval(std)
        print(
            f"| {name} | {len(std)} | {m:+.3f} [{m - hw:+.3f}, {m + hw:+.3f}] | "
            f"{within(m, hw, half)} | {within(m, hw, one)} |"
        )


def headline_rows(folder):
    """{(table, quantity, β, curve): (value, lo, hi)} of a folder's headline tables."""
    f = h5py.File(f"{folder}/aggregate.h5", "r")
    out = {}
    hc = f["headline_curves"]
    for q in ["gamma", "gamma_below_h_d", "kb_star_over_h_d", "straight_over_h_d"]:
        if q not in hc:
            continue
        for i, (b, c) in enumerate(zip(col(hc, "beta"), col(hc, "curve"))):
            out[(q, round(float(b), 4), c)] = tuple(col(hc, q + s)[i] for s in ["", "_lo", "_hi"])
    if "headline_beta_contrast" in f:
        bc = f["headline_beta_contrast"]
        for i, (lo_b, hi_b) in enumerate(zip(col(bc, "beta_low"), col(bc, "beta_high"))):
            for q in ["gamma_delta", "gamma_below_h_d_delta"]:
                name = f"{q}: γ(β={float(hi_b):g}) − γ(β={float(lo_b):g}), collapsed"
                out[(name, "", "")] = tuple(col(bc, q + s)[i] for s in ["", "_lo", "_hi"])
    pt = f["headline_phi_trend"]
    for i, (b, kb) in enumerate(zip(col(pt, "beta"), col(pt, "kb_n_m"))):
        if not math.isfinite(kb):
            v = tuple(col(pt, "delta_s_rad" + s)[i] for s in ["", "_lo", "_hi"])
            out[("S(dense) − S(loose), mean over K_b", round(float(b), 4), "")] = v
    hcol = f["headline_collapse"]
    for i, b in enumerate(col(hcol, "beta")):
        v = tuple(col(hcol, "ratio" + s)[i] for s in ["", "_lo", "_hi"])
        out[("collapse ratio", round(float(b), 4), "")] = v
    return out


def headline_table(ref, new):
    a, b = headline_rows(ref), headline_rows(new)
    print("| quantity | β | curve | REF | NEW | NEW − REF | conservative 95 % |")
    print("|---|---|---|---|---|---|---|")
    for k, (va, la, ha) in a.items():
        if k not in b:
            continue
        vb, lb, hb = b[k]
        d = vb - va
        lo = d - math.hypot(vb - lb, ha - va)
        hi = d + math.hypot(hb - vb, va - la)
        print(
            f"| {k[0]} | {k[1]} | {k[2]} | {va:.3f} | {vb:.3f} | {fmt(d, '+')} | [{fmt(lo, '+')}, {fmt(hi, '+')}] |"
        )


def main():
    ref, new = sys.argv[1], sys.argv[2]
    print(f"**{new} against {ref}**\n")
    p = pairs(growth_rows(ref), growth_rows(new))
    s_table(p)
    print()
    subset_table(p)
    print()
    if len(pieces(ref)) > 1 or len(pieces(new)) > 1:
        print("(a reference in pieces: headline numbers left out)")
        return
    missing = [d for d in (ref, new) if not os.path.exists(f"{d}/aggregate.h5")]
    if missing:
        print(f"(no aggregate.h5 in {', '.join(missing)}: headline numbers left out)")
    else:
        headline_table(ref, new)


if __name__ == "__main__":
    main()
