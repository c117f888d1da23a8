//! Provenance: file metadata, the spec, the sweep's runs from `sweep.json`, the
//! report's own command line, wall-time statistics.

use std::path::PathBuf;

use bbi_results::{Manifest, RunRecord, rfc3339_utc};

use crate::builder::Builder;
use crate::columns as c;
use crate::context::{Code, Fact, Section, Table};
use crate::dataset::{TableKind, num};
use crate::error::Result;
use crate::format::sig;
use crate::options::Invocation;

/// Longest metadata value shown in the table (the spec has its own block).
const MAX_VALUE_CHARS: usize = 160;

pub(super) fn build(b: &mut Builder, s: &mut Section) -> Result<()> {
    let (runs, run_notes) = recorded_runs(&b.ds.parts);
    s.facts = dataset_facts(b);
    s.facts.extend(run_notes);
    s.facts.extend(report_facts(&b.opts.invocation));
    s.reading = reading(runs.is_some());
    if let Some(runs) = runs {
        s.tables.push(runs_table(runs));
    }
    s.tables.extend(wall_time_table(&wall_times(b)?));
    s.tables.extend(metadata_table(&b.ds.metadata));
    s.code = b.ds.meta(c::META_SPEC).map(spec_block);
    Ok(())
}

/// Where the tables come from and what wrote them.
fn dataset_facts(b: &Builder) -> Vec<Fact> {
    let ds = b.ds;
    let meta = |key: &str| ds.meta(key).unwrap_or("not recorded").to_string();
    let spec_hash = match ds.spec_hashes.len() {
        0 => "not recorded".to_string(),
        1 => ds.spec_hashes[0].clone(),
        _ => format!(
            "MIXED: {} (the folders hold different sweeps)",
            ds.spec_hashes.join(", ")
        ),
    };
    let roots: Vec<String> = ds.roots.iter().map(|p| p.display().to_string()).collect();
    let parts = if ds.parts.len() == 1 {
        ""
    } else {
        "s, sharded"
    };
    vec![
        Fact::new("Sweep", b.sweep_name()),
        Fact::new("bbi version (sweep)", meta(c::META_VERSION)),
        Fact::new("git sha (sweep)", meta(c::META_GIT_SHA)),
        Fact::new("Spec hash", spec_hash),
        Fact::new("Schema version", meta(c::META_SCHEMA_VERSION)),
        Fact::new(
            "Results",
            format!("{} ({} part{parts})", roots.join(", "), ds.parts.len()),
        ),
        Fact::new(
            "Tables written",
            ds.written_at
                .map_or_else(|| "unknown".to_string(), rfc3339_utc),
        ),
    ]
}

/// How this report was made.
fn report_facts(inv: &Invocation) -> Vec<Fact> {
    vec![
        Fact::new("Report command", &inv.command_line),
        Fact::new("Report generated", &inv.generated_at),
        Fact::new("Threads on the report machine", inv.threads),
        Fact::new("bbi-report version", env!("CARGO_PKG_VERSION")),
    ]
}

/// The runs recorded in the parts' `sweep.json`, or `None` when no part has one (tables
/// written by other tools); and facts stating unreadable manifests, and manifests older
/// than run records.
fn recorded_runs(parts: &[PathBuf]) -> (Option<Vec<RunRecord>>, Vec<Fact>) {
    let mut runs = Vec::new();
    let mut notes = Vec::new();
    let mut found = false;
    for part in parts {
        match Manifest::read(part) {
            Ok(Some(m)) => {
                found = true;
                runs.extend(m.runs);
            }
            Ok(None) => {}
            Err(e) => notes.push(Fact::new("Sweep runs", format!("unreadable: {e}"))),
        }
    }
    if found && runs.is_empty() {
        notes.push(Fact::new(
            "Sweep runs",
            "not recorded (sweep.json predates run records)",
        ));
    }
    ((!runs.is_empty()).then_some(runs), notes)
}

/// The finite wall times of every point (s), sorted.
fn wall_times(b: &Builder) -> Result<Vec<f64>> {
    let df = b.collect(
        TableKind::Points,
        b.ds.points()?.select([num(c::ELAPSED_S)]),
    )?;
    let mut secs: Vec<f64> = b
        .f64s(TableKind::Points, &df, c::ELAPSED_S)?
        .into_iter()
        .filter(|x| x.is_finite())
        .collect();
    secs.sort_by(f64::total_cmp);
    Ok(secs)
}

/// Statistics of the sorted wall times; `None` when there are none.
fn wall_time_table(secs: &[f64]) -> Option<Table> {
    let (first, last) = (secs.first()?, secs.last()?);
    let q = |p: f64| secs[((secs.len() - 1) as f64 * p).round() as usize];
    let total: f64 = secs.iter().sum();
    let mut t = Table::new(
        "Wall time per point (s)",
        &[
            "points",
            "total",
            "min",
            "median",
            "mean",
            "95th percentile",
            "max",
        ],
    );
    t.rows.push(vec![
        secs.len().to_string(),
        sig(total, 4),
        sig(*first, 3),
        sig(q(0.5), 3),
        sig(total / secs.len() as f64, 3),
        sig(q(0.95), 3),
        sig(*last, 3),
    ]);
    Some(t)
}

/// The file metadata but the spec (it has its own block) and ARROW:schema (the writer's
/// binary schema encoding), long values cut; `None` when nothing is left.
fn metadata_table(metadata: &[(String, String)]) -> Option<Table> {
    let mut t = Table::new("File metadata of points.parquet", &["key", "value"]);
    t.rows = metadata
        .iter()
        .filter(|(k, _)| k != c::META_SPEC && !k.starts_with("ARROW:"))
        .map(|(k, v)| {
            let shown: String = v.chars().take(MAX_VALUE_CHARS).collect();
            let ellipsis = if v.chars().count() > MAX_VALUE_CHARS {
                "…"
            } else {
                ""
            };
            vec![k.clone(), format!("{shown}{ellipsis}")]
        })
        .collect();
    (!t.rows.is_empty()).then_some(t)
}

/// The spec, pretty-printed when it is JSON.
fn spec_block(spec: &str) -> Code {
    Code {
        label: "Normalized sweep specification".to_string(),
        text: serde_json::from_str::<serde_json::Value>(spec)
            .ok()
            .and_then(|v| serde_json::to_string_pretty(&v).ok())
            .unwrap_or_else(|| spec.to_string()),
    }
}

fn reading(has_runs: bool) -> String {
    let mut text = "Every number in this report was read from the Parquet tables of the results \
                    folder listed here; nothing was recomputed. The spec hash identifies the exact \
                    sweep definition, and the git sha the code that ran it: re-running that code on \
                    this spec reproduces the tables bit for bit, whatever the number of threads or \
                    shards."
        .to_string();
    if has_runs {
        text.push_str(
            " The runs table lists each `bbi sweep` that computed points into the folder \
             (the first run, every --resume, every shard): when it started, on which machine \
             and how many threads, how long it took. The report command is only the one \
             that rendered this page.",
        );
    }
    text
}

/// One row per run, oldest first.
fn runs_table(mut runs: Vec<RunRecord>) -> Table {
    // Stable: runs started in the same second keep their order in sweep.json.
    runs.sort_by(|a, b| a.started_at.cmp(&b.started_at));
    let mut t = Table::new(
        "Sweep runs (from sweep.json)",
        &[
            "shard",
            "started (UTC)",
            "host",
            "command line",
            "threads",
            "wall time (s)",
            "points run",
        ],
    );
    t.rows = runs
        .into_iter()
        .map(|r| {
            vec![
                r.shard.unwrap_or_else(|| "all".to_string()),
                r.started_at,
                r.host.unwrap_or_else(|| "unknown".to_string()),
                r.command_line,
                r.threads.to_string(),
                sig(r.wall_time_s, 3),
                if r.interrupted {
                    format!("{} (interrupted)", r.points_run)
                } else {
                    r.points_run.to_string()
                },
            ]
        })
        .collect();
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(shard: Option<&str>, started_at: &str, points_run: u64, interrupted: bool) -> RunRecord {
        RunRecord {
            shard: shard.map(str::to_string),
            started_at: started_at.to_string(),
            command_line: "bbi sweep sweeps/a.toml --out 'my results'".to_string(),
            host: (points_run > 0).then(|| "node7".to_string()),
            threads: 4,
            wall_time_s: 12.345_6,
            points_run,
            interrupted,
        }
    }

    #[test]
    fn runs_are_listed_oldest_first_with_their_shard() {
        let t = runs_table(vec![
            run(Some("1/2"), "2026-12-13T10:00:00Z", 0, false),
            run(Some("0/2"), "2026-12-13T09:00:00Z", 7, true),
        ]);
        assert_eq!(t.columns.len(), 7);
        assert_eq!(
            t.rows,
            vec![
                vec![
                    "0/2",
                    "2026-12-13T09:00:00Z",
                    "node7",
                    "bbi sweep sweeps/a.toml --out 'my results'",
                    "4",
                    "12.3",
                    "7 (interrupted)"
                ],
                vec![
                    "1/2",
                    "2026-12-13T10:00:00Z",
                    "unknown",
                    "bbi sweep sweeps/a.toml --out 'my results'",
                    "4",
                    "12.3",
                    "0"
                ],
            ]
        );
        assert_eq!(runs_table(vec![run(None, "x", 1, false)]).rows[0][0], "all");
    }
}
