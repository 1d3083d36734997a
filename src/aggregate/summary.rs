//! DIR/summary.csv: one line per planned run with its status, wall time and headline results,
//! for a spreadsheet (the full results are in aggregate.h5 and the run files).

use super::Collected;
use crate::ensemble::exec::{self, folder_status};
use crate::ensemble::plan::Plan;
use crate::ensemble::{Job, RunStatus};
use crate::error::Result;
use crate::storage::table::csv_text;
use std::path::Path;

/// Name of the summary file in an output folder.
pub const SUMMARY_FILE: &str = "summary.csv";

/// Columns of DIR/summary.csv (empty where a value does not apply or the run is not done).
const SUMMARY_COLUMNS: [&str; 16] = [
    "id",
    "kind",
    "seed",
    "protocol",
    "beta",
    "kb_n_m",
    "status",
    "wall_time_s",
    "packing_fraction",
    "contacts_per_grain",
    "penetration_resistance_n",
    "shape_parameter_rad",
    "shape_parameter_bulk_rad",
    "theta_count",
    "stop_reason",
    "output",
];

/// The result columns of a finished run's file: Φ, z, H, S, θ count, stop reason.
fn summary_results(path: &Path) -> Result<[String; 6]> {
    use crate::storage::h5util::{read_attr_str, read_attr_u64};
    use crate::storage::soil_file::{open_checked, read_result_f64};
    let f = open_checked(path, &["packing", "penetration", "growth"])?;
    let num = |name: &str| {
        read_result_f64(&f, name)
            .map(|x| x.to_string())
            .unwrap_or_default()
    };
    let count = f
        .group("results")
        .ok()
        .and_then(|r| read_attr_u64(&r, "redirection_count").ok())
        .map(|n| n.to_string())
        .unwrap_or_default();
    let stop = f
        .group("run")
        .ok()
        .and_then(|r| read_attr_str(&r, "stop_reason").ok())
        .unwrap_or_default();
    Ok([
        num("packing_fraction"),
        num("contacts_per_grain"),
        num("penetration_resistance_n"),
        num("shape_parameter_rad"),
        count,
        stop,
    ])
}

/// The result columns of a run taken over from another aggregate ([`super::take_over`]), from
/// its record there: as [`summary_results`] but z and the θ count, which an aggregate does not
/// keep, are empty.
fn taken_results(c: &Collected, id: &str) -> (f64, [String; 6]) {
    let num = |x: f64| x.to_string();
    let none = String::new;
    if let Some(p) = c.packings.iter().find(|p| p.id == id) {
        let r = [
            num(p.packing_fraction),
            none(),
            none(),
            none(),
            none(),
            none(),
        ];
        return (p.wall_time_s, r);
    }
    if let Some(p) = c.penetrations.iter().find(|p| p.id == id) {
        return (
            p.wall_time_s,
            [none(), none(), num(p.h_n), none(), none(), none()],
        );
    }
    match c.growth.iter().find(|g| g.id == id) {
        Some(g) => (
            g.wall_time_s,
            [
                none(),
                none(),
                num(g.h_window_n),
                num(g.shape_parameter_file_rad),
                none(),
                g.stop_reason.name().to_string(),
            ],
        ),
        None => (f64::NAN, Default::default()),
    }
}

/// Writes DIR/summary.csv (the `csv` crate: RFC 4180 quoting): one line per run with its
/// status, wall time and, when done, Φ and z (packings), H (penetrations and growths), S, θ
/// count and stop reason (growths), read from its result file. With the folder's aggregation
/// `aggregated`: each growth's bulk S as the report uses it (the file's S is of the whole
/// line, surface and floor windows included), and a run taken over from another aggregate gets
/// status `taken_over`, its results from the record and, as output, its source. Returns a line
/// saying so.
pub fn summary_csv(dir: &Path, aggregated: Option<&Collected>) -> Result<String> {
    let rows = folder_status(dir, None)?;
    let job = Job::load(&dir.join(exec::JOB_COPY))?;
    let plan = Plan::new(&job)?;
    let entries = crate::ensemble::manifest::merged(dir)?;
    let mut records = vec![SUMMARY_COLUMNS.map(String::from).to_vec()];
    for (t, r) in plan.tasks.iter().zip(&rows) {
        let (seed, protocol, beta, kb) = t.kind.key();
        let out = entries
            .get(&t.id)
            .and_then(|e| e.outputs.first())
            .filter(|_| r.status == RunStatus::Done);
        let opt = |v: Option<f64>| v.map(|x| x.to_string()).unwrap_or_default();
        let from =
            aggregated.and_then(|c| c.taken_over.iter().find(|x| x.id == t.id).map(|x| (c, x)));
        let bulk = aggregated
            .and_then(|c| c.growth.iter().find(|g| g.id == t.id))
            .map(|g| g.shape_parameter_rad.to_string());
        let (status, wall, results, output) = match (from, out) {
            (Some((c, x)), _) => {
                let (wall, results) = taken_results(c, &t.id);
                ("taken_over", wall, results, x.source.clone())
            }
            // An unreadable file is reported by `status` and `aggregate`; its cells stay empty.
            (None, Some(o)) => {
                let results = summary_results(&dir.join(o)).unwrap_or_default();
                (r.status.name(), r.wall_s, results, o.clone())
            }
            (None, None) => (r.status.name(), r.wall_s, Default::default(), String::new()),
        };
        let mut rec = vec![
            t.id.clone(),
            t.kind_name().to_string(),
            seed.to_string(),
            protocol.clone(),
            opt(beta),
            opt(kb),
            status.to_string(),
            format!("{wall:.3}"),
        ];
        let [phi, z, h, s, count, stop] = results;
        rec.extend([phi, z, h, s, bulk.unwrap_or_default(), count, stop, output]);
        records.push(rec);
    }
    let text = csv_text("summary.csv", "", records)?;
    let path = dir.join(SUMMARY_FILE);
    crate::storage::atomic::write_text(&path, &text)?;
    let done = rows.iter().filter(|r| r.status == RunStatus::Done).count();
    let taken = aggregated.map_or(0, |c| c.taken_over.len());
    let taken = if taken > 0 {
        format!(", {taken} taken over")
    } else {
        String::new()
    };
    Ok(format!(
        "{}: {} runs, {done} done{taken}",
        path.display(),
        rows.len()
    ))
}
