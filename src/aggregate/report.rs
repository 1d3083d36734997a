//! DIR/report.md: plan, what ran, fitted γ and K_b* next to the paper's values, run times,
//! figures.

use super::*;
use std::fmt::Write as _;

fn paper_gamma(beta: f64, protocol: &str) -> &'static str {
    if protocol == COLLAPSED {
        "≈ 0.13 (β = 1.54, collapsed)"
    } else if (beta - 0.86).abs() < 1e-9 {
        "≈ 0.16"
    } else if (beta - 1.54).abs() < 1e-9 {
        "≈ 0.21"
    } else {
        "—"
    }
}

fn g(x: f64) -> String {
    if !x.is_finite() {
        "—".into()
    } else if x == 0.0 || (1e-2..1e3).contains(&x.abs()) {
        format!("{x:.3}")
    } else {
        format!("{x:.3e}")
    }
}

pub fn report_text(c: &Collected, s: &Summary, figs: &[String]) -> String {
    let mut r = String::from("# rootdem ensemble report\n\n");
    let _ = writeln!(
        r,
        "## Plan\n\n{} runs planned: seeds {:?}, protocols {:?}, β {:?}, K_b {:?} N m/rad \
         (one packing per seed × protocol, one penetration test per packing × β, one growth per \
         packing × β × K_b).\n",
        c.planned,
        c.seeds,
        c.protocols,
        c.betas,
        c.kbs.iter().map(|k| g(*k)).collect::<Vec<_>>()
    );
    let _ = writeln!(
        r,
        "## What ran\n\n{} packings, {} penetration tests, {} growth runs usable; {} missing.\n",
        c.packings.len(),
        c.penetrations.len(),
        c.growth.len(),
        c.missing.len()
    );
    if !c.missing.is_empty() {
        r.push_str("| missing run | kind | status | reason |\n|---|---|---|---|\n");
        for m in &c.missing {
            let _ = writeln!(r, "| {} | {} | {} | {} |", m.id, m.kind, m.status, m.reason);
        }
        r.push('\n');
    }
    let emerged = c.growth.iter().filter(|g| g.emerged).count();
    let _ = writeln!(
        r,
        "{emerged} of {} growth runs emerged from the soil surface; their θ come from the in-soil \
         part of the root (cut where it first crosses the surface).\n",
        c.growth.len()
    );
    r.push_str("## Fits (confidence level 95 %)\n\n");
    r.push_str(
        "γ from a least-squares fit of ln S against ln K_b over the points below the break \
         (Student-t interval; few points give wide intervals); K_b* = break of a continuous \
         two-regime fit in log-log (profile interval), compared with H⟨d⟩. The collapsed curve \
         pools all protocols of a β against K_b/(H⟨d⟩), so its K_b* is already in units of \
         H⟨d⟩.\n\n",
    );
    r.push_str("| β | curve | points | γ [95 % CI] | paper γ | γ fit range | K_b* [95 % CI] | H⟨d⟩ (N m) | K_b*/(H⟨d⟩) (paper ≈ 1) |\n|---|---|---|---|---|---|---|---|---|\n");
    for k in &s.curves {
        let gm = k
            .gamma_fit
            .map(|f| {
                let (lo, hi) = f.gamma_ci(LEVEL);
                format!("{} [{}, {}]", g(f.gamma), g(lo), g(hi))
            })
            .unwrap_or("— (fewer than 2 points)".into());
        let ks = k
            .two_regime
            .map(|t| {
                format!(
                    "{} [{}, {}]",
                    g(t.x_break),
                    g(t.x_break_lo),
                    g(t.x_break_hi)
                )
            })
            .unwrap_or("— (needs ≥ 5 points, ≥ 4 distinct K_b)".into());
        let ratio = k
            .two_regime
            .map(|t| g(t.x_break / k.h_d))
            .unwrap_or("—".into());
        let _ = writeln!(
            r,
            "| {} | {} | {} | {} | {} | {} ({} pts) | {} | {} | {} |",
            k.beta,
            k.protocol,
            k.x.len(),
            gm,
            paper_gamma(k.beta, &k.protocol),
            k.gamma_regime,
            k.gamma_points,
            ks,
            g(k.h_d),
            ratio
        );
    }
    r.push_str("\nCollapse measure (mean squared ln-distance between the protocols' S curves; 0 = perfect):\n\n| β | curves | S vs K_b/(H⟨d⟩) | S vs K_b |\n|---|---|---|---|\n");
    for k in &s.collapses {
        let _ = writeln!(
            r,
            "| {} | {} | {} | {} |",
            k.beta,
            k.curves,
            g(k.normalized),
            g(k.raw)
        );
    }
    r.push_str("\n## Cells\n\n| β | protocol | K_b (N m/rad) | seeds | emerged | θ count | S (rad) [95 % bootstrap] | H⟨d⟩ (N m) | K_b/(H⟨d⟩) |\n|---|---|---|---|---|---|---|---|---|\n");
    for k in &s.cells {
        let _ = writeln!(
            r,
            "| {} | {} | {} | {}/{} | {} | {} | {} [{}, {}] | {} | {} |",
            k.beta,
            k.protocol,
            g(k.kb_n_m),
            k.runs.len(),
            k.seeds_planned,
            k.emerged,
            k.theta_count,
            g(k.s_rad),
            g(k.s_lo_rad),
            g(k.s_hi_rad),
            g(k.h_d_n_m),
            g(k.kb_over_h_d)
        );
    }
    let tot = |v: Vec<f64>| (v.len(), v.iter().filter(|x| x.is_finite()).sum::<f64>());
    let (np, tp) = tot(c.packings.iter().map(|p| p.wall_time_s).collect());
    let (nq, tq) = tot(c.penetrations.iter().map(|p| p.wall_time_s).collect());
    let (ng, tg) = tot(c.growth.iter().map(|p| p.wall_time_s).collect());
    let _ = writeln!(
        r,
        "\n## Run times (wall clock, from the manifests)\n\n| kind | runs | total (s) | mean (s) |\n|---|---|---|---|\n| packing | {np} | {tp:.1} | {:.1} |\n| penetration | {nq} | {tq:.1} | {:.1} |\n| growth | {ng} | {tg:.1} | {:.1} |\n| all | {} | {:.1} | |\n",
        tp / np.max(1) as f64,
        tq / nq.max(1) as f64,
        tg / ng.max(1) as f64,
        np + nq + ng,
        tp + tq + tg
    );
    r.push_str("## Figures\n\n");
    for f in figs {
        let _ = writeln!(r, "![{f}](figures/{f}.png)  ([SVG](figures/{f}.svg))\n");
    }
    r.push_str("Data: aggregate.h5 (layout in the program's data_schema.md); each growth run has a ParaView sidecar runs/<id>/growth.xmf.\n");
    r
}

pub fn write_report(dir: &Path, c: &Collected, s: &Summary, figs: &[String]) -> Result<()> {
    crate::ensemble::manifest::write_text_atomically(
        &dir.join("report.md"),
        &report_text(c, s, figs),
    )
}
