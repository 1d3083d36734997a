#!/usr/bin/env python3
"""H against the rod's push speed over seeds, and the default speed's own error of H (issue 10
item 5), by regression over a sequence of speeds on the same packings.

Usage: scripts/push_speed.py V0=FOLDER0 V1=FOLDER1 ... [--default V] [--bands AGG.h5] [--draws N]

Each Vk=FOLDERk is an ensemble folder whose penetration tests pushed the rod at Vk m/s (the same
packings in every folder: `rootdem run --reuse`); --default names the speed whose error is
wanted (default 0.04 m/s, the root's growth rate). Three kinds of H per test:
- `window`: the rod's total force over its steady window (aggregate.h5 /penetrations);
- `cap`: the cap force over the same window (shaft friction left out);
- `band` (with --bands): the cap force averaged over the depth bands in which the roots grown
  on packings of the same protocol and β measured their θ (each growth run's
  h_band_top/bottom_depth_m in AGG.h5 /runs, e.g. results/paper-quick/aggregate.h5), read from
  each test's /rod/depth and /rod/cap_axial_force as `scenes::penetrate::band_mean` does: the H
  that normalises K_b, as the growths of such packings see it.

Model, per packing (seed, protocol, β): H(v) = H₀ + a v + b v². The error of the default speed
v₀ is ε(v₀) = H(v₀) − H₀, given
- at first order from the speeds up to 2 v₀ (a line through them: ε = a v₀), and
- by Poncelet's law of granular drag, H = H₀ + c v² (ε = c v₀²), from the speeds up to 2 v₀
  and from every speed, and
- from every speed by the quadratic (ε = a v₀ + b v₀²), with b pooled to say whether the points
  curve.
The first-order estimate bounds the error from above where H(v) is convex (as Poncelet's law).
Each packing's ε is divided by its cell's seed spread of H at v₀ (cell = protocol, β), so a bias
of δ sd in every cell shows as δ; issue 10's bar is half the standard error of a 10-seed cell,
½/√10 ≈ 0.158 sd. Printed (Markdown): the mean H per speed and cell with its 95 % Student-t
half-width, the mean paired change from v₀ at each speed (% of the cell mean), then ε pooled over the packings with its 95 % t interval and a 95 % seed bootstrap
(whole seeds resampled: a seed's four packings share nothing but their seed, yet they are
resampled together), in sd and in % of the cell mean.
"""
import math
import random
import statistics
import sys

import h5py
import numpy as np

from setting_sequence import BAR, interval, seed_bootstrap

KINDS = ("window", "cap", "band")


def text(x):
    return x.decode() if isinstance(x, bytes) else str(x)


def band_table(path):
    """{(protocol, β): [(top, bottom)]} of the growth runs' θ bands in AGG.h5 /runs."""
    bands = {}
    with h5py.File(path, "r") as f:
        r = f["runs"]
        for p, b, top, bot in zip(r["protocol"][:], r["beta"][:], r["h_band_top_depth_m"][:], r["h_band_bottom_depth_m"][:]):
            if math.isfinite(top) and math.isfinite(bot) and bot > top:
                bands.setdefault((text(p), round(float(b), 6)), []).append((float(top), float(bot)))
    return bands


def band_h(folder, run_id, bands):
    """Mean over `bands` of the test's cap force averaged over each band (NaN if none sampled)."""
    with h5py.File(f"{folder}/runs/{run_id}/penetration.h5", "r") as f:
        depth, cap = f["rod/depth"][:], f["rod/cap_axial_force"][:]
    means = []
    for top, bot in bands:
        inside = (depth >= top) & (depth <= bot)
        if inside.any():
            means.append(float(cap[inside].mean()))
    return statistics.fmean(means) if means else math.nan


def tests(folder, bands):
    """{(seed, protocol, β): {kind: H}} of the folder's done penetration tests."""
    out = {}
    with h5py.File(f"{folder}/aggregate.h5", "r") as f:
        p = f["penetrations"]
        cols = zip(p["id"][:], p["seed"][:], p["protocol"][:], p["beta"][:],
                   p["penetration_resistance_n"][:], p["penetration_resistance_cap_n"][:])
        for rid, seed, prot, beta, h_win, h_cap in cols:
            key = (int(seed), text(prot), round(float(beta), 6))
            h = {"window": float(h_win), "cap": float(h_cap)}
            if bands is not None:
                h["band"] = band_h(folder, text(rid), bands.get(key[1:], []))
            out[key] = h
    return out


def polyfit(vs, hs, degree):
    """Least-squares coefficients [H₀, a, (b)] of H = H₀ + a v (+ b v²)."""
    m = np.vander(np.asarray(vs), degree + 1, increasing=True)
    return np.linalg.lstsq(m, np.asarray(hs), rcond=None)[0]


def speed_table(data, speeds, kind):
    cells = sorted({k[1:] for v in speeds for k in data[v]})
    print(f"\n**{kind} H (N) by push speed**, mean ± 95 % t half-width over the packings\n")
    print("| β | protocol | " + " | ".join(f"{v:g} m/s" for v in speeds) + " |")
    print("|---|---|" + "---|" * len(speeds))
    for prot, beta in sorted(cells, key=lambda c: (c[1], c[0])):
        row = []
        for v in speeds:
            hs = [h[kind] for k, h in data[v].items() if k[1:] == (prot, beta) and math.isfinite(h[kind])]
            if len(hs) >= 2:
                m, hw = interval(hs)
                row.append(f"{m:.4f} ± {hw:.4f} ({len(hs)})")
            else:
                row.append("–")
        print(f"| {beta:g} | {prot} | " + " | ".join(row) + " |")


def paired_changes(data, speeds, v0, kind):
    """Mean paired change of H from v₀ at each other speed, % of the cell mean at v₀."""
    print(f"\n**{kind} H: paired change from {v0:g} m/s**, % of the cell's mean H at {v0:g} m/s, "
          "mean over the packings ± 95 % t half-width\n")
    print("| speed (m/s) | packings | ΔH (%) |")
    print("|---|---|---|")
    cells = {}
    for k, h in data[v0].items():
        cells.setdefault(k[1:], []).append(h[kind])
    mean = {c: statistics.fmean(h) for c, h in cells.items()}
    for v in speeds:
        if v == v0:
            continue
        d = [100 * (data[v][k][kind] - h[kind]) / mean[k[1:]] for k, h in data[v0].items()
             if k in data[v] and math.isfinite(h[kind]) and math.isfinite(data[v][k][kind])]
        if len(d) >= 3:
            m, hw = interval(d)
            print(f"| {v:g} | {len(d)} | {m:+.1f} ± {hw:.1f} |")


def errors(data, speeds, v0, kind, draws):
    """Rows of the error table for one kind of H."""
    common = set.intersection(*(set(data[v]) for v in speeds))
    cells = {}
    for k in common:
        cells.setdefault(k[1:], []).append(data[v0][k][kind])
    sd = {c: statistics.stdev(h) for c, h in cells.items() if len(h) >= 2}
    mean = {c: statistics.fmean(h) for c, h in cells.items()}
    low = [v for v in speeds if v <= 2 * v0 * (1 + 1e-9)]
    rows = []
    models = (("first order, v ≤ 2 v₀", low, 1), ("Poncelet H₀ + c v², v ≤ 2 v₀", low, "v2"),
              ("Poncelet H₀ + c v², all speeds", speeds, "v2"), ("quadratic, all speeds", speeds, 2))
    for label, use, degree in models:
        if len(use) < (2 if degree == "v2" else degree + 1):
            continue
        eps_sd, eps_pc, curv, per_seed = [], [], [], {}
        for k in sorted(common):
            hs = [data[v][k][kind] for v in use]
            if not all(math.isfinite(h) for h in hs) or sd.get(k[1:], 0) <= 0:
                continue
            if degree == "v2":
                # H against v²: a line whose slope is c.
                e = polyfit([v * v for v in use], hs, 1)[1] * v0 * v0
            else:
                c = polyfit(use, hs, degree)
                e = c[1] * v0 + (c[2] * v0 * v0 if degree == 2 else 0.0)
            eps_sd.append(e / sd[k[1:]])
            eps_pc.append(100 * e / mean[k[1:]])
            per_seed.setdefault(k[0], []).append(e / sd[k[1:]])
            if degree == 2:
                curv.append(c[2] * v0 * v0 / sd[k[1:]])
        if len(eps_sd) < 3:
            continue
        m, hw = interval(eps_sd)
        mp, hwp = interval(eps_pc)
        lo, hi = seed_bootstrap(per_seed, draws, random.Random(1))
        within = abs(m) + hw <= BAR
        q = ""
        if curv:
            qm, qhw = interval(curv)
            q = f"{qm:+.3f} [{qm - qhw:+.3f}, {qm + qhw:+.3f}]"
        rows.append((label, ", ".join(f"{v:g}" for v in use), len(eps_sd), len(per_seed),
                     f"{m:+.3f} [{m - hw:+.3f}, {m + hw:+.3f}]", f"[{lo:+.3f}, {hi:+.3f}]",
                     f"{mp:+.1f} ± {hwp:.1f}", "yes" if within else "no", q or "–"))
    return rows


def main(argv):
    args, v0, bands_path, draws = [], 0.04, None, 4000
    it = iter(argv[1:])
    for a in it:
        if a == "--default":
            v0 = float(next(it))
        elif a == "--bands":
            bands_path = next(it)
        elif a == "--draws":
            draws = int(next(it))
        else:
            args.append(a)
    if len(args) < 3:
        sys.exit("usage: push_speed.py V0=FOLDER0 V1=FOLDER1 V2=FOLDER2 ... [--default V] [--bands AGG.h5] [--draws N]")
    bands = band_table(bands_path) if bands_path else None
    data = {}
    for a in args:
        v, _, folder = a.partition("=")
        data[float(v)] = tests(folder, bands)
    speeds = sorted(data)
    if v0 not in data:
        sys.exit(f"push_speed.py: no folder at the default speed {v0:g} m/s")
    kinds = [k for k in KINDS if k != "band" or bands is not None]
    print(f"**Push speed of H**: speeds {', '.join(f'{v:g}' for v in speeds)} m/s, default v₀ = {v0:g} m/s"
          + (f", θ bands from {bands_path}" if bands else ""))
    for kind in kinds:
        speed_table(data, speeds, kind)
    for kind in kinds:
        paired_changes(data, speeds, v0, kind)
    print("\n**Error of the default speed, ε(v₀) = H(v₀) − H(0)**, per packing in its cell's seed spread of H"
          f" at v₀ (bar ± {BAR:.3f} sd = ½ SE of a 10-seed cell)\n")
    print("| H | model | speeds (m/s) | packings | seeds | ε (sd) [95 % t] | [95 % seed bootstrap] | ε (% of H) | within the bar? | curvature b v₀² (sd) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for kind in kinds:
        for r in errors(data, speeds, v0, kind, draws):
            print(f"| {kind} | " + " | ".join(str(x) for x in r) + " |")


if __name__ == "__main__":
    main(sys.argv)
