#!/usr/bin/env python3
"""The comparison table of results/README.md from an ensemble's aggregate.h5.

Usage: scripts/paper_comparison.py DIR [LABEL]

Reads DIR/aggregate.h5 (the /headline_* tables: seed-bootstrap 95 % intervals; /curves: the
fit's Student-t interval; /discretisation: the work-precision error when the folder has a
study.h5) and prints one markdown table: each quantity the paper reports, our value with both
intervals, the discretisation error (or "not measured"), and the paper's value. Nothing here
computes a statistic: every number is read from the file the program wrote.
"""
import math
import sys

import h5py

PAPER_GAMMA = {0.86: "≈ 0.16", 1.54: "≈ 0.21"}


def col(g, name):
    d = g[name]
    return d.asstr()[:] if d.dtype.kind == "O" else d[:]


def fmt(x, sign=""):
    """x to 3 decimals, or in e-notation outside [1e-2, 1e3); `sign="+"` prints the sign."""
    if not math.isfinite(x):
        return "—"
    return f"{x:{sign}.3f}" if 1e-2 <= abs(x) < 1e3 else f"{x:{sign}.2e}"


def est(g, name, i):
    v, lo, hi = col(g, name)[i], col(g, name + "_lo")[i], col(g, name + "_hi")[i]
    und = int(col(g, name + "_undefined_draws")[i])
    extra = f" ({und} draws undefined)" if und else ""
    return f"{fmt(v)} [{fmt(lo)}, {fmt(hi)}]{extra}"


def main():
    d = sys.argv[1]
    label = sys.argv[2] if len(sys.argv) > 2 else d
    f = h5py.File(f"{d}/aggregate.h5", "r")
    hc, cu = f["headline_curves"], f["curves"]
    disc = f["discretisation"].attrs
    s_disc = disc.get("s_discretisation_error_rad", float("nan"))
    disc_text = (
        f"|ΔS| = {fmt(s_disc)} rad at the default settings (study)"
        if math.isfinite(s_disc)
        else "not measured in this folder (no study.h5); see BENCHMARKS.md settings studies"
    )
    seeds = int(hc.attrs["seeds"])
    print(f"**{label}** ({seeds} seeds; intervals 95 %: seed bootstrap / fit Student-t)\n")
    print("| quantity | β | curve | this work | fit t-interval | paper |")
    print("|---|---|---|---|---|---|")
    betas, curves = col(hc, "beta"), col(hc, "curve")
    cbeta, cprot = col(cu, "beta"), col(cu, "protocol")
    # γ below each curve's break, then (files from before the fixed-range fit lack it) over
    # the fixed range K_b ≤ H⟨d⟩, each with the fit's Student-t interval from /curves
    fits = [("gamma", "γ")]
    if "gamma_below_h_d" in hc:
        fits.append(("gamma_below_h_d", "γ for K_b ≤ H⟨d⟩ (fixed range)"))
    for name, quantity in fits:
        for i, (b, c) in enumerate(zip(betas, curves)):
            j = [k for k in range(len(cbeta)) if cbeta[k] == b and cprot[k] == c][0]
            t = f"[{fmt(col(cu, name + '_lo')[j])}, {fmt(col(cu, name + '_hi')[j])}]"
            paper = "≈ 0.13 (β = 1.54)" if c == "collapsed" else PAPER_GAMMA.get(round(b, 2), "—")
            print(f"| {quantity} | {b} | {c} | {est(hc, name, i)} | {t} | {paper} |")
    for i, (b, c) in enumerate(zip(betas, curves)):
        print(f"| K_b*/(H⟨d⟩) | {b} | {c} | {est(hc, 'kb_star_over_h_d', i)} | | ≈ 1 |")
    s_straight = hc.attrs["s_straight_rad"]
    for i, (b, c) in enumerate(zip(betas, curves)):
        print(
            f"| straight above K_b/(H⟨d⟩) (S < {s_straight} rad) | {b} | {c} | "
            f"{est(hc, 'straight_over_h_d', i)} | | straight for K_b > K_b* |"
        )
    pt = f["headline_phi_trend"]
    kb = col(pt, "kb_n_m")
    for i in range(len(kb)):
        if math.isfinite(kb[i]):
            continue
        print(
            f"| S(Φ={col(pt, 'phi_dense')[i]:.3f}) − S(Φ={col(pt, 'phi_loose')[i]:.3f}), "
            f"mean over K_b (rad) | {col(pt, 'beta')[i]} | | {est(pt, 'delta_s_rad', i)} | | > 0 (S larger in denser soil) |"
        )
    if "headline_beta_contrast" in f and len(f["headline_beta_contrast"]["beta_low"]) > 0:
        bc = f["headline_beta_contrast"]
        lo, hi = col(bc, "beta_low")[0], col(bc, "beta_high")[0]
        print(f"| γ(β={hi}) − γ(β={lo}), collapsed, below each break | | | {est(bc, 'gamma_delta', 0)} | | +0.05 (0.21 − 0.16) |")
        print(f"| γ(β={hi}) − γ(β={lo}), collapsed, K_b ≤ H⟨d⟩ | | | {est(bc, 'gamma_below_h_d_delta', 0)} | | +0.05 (0.21 − 0.16) |")
    hcol = f["headline_collapse"]
    for i, b in enumerate(col(hcol, "beta")):
        print(
            f"| collapse ratio (K_b/(H⟨d⟩) vs K_b; < 1 = collapses) | {b} | | "
            f"{est(hcol, 'ratio', i)} | | curves collapse |"
        )
    print(f"\nDiscretisation error of S: {disc_text}.")


if __name__ == "__main__":
    main()
