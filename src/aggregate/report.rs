//! DIR/report.md: plan, what ran, fitted γ and K_b* next to the paper's values, run times,
//! figures.

use super::headline::{Estimate, Headline, S_STRAIGHT_RAD};
use super::study::{
    Discretisation, HGroup, HOW_TO_GET, STUDY_FILE, dominant, h_groups, t_half_width,
};
use super::*;
use std::fmt::Write as _;

fn median(mut v: Vec<f64>) -> f64 {
    v.retain(|x| x.is_finite());
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    crate::analysis::stats::quantile_sorted(&v, 0.5)
}

/// "which dominates" sentence for one quantity.
fn dominance_sentence(name: &str, disc: f64, half: &[f64], unit: &str) -> String {
    let n = half.iter().filter(|h| h.is_finite()).count();
    if !disc.is_finite() {
        return format!("{name}: the study has no discretisation error for it.");
    }
    if n == 0 {
        return format!(
            "{name}: no statistical interval to compare with (no cell or group with 2 or more seeds)."
        );
    }
    let larger = half.iter().filter(|h| h.is_finite() && disc > **h).count();
    let m = median(half.to_vec());
    let which = if 2 * larger > n {
        "the discretisation error dominates"
    } else {
        "the statistical error (over seeds) dominates"
    };
    format!(
        "{name}: the discretisation error at the default settings ({} {unit}) exceeds the half-width of the 95 % statistical interval over seeds in {larger} of {n} cases with ≥ 2 seeds (median half-width {} {unit}): {which}.",
        g(disc),
        g(m)
    )
}

fn discretisation_section(r: &mut String, c: &Collected, s: &Summary) {
    r.push_str("## Discretisation error (work-precision study)\n\n");
    match &s.discretisation {
        Discretisation::Absent => {
            let _ = writeln!(
                r,
                "No {STUDY_FILE} in this folder, so only statistical intervals are shown. To add the discretisation error of the default settings beside them, {HOW_TO_GET}.\n"
            );
        }
        Discretisation::Unreadable(m) => {
            let _ = writeln!(
                r,
                "{STUDY_FILE} is in this folder but could not be read ({m}); only statistical intervals are shown. To replace it, {HOW_TO_GET}.\n"
            );
        }
        Discretisation::Present(e) => {
            let _ = writeln!(
                r,
                "From {} (`rootdem study`: one packing, the code's default settings against tight reference settings): \
                 |ΔS| = {} rad (S_ref = {} rad), tip deviation {} ⟨d⟩; H_ref = {} ± {} N (batch-means standard error), \
                 |ΔH| = {} N = {} H_ref. The columns \"± disc.\" below quote |ΔS| for S and |ΔH|/H_ref × H for H, beside the \
                 half-width of the 95 % statistical interval over seeds. The study's error is one packing's: a change of \
                 setting can send the root round the other side of a grain, so it is itself noisy at the level of the \
                 seed-to-seed spread (BENCHMARKS.md, \"Work-precision study\").\n",
                e.path,
                g(e.s_error_rad),
                g(e.s_reference_rad),
                g(e.tip_error_d),
                g(e.h_reference_n),
                g(e.h_reference_stderr_n),
                g(e.h_error_n),
                g(e.h_relative_error)
            );
            let s_half: Vec<f64> = s
                .cells
                .iter()
                .filter(|k| k.runs.len() >= 2)
                .map(|k| 0.5 * (k.s_hi_rad - k.s_lo_rad))
                .collect();
            let hg = h_groups(c);
            let h_half: Vec<f64> = hg
                .iter()
                .map(|h| t_half_width(h.h_seed_stderr_n, h.n, LEVEL) / h.h_mean_n.abs())
                .collect();
            let _ = writeln!(
                r,
                "- {}\n- {}\n",
                dominance_sentence("S", e.s_error_rad, &s_half, "rad"),
                dominance_sentence("H (relative to H)", e.h_relative_error, &h_half, "× H")
            );
            r.push_str("γ and K_b* are fitted from S and H⟨d⟩, so they carry these errors too; the study does not measure them separately.\n\n");
        }
    }
}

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

fn est(e: &Estimate) -> String {
    let undefined = if e.undefined > 0 {
        format!(" ({} draws undefined)", e.undefined)
    } else {
        String::new()
    };
    format!("{} [{}, {}]{undefined}", g(e.value), g(e.lo), g(e.hi))
}

/// The headline numbers with their seed-bootstrap intervals ([`crate::aggregate::headline`]).
fn headline_section(r: &mut String, h: &Headline) {
    if h.resamples == 0 {
        r.push_str(
            "## Headline numbers\n\nFewer than 5 seeds: values without seed-bootstrap intervals \
             (too few distinct draws).\n\n",
        );
    } else {
        headline_method(r, h);
    }
    headline_tables(r, h);
}

/// How the headline intervals are made.
fn headline_method(r: &mut String, h: &Headline) {
    let _ = writeln!(
        r,
        "## Headline numbers (95 % percentile intervals of a bootstrap over whole seeds)\n\n\
         Each of {} draws resamples the {} seeds with replacement (all runs of a drawn seed \
         together, since its cells share a packing), refits everything (break, fit range, γ) and \
         reads the numbers again; draws where a number is undefined are counted and left out. \
         This interval carries the seed sampling and the choice of the fit range; the fit \
         table's Student-t interval carries the scatter of the cells about the power law. A \
         number read from fewer than {MIN_RUNS_FOR_INTERVAL} seeds' runs (a curve, β or \
         protocol the other seeds have not run) has no interval: [—, —]. With few seeds a \
         percentile interval runs narrow (at 5 seeds 126 distinct draws).\n",
        h.resamples, h.seeds
    );
}

/// The headline tables: per curve, the Φ trend, the collapse ratio.
fn headline_tables(r: &mut String, h: &Headline) {
    let _ = writeln!(
        r,
        "Straight: S below {S_STRAIGHT_RAD} rad for good (log-log interpolation between cells). \
         γ is fitted below the curve's own break; \"γ for K_b ≤ H⟨d⟩\" over the fixed range \
         K_b ≤ H⟨d⟩ (x ≤ 1 collapsed), the paper's regime below K_b* ≈ H⟨d⟩, the same for every \
         curve, so that two curves are compared over like ranges.\n"
    );
    r.push_str(
        "| β | curve | γ | γ for K_b ≤ H⟨d⟩ | K_b*/(H⟨d⟩) | straight above K_b (N m) | straight above K_b/(H⟨d⟩) |\n\
         |---|---|---|---|---|---|---|\n",
    );
    for k in &h.curves {
        let _ = writeln!(
            r,
            "| {} | {} | {} | {} | {} | {} | {} |",
            k.beta,
            k.curve,
            est(&k.gamma),
            est(&k.gamma_below_h_d),
            est(&k.kb_star_over_h_d),
            if k.curve == COLLAPSED {
                "—".into()
            } else {
                est(&k.straight_x)
            },
            est(&k.straight_over_h_d)
        );
    }
    if let Some(t) = h.phi_trend.first() {
        let _ = writeln!(
            r,
            "\nS of the densest minus the loosest packing ({}, Φ = {:.4}; {}, Φ = {:.4}) at fixed \
             K_b (the paper: S is larger at the higher Φ):\n\n| β | K_b (N m) | ΔS (rad) |\n|---|---|---|",
            t.dense, t.phi_dense, t.loose, t.phi_loose
        );
        for t in &h.phi_trend {
            let kb = if t.kb_n_m.is_finite() {
                g(t.kb_n_m)
            } else {
                "mean over K_b".into()
            };
            let _ = writeln!(r, "| {} | {} | {} |", t.beta, kb, est(&t.delta_s_rad));
        }
    }
    r.push_str(
        "\nCollapse: the collapse measure against K_b/(H⟨d⟩) over that against K_b (below 1: \
         normalising by H⟨d⟩ brings the protocols' curves together):\n\n| β | ratio |\n|---|---|\n",
    );
    for k in &h.collapses {
        let _ = writeln!(r, "| {} | {} |", k.beta, est(&k.ratio));
    }
    for b in &h.beta_contrast {
        let _ = writeln!(
            r,
            "\nDoes γ depend on β? γ(β = {}) − γ(β = {}) of the collapsed curves (the paper: \
             0.21 − 0.16 = +0.05): below each curve's own break {}; over the fixed range \
             K_b ≤ H⟨d⟩ {}.",
            b.beta_high,
            b.beta_low,
            est(&b.gamma_delta),
            est(&b.gamma_below_h_d_delta)
        );
    }
    r.push('\n');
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

/// What the cell table's S is, which windows count, and the share excluded overall.
fn cells_intro(r: &mut String, c: &Collected, s: &Summary) {
    let mut all = WindowCounts::default();
    for k in &s.cells {
        all.add(&k.windows);
    }
    let lid = c.growth.iter().filter(|g| g.lid).count();
    let _ = writeln!(
        r,
        "\n## Cells\n\nθ from the bulk only: a ⟨d⟩ window counts when all of its centre line lies at least \
         d_max + R_r from the floor, the free surface and any side wall (the root's surface one largest grain \
         away). Of the paper's grid (phase 0) {} windows were excluded of {} ({} %): {} near the floor, {} near the \
         surface, {} near a wall. S is the headline estimator: S averaged over {PHASES} window phases \
         (grids shifted by k⟨d⟩/{PHASES}), pooled over the cell's seeds, with a percentile bootstrap over whole \
         runs (≥ {MIN_RUNS_FOR_INTERVAL} seeds needed for an interval); literal S is the paper's single grid from \
         the root's start.{}\n",
        all.excluded(),
        all.total(),
        g(100.0 * all.excluded_share()),
        all.floor,
        all.surface,
        all.wall,
        if lid > 0 {
            format!(
                " {lid} of {} growth runs used the root-only surface lid (`surface_lid = true`): those roots cannot leave the soil and run along the lid instead; their surface windows are excluded.",
                c.growth.len()
            )
        } else {
            String::new()
        }
    );
}

pub fn report_text(c: &Collected, s: &Summary, figs: &[String]) -> String {
    let mut r = String::from("# rootdem ensemble report\n\n");
    plan_section(&mut r, c);
    settings_section(&mut r, c);
    // A job of packings and penetration tests alone: no S, so no fits, headline or cells.
    let roots = !c.growth.is_empty();
    if roots {
        fits_section(&mut r, s);
        headline_section(&mut r, &s.headline);
    } else {
        r.push_str("No growth runs usable: no S, γ or K_b* (sections left out); H below.\n\n");
    }
    discretisation_section(&mut r, c, s);
    h_section(&mut r, c, s);
    if roots {
        cells_section(&mut r, c, s);
    }
    run_times_section(&mut r, c);
    figures_section(&mut r, figs);
    r
}

/// The model the runs used: the job's settings with the code defaults filled in.
fn settings_section(r: &mut String, c: &Collected) {
    // A job file this program cannot read (only from another version's aggregate.h5): no table.
    let rows = c.settings().unwrap_or_default();
    if rows.is_empty() {
        return;
    }
    r.push_str("## Model settings (the job's, code defaults filled in)\n\n| setting | value | job key |\n|---|---|---|\n");
    for s in &rows {
        let _ = writeln!(r, "| {} | {} | `{}` |", s.name, s.value, s.key);
    }
    r.push('\n');
}

/// How many runs were taken over from other aggregates, by source and kind.
fn taken_over_lines(r: &mut String, c: &Collected) {
    let mut by = BTreeMap::<(&str, &str), usize>::new();
    for t in &c.taken_over {
        *by.entry((t.source.as_str(), t.kind.as_str())).or_default() += 1;
    }
    for ((source, kind), n) in by {
        let runs = if n == 1 { "run" } else { "runs" };
        let _ = writeln!(
            r,
            "- {n} {kind} {runs} taken over from `{source}` (`rootdem aggregate --from`: their \
             records in that aggregate, not run files in this folder; listed in aggregate.h5 \
             `/taken_over`)."
        );
    }
    if !c.taken_over.is_empty() {
        r.push('\n');
    }
}

/// How many runs not yet started report.md lists one by one; more are counted by kind (a partial
/// paper job has over a thousand, which would bury the results).
const PENDING_LISTED: usize = 20;

/// The missing runs: every failed or unreadable one by name (each needs a look), the runs not
/// yet started by name when few, else counted by kind; all are in aggregate.h5 `/missing` and
/// summary.csv.
fn missing_table(r: &mut String, missing: &[MissingRun]) {
    let pending = |m: &&MissingRun| m.status == "pending";
    let n_pending = missing.iter().filter(pending).count();
    let listed = (missing.iter()).filter(|m| n_pending <= PENDING_LISTED || !pending(m));
    let mut rows = listed.peekable();
    if rows.peek().is_some() {
        r.push_str("| missing run | kind | status | reason |\n|---|---|---|---|\n");
        for m in rows {
            let _ = writeln!(r, "| {} | {} | {} | {} |", m.id, m.kind, m.status, m.reason);
        }
        r.push('\n');
    }
    if n_pending > PENDING_LISTED {
        let mut by = BTreeMap::<&str, usize>::new();
        for m in missing.iter().filter(pending) {
            *by.entry(m.kind.as_str()).or_default() += 1;
        }
        let counts: Vec<String> = by.iter().map(|(k, n)| format!("{n} {k}")).collect();
        let _ = writeln!(
            r,
            "Not started: {} runs ({}), listed in aggregate.h5 `/missing` and in summary.csv \
             (status `pending`); `rootdem run` on this folder resumes them.\n",
            n_pending,
            counts.join(", ")
        );
    }
}

/// The plan, what ran and what is missing, emerged and self-crossing roots.
fn plan_section(r: &mut String, c: &Collected) {
    let kbs = if c.kbs.is_empty() {
        "no K_b (no growth runs: packings and penetration tests only)".to_string()
    } else {
        format!(
            "K_b {:?} N m/rad",
            c.kbs.iter().map(|k| g(*k)).collect::<Vec<_>>()
        )
    };
    let _ = writeln!(
        r,
        "## Plan\n\n{} runs planned: seeds {:?}, protocols {:?}, β {:?}, {kbs} (one packing per \
         seed × protocol, one penetration test per packing × β, one growth per packing × β × \
         K_b).\n",
        c.planned, c.seeds, c.protocols, c.plan_betas,
    );
    let _ = writeln!(
        r,
        "## What ran\n\n{} packings, {} penetration tests, {} growth runs usable; {} missing.\n",
        c.packings.len(),
        c.penetrations.len(),
        c.growth.len(),
        c.missing.len()
    );
    taken_over_lines(r, c);
    missing_table(r, &c.missing);
    if c.growth.is_empty() {
        return; // An H-only job: nothing to say of roots.
    }
    let emerged = c.growth.iter().filter(|g| g.emerged).count();
    let _ = writeln!(
        r,
        "{emerged} of {} growth runs emerged from the soil surface; their θ come from the in-soil \
         part of the root (cut where it first crosses the surface).\n",
        c.growth.len()
    );
    let crossing = c.growth.iter().filter(|g| g.self_crossings > 0).count();
    let _ = writeln!(
        r,
        "{crossing} of {} growth runs cross their own earlier path at least once (the model has \
         no root-root contact, so a curling soft root can pass through itself; aggregate.h5 \
         /runs/self_crossings has the count per run).\n",
        c.growth.len()
    );
}

/// γ and K_b* of every curve, and the collapse measures.
fn fits_section(r: &mut String, s: &Summary) {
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
    r.push('\n');
}

/// H per β and protocol over seeds, beside its discretisation error.
fn h_section(r: &mut String, c: &Collected, s: &Summary) {
    let disc_h = s.discretisation.h_relative_error();
    let band = c.growth.iter().filter(|g| g.h_definition == H_BAND).count();
    let used = if c.growth.is_empty() {
        String::new()
    } else {
        format!(
            " {band} of {} growth runs use it; the others fall back to the window H (no cap \
             profile or no sample in the band).",
            c.growth.len()
        )
    };
    let _ = writeln!(
        r,
        "## Penetration resistance H (per β and protocol, over seeds)\n\n\
         Which H normalises K_b: the rod's **cap** force (the part a tip-growing root feels; the shaft \
         adds friction) averaged over the depth band of each root's counted θ windows, from the penetration \
         test of the same packing and β, because the force grows with depth and the window H depends on the \
         box height.{used} The table below is the window H (total force over the steady window); \
         aggregate.h5 has both (/runs/penetration_resistance_n, /runs/penetration_resistance_window_n) and the \
         force-depth slope (/penetrations/force_depth_slope_n_per_m).\n"
    );
    r.push_str("| β | protocol | tests | H (N) [95 % t-interval over seeds] | mean batch-means SE of one test (N) | ± disc. (study, N) | dominates | cap force over the window (N) [95 %] |\n|---|---|---|---|---|---|---|---|\n");
    let groups = h_groups(c);
    for h in &groups {
        let half = t_half_width(h.h_seed_stderr_n, h.n, LEVEL);
        let d = disc_h * h.h_mean_n.abs();
        let cap_half = t_half_width(h.h_cap_seed_stderr_n, h.cap_n, LEVEL);
        let _ = writeln!(
            r,
            "| {} | {} | {} | {} | {} | {} | {} | {} |",
            h.beta,
            h.protocol,
            h.n,
            interval(h.h_mean_n, half),
            g(h.h_batch_stderr_n),
            g(d),
            dominant(d, half),
            interval(h.h_cap_mean_n, cap_half)
        );
    }
    protocol_separation(r, c, &groups);
}

/// `m [m − half, m + half]`, or "—" when m is unknown.
fn interval(m: f64, half: f64) -> String {
    if !m.is_finite() {
        return "—".into();
    }
    format!("{} [{}, {}]", g(m), g(m - half), g(m + half))
}

/// Whether the protocols' H differ by more than their errors: per β, every pair of protocols'
/// mean difference over the seeds both have, with its 95 % t-interval. Paired by seed because
/// a seed draws the same grains for every protocol, so the draw's share of H cancels.
fn protocol_separation(r: &mut String, c: &Collected, groups: &[HGroup]) {
    let pairs: Vec<(&HGroup, &HGroup)> = (groups.iter().enumerate())
        .flat_map(|(k, a)| groups[k + 1..].iter().map(move |b| (a, b)))
        .filter(|(a, b)| a.beta == b.beta)
        .collect();
    if pairs.is_empty() {
        return;
    }
    r.push_str(
        "\nDo the protocols' H differ by more than their errors? Mean over seeds of the difference A − B \
         of the tests on the same seed (a seed draws the same grains for every protocol), with its 95 % \
         t-interval; separated when the interval excludes 0.\n\n\
         | β | A − B | seeds | ΔH window (N) [95 %] | separated | Δ cap force (N) [95 %] | separated |\n\
         |---|---|---|---|---|---|---|\n",
    );
    for (a, b) in pairs {
        let diffs = |get: fn(&PenetrationRun) -> f64| -> Vec<f64> {
            let of = |protocol: &str, seed: u64| {
                (c.penetrations.iter())
                    .find(|p| p.beta == a.beta && p.protocol == protocol && p.seed == seed)
                    .map(get)
            };
            (c.seeds.iter())
                .filter_map(|&s| Some(of(&a.protocol, s)? - of(&b.protocol, s)?))
                .filter(|d| d.is_finite())
                .collect()
        };
        let (dh, dc) = (diffs(|p| p.h_n), diffs(|p| p.h_cap_n));
        let ((mh, seh), (mc, sec)) = (mean_std_err(&dh), mean_std_err(&dc));
        let (hh, hc) = (
            t_half_width(seh, dh.len(), LEVEL),
            t_half_width(sec, dc.len(), LEVEL),
        );
        let _ = writeln!(
            r,
            "| {} | {} − {} | {} | {} | {} | {} | {} |",
            a.beta,
            a.protocol,
            b.protocol,
            dh.len(),
            interval(mh, hh),
            separated(mh, hh),
            interval(mc, hc),
            separated(mc, hc)
        );
    }
}

/// "yes" when `[d − half, d + half]` excludes 0, "no" when it holds it, "—" when unknown.
fn separated(d: f64, half: f64) -> &'static str {
    match (d.abs() > half, half.is_finite()) {
        (_, false) => "—",
        (true, true) => "yes",
        (false, true) => "no",
    }
}

/// S of every cell over its seeds, beside its discretisation error.
fn cells_section(r: &mut String, c: &Collected, s: &Summary) {
    let disc_s = s.discretisation.s_error_rad();
    cells_intro(r, c, s);
    r.push_str("| β | protocol | K_b (N m/rad) | seeds | emerged | θ count | windows excluded (floor/surface/wall) | S (rad) [95 % bootstrap] | literal S (rad) | ± disc. (study, rad) | dominates | H⟨d⟩ (N m) | K_b/(H⟨d⟩) |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for k in s.cells.iter().filter(|k| !k.runs.is_empty()) {
        let half = 0.5 * (k.s_hi_rad - k.s_lo_rad);
        let w = &k.windows;
        let interval = if k.s_lo_rad.is_finite() {
            format!("[{}, {}]", g(k.s_lo_rad), g(k.s_hi_rad))
        } else {
            format!(
                "(too few seeds for an interval: {} < {MIN_RUNS_FOR_INTERVAL})",
                k.runs.len()
            )
        };
        let _ = writeln!(
            r,
            "| {} | {} | {} | {}/{} | {} | {} | {} % ({}/{}/{}) | {} {} | {} | {} | {} | {} | {} |",
            k.beta,
            k.protocol,
            g(k.kb_n_m),
            k.runs.len(),
            k.seeds_planned,
            k.emerged,
            k.theta_count,
            g(100.0 * w.excluded_share()),
            w.floor,
            w.surface,
            w.wall,
            g(k.s_rad),
            interval,
            g(k.s_literal_rad),
            g(disc_s),
            // One seed gives a degenerate bootstrap interval: nothing to compare.
            if !half.is_finite() {
                "—"
            } else {
                dominant(disc_s, half)
            },
            g(k.h_d_n_m),
            g(k.kb_over_h_d)
        );
    }
    empty_cells_line(r, s);
}

/// The cells without a usable run, by (β, protocol), in one line under the table (a partial
/// paper job has dozens, which as rows of dashes would hide the rest).
fn empty_cells_line(r: &mut String, s: &Summary) {
    let mut by: Vec<((f64, &str), usize)> = Vec::new();
    for k in s.cells.iter().filter(|k| k.runs.is_empty()) {
        let key = (k.beta, k.protocol.as_str());
        match by.iter_mut().find(|(x, _)| *x == key) {
            Some((_, n)) => *n += 1,
            None => by.push((key, 1)),
        }
    }
    if by.is_empty() {
        return;
    }
    let parts: Vec<String> = (by.iter())
        .map(|((beta, p), n)| format!("β {beta} × {p} ({n} K_b)"))
        .collect();
    let total: usize = by.iter().map(|(_, n)| n).sum();
    let _ = writeln!(
        r,
        "\nNo usable run yet in {total} cells, not listed: {}.",
        parts.join(", ")
    );
}

/// Wall times of the runs, from the manifests.
fn run_times_section(r: &mut String, c: &Collected) {
    // A fold from +0: an empty `sum` of f64 is −0, which printed as "-0.0".
    let tot = |v: Vec<f64>| {
        let finite = v.iter().filter(|x| x.is_finite());
        (v.len(), finite.fold(0.0, |a, x| a + x))
    };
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
}

/// The figures, PNG with an SVG link, and where the data is.
fn figures_section(r: &mut String, figs: &[String]) {
    r.push_str("## Figures\n\n");
    for f in figs {
        let _ = writeln!(r, "![{f}](figures/{f}.png)  ([SVG](figures/{f}.svg))\n");
    }
    r.push_str("Data: aggregate.h5 (layout in the program's data_schema.md; the discretisation error is in its /discretisation group); each growth run has ParaView sidecars runs/<id>/growth.xmf (classic Xdmf reader) and growth.xdmf (Xdmf3 readers): grains and root at every frame.\n");
}

pub fn write_report(
    dir: &Path,
    c: &Collected,
    s: &Summary,
    figs: &[String],
    thumbs: &[super::movie::Thumbnail],
) -> Result<()> {
    let mut text = report_text(c, s, figs);
    if !thumbs.is_empty() {
        text.push_str("\n## Growth movies (first seed of each cell)\n\n| run | β | protocol | K_b (N m) | movie |\n|---|---|---|---|---|\n");
        for t in thumbs {
            let _ = writeln!(
                text,
                "| {} | {} | {} | {:.3e} | ![{}]({}) |",
                t.id, t.beta, t.protocol, t.kb_n_m, t.id, t.file
            );
        }
        text.push_str("\nFull-size: `rootdem movie runs/<id>` (GIF, and MP4 with ffmpeg).\n");
    }
    crate::storage::atomic::write_text(&dir.join("report.md"), &text)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn missing(i: usize, status: &str) -> MissingRun {
        crate::aggregate::testutil::missing(i, 2, status)
    }

    /// A cell without runs is left out of the table and counted under it by (β, protocol).
    #[test]
    fn empty_cells_are_counted_not_listed() {
        let mut c = Collected {
            protocols: vec!["dense".into(), "loose".into()],
            betas: vec![1.54],
            seeds: vec![1],
            kbs: vec![1e-5, 1e-4, 1e-3],
            ..Default::default()
        };
        for kb in [1e-5, 1e-4, 1e-3] {
            c.growth
                .push(crate::aggregate::testutil::run(1, "dense", kb, 0.2, 0.05));
        }
        let s = crate::aggregate::summarize(&c);
        assert_eq!(s.cells.len(), 6, "the summary keeps every planned cell");
        let mut r = String::new();
        cells_section(&mut r, &c, &s);
        assert_eq!(
            r.lines()
                .filter(|l| l.starts_with("| 1.54 | dense |"))
                .count(),
            3
        );
        assert_eq!(
            r.lines()
                .filter(|l| l.starts_with("| 1.54 | loose |"))
                .count(),
            0
        );
        assert!(
            r.contains("No usable run yet in 3 cells, not listed: β 1.54 × loose (3 K_b)."),
            "{r}"
        );
    }

    /// Few runs not started: each is named. Many: each failed one is still named, the pending
    /// ones are counted by kind and the counts add up.
    #[test]
    fn missing_runs_named_when_few_and_pending_counted_when_many() {
        let few: Vec<MissingRun> = (0..PENDING_LISTED).map(|i| missing(i, "pending")).collect();
        let mut r = String::new();
        missing_table(&mut r, &few);
        assert!(
            few.iter().all(|m| r.contains(&format!("| {} |", m.id))),
            "{r}"
        );
        assert!(!r.contains("Not started"));

        let n = 3 * PENDING_LISTED + 1;
        let mut many: Vec<MissingRun> = (0..n).map(|i| missing(i, "pending")).collect();
        many.push(missing(n, "failed"));
        let mut r = String::new();
        missing_table(&mut r, &many);
        let kind = many[n].kind.clone();
        assert!(r.contains(&format!("| r{n} | {kind} | failed |")), "{r}");
        assert_eq!(r.lines().filter(|l| l.starts_with("| r")).count(), 1);
        let (packings, growths) = (n.div_ceil(2), n / 2);
        assert!(
            r.contains(&format!(
                "Not started: {n} runs ({growths} growth, {packings} packing)"
            )),
            "{r}"
        );
    }
}
