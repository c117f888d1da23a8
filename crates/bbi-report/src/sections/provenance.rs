//! Section 7: provenance (file metadata, the spec, the sweep's runs from `sweep.json`,
//! the report's own command line, wall-time statistics).

use bbi_results::{Manifest, RunRecord};

use super::Builder;
use crate::columns as c;
use crate::context::{Code, Fact, Section, Table};
use crate::dataset::{TableKind, num};
use crate::error::Result;
use crate::format::sig;
use bbi_results::rfc3339_utc;

/// Longest metadata value shown in the table (the spec has its own block).
const MAX_VALUE_CHARS: usize = 160;

pub(crate) fn section(b: &mut Builder) -> Result<Section> {
    let mut s = Section::new(7, "provenance", "Provenance");
    let meta = |key: &str| b.ds.meta(key).unwrap_or("not recorded").to_string();
    s.facts.push(Fact::new("Sweep", b.sweep_name()));
    s.facts
        .push(Fact::new("bbi version (sweep)", meta(c::META_VERSION)));
    s.facts
        .push(Fact::new("git sha (sweep)", meta(c::META_GIT_SHA)));
    s.facts.push(Fact::new(
        "Spec hash",
        match b.ds.spec_hashes.len() {
            0 => "not recorded".to_string(),
            1 => b.ds.spec_hashes[0].clone(),
            _ => format!(
                "MIXED: {} (the folders hold different sweeps)",
                b.ds.spec_hashes.join(", ")
            ),
        },
    ));
    s.facts
        .push(Fact::new("Schema version", meta(c::META_SCHEMA_VERSION)));
    s.facts.push(Fact::new(
        "Results",
        format!(
            "{} ({} part{})",
            b.ds.roots
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", "),
            b.ds.parts.len(),
            if b.ds.parts.len() == 1 {
                ""
            } else {
                "s, sharded"
            }
        ),
    ));
    s.facts.push(Fact::new(
        "Tables written",
        b.ds.written_at
            .map_or_else(|| "unknown".to_string(), rfc3339_utc),
    ));
    let runs = recorded_runs(b, &mut s);
    let has_runs = runs.is_some();
    let inv = &b.opts.invocation;
    s.facts.push(Fact::new("Report command", &inv.command_line));
    s.facts
        .push(Fact::new("Report generated", &inv.generated_at));
    s.facts
        .push(Fact::new("Threads on the report machine", inv.threads));
    s.facts
        .push(Fact::new("bbi-report version", env!("CARGO_PKG_VERSION")));

    if let Some(runs) = runs {
        s.tables.push(runs_table(runs));
    }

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
    if !secs.is_empty() {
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
            sig(secs[0], 3),
            sig(q(0.5), 3),
            sig(total / secs.len() as f64, 3),
            sig(q(0.95), 3),
            sig(secs[secs.len() - 1], 3),
        ]);
        s.tables.push(t);
    }

    let mut t = Table::new("File metadata of points.parquet", &["key", "value"]);
    // The spec has its own block; ARROW:schema is the writer's binary schema encoding.
    let shown_keys =
        b.ds.metadata
            .iter()
            .filter(|(k, _)| k != c::META_SPEC && !k.starts_with("ARROW:"));
    for (k, v) in shown_keys {
        let shown: String = v.chars().take(MAX_VALUE_CHARS).collect();
        let ellipsis = if v.chars().count() > MAX_VALUE_CHARS {
            "…"
        } else {
            ""
        };
        t.rows.push(vec![k.clone(), format!("{shown}{ellipsis}")]);
    }
    if !t.rows.is_empty() {
        s.tables.push(t);
    }
    s.code = b.ds.meta(c::META_SPEC).map(|spec| Code {
        label: "Normalized sweep specification".to_string(),
        text: serde_json::from_str::<serde_json::Value>(spec)
            .ok()
            .and_then(|v| serde_json::to_string_pretty(&v).ok())
            .unwrap_or_else(|| spec.to_string()),
    });
    s.reading = "Every number in this report was read from the Parquet tables of the results \
                 folder listed here; nothing was recomputed. The spec hash identifies the exact \
                 sweep definition, and the git sha the code that ran it: re-running that code on \
                 this spec reproduces the tables bit for bit, whatever the number of threads or \
                 shards."
        .to_string();
    if has_runs {
        s.reading.push_str(
            " The runs table lists each `bbi sweep` that computed points into the folder \
             (the first run, every --resume, every shard): when it started, on which machine \
             and how many threads, how long it took. The report command is only the one \
             that rendered this page.",
        );
    }
    Ok(s)
}

/// The runs recorded in the parts' `sweep.json`, or `None` when no part has one (tables
/// written by other tools). Unreadable manifests, and manifests older than run
/// records, are stated as facts.
fn recorded_runs(b: &Builder, s: &mut Section) -> Option<Vec<RunRecord>> {
    let mut runs = Vec::new();
    let mut found = false;
    for part in &b.ds.parts {
        match Manifest::read(part) {
            Ok(Some(m)) => {
                found = true;
                runs.extend(m.runs);
            }
            Ok(None) => {}
            Err(e) => s
                .facts
                .push(Fact::new("Sweep runs", format!("unreadable: {e}"))),
        }
    }
    if found && runs.is_empty() {
        s.facts.push(Fact::new(
            "Sweep runs",
            "not recorded (sweep.json predates run records)",
        ));
    }
    (!runs.is_empty()).then_some(runs)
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
