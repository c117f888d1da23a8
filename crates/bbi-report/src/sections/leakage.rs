//! Leakage: I → polarization leakage against the number of sub-bands, per phase law
//! and design matrix (Monte-Carlo scalars of `points.parquet`).

use polars::prelude::*;

use crate::builder::{Builder, MC};
use crate::columns as c;
use crate::context::{Section, Table};
use crate::dataset::{TableKind, num};
use crate::error::Result;
use crate::format::sig;
use crate::group::{group_indices, group_xy};
use crate::plot::{Axis, HLine, Plot, Series, Stroke, palette};

/// Leakage of one (phase law, reconstruction, n_subbands) at the reference configuration.
pub(super) struct LeakRow {
    pub phase_law: String,
    /// Empty unless the design matrix was swept.
    pub reconstruction: String,
    pub n_subbands: f64,
    pub leakage: f64,
}

impl LeakRow {
    pub fn group(&self) -> String {
        law_label(&self.phase_law, &self.reconstruction)
    }
}

/// "linear law", or "linear law, extended matrix" when the design matrix names curves
/// too (`reconstruction` empty otherwise).
pub(super) fn law_label(phase_law: &str, reconstruction: &str) -> String {
    if reconstruction.is_empty() {
        format!("{phase_law} law")
    } else {
        format!("{phase_law} law, {reconstruction} matrix")
    }
}

/// What the curves vary.
const FREE: [&str; 3] = [c::PHASE_LAW, c::RECONSTRUCTION, c::N_SUBBANDS];

pub(super) fn build(b: &mut Builder, s: &mut Section) -> Result<()> {
    let rows = leak_rows(b)?;
    if rows.is_empty() {
        s.absent = Some(b.no_stage_reason(&MC, "leakage")?);
        return Ok(());
    }
    let threshold = b.opts.leakage_threshold;
    let matrices = matrices_text(&matrices(b)?);
    let plot = plot(&rows, threshold);
    let caption = format!(
        "Unpolarized input sky: any reconstructed Q, U is leakage. Log scale.{} {}",
        if matrices.is_empty() {
            String::new()
        } else {
            format!(" Design matrix of each point: {matrices}.")
        },
        b.slice_text(&FREE)
    );
    b.add_figure(s, "leakage", &plot, caption)?;
    s.reading = reading(&rows, threshold);
    s.tables.push(requirement_table(&rows, threshold));
    Ok(())
}

/// Leakage rows of the completed MC points, sorted by group then n_subbands; empty
/// when no point ran the Monte-Carlo.
pub(super) fn leak_rows(b: &Builder) -> Result<Vec<LeakRow>> {
    let cols = b.ds.columns(TableKind::Points)?;
    if !cols.iter().any(|n| n == c::LEAKAGE) {
        return Ok(Vec::new());
    }
    // The design matrix names the curves only when it was swept.
    let by_matrix = b.grid.axes().any(|p| p.name == c::RECONSTRUCTION);
    let mut keys: Vec<&str> = vec![c::PHASE_LAW];
    if by_matrix {
        keys.push(c::RECONSTRUCTION);
    }
    keys.push(c::N_SUBBANDS);
    let df = b.collect(
        TableKind::Points,
        b.points_slice(&FREE)?
            .filter(col(c::LEAKAGE).is_not_null())
            .group_by(keys.iter().map(|k| col(*k)).collect::<Vec<_>>())
            .agg([num(c::LEAKAGE).max()])
            .sort(keys.clone(), SortMultipleOptions::default()),
    )?;
    let law = b.strs(TableKind::Points, &df, c::PHASE_LAW)?;
    let recon = if by_matrix {
        b.strs(TableKind::Points, &df, c::RECONSTRUCTION)?
    } else {
        vec![String::new(); df.height()]
    };
    let n = b.f64s(TableKind::Points, &df, c::N_SUBBANDS)?;
    let leak = b.f64s(TableKind::Points, &df, c::LEAKAGE)?;
    Ok((0..df.height())
        .map(|i| LeakRow {
            phase_law: law[i].clone(),
            reconstruction: recon[i].clone(),
            n_subbands: n[i],
            leakage: leak[i],
        })
        .collect())
}

/// Per group: its name, the smallest n_subbands with leakage below the threshold and
/// that leakage (`None` if never), and the lowest leakage reached.
type Requirement = (String, Option<(f64, f64)>, f64);

/// (n_subbands, leakage) of each group of `rows`, in first-seen order.
fn curves(rows: &[LeakRow]) -> Vec<(String, Vec<(f64, f64)>)> {
    let keys = rows.iter().map(LeakRow::group);
    let n: Vec<f64> = rows.iter().map(|r| r.n_subbands).collect();
    let l: Vec<f64> = rows.iter().map(|r| r.leakage).collect();
    group_xy(keys, &n, &l)
}

/// [`Requirement`] of each group of `rows`.
pub(super) fn requirement(rows: &[LeakRow], threshold: f64) -> Vec<Requirement> {
    curves(rows)
        .into_iter()
        .map(|(group, pts)| {
            let first = pts.iter().copied().find(|p| p.1 < threshold);
            let lowest = pts.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
            (group, first, lowest)
        })
        .collect()
}

/// The summary table of [`requirement`].
pub(super) fn requirement_table(rows: &[LeakRow], threshold: f64) -> Table {
    let mut t = Table::new(
        format!(
            "Smallest number of sub-bands with leakage below {}",
            sig(threshold, 3)
        ),
        &["configuration", "n_subbands needed", "leakage there"],
    );
    for (group, first, lowest) in requirement(rows, threshold) {
        t.rows.push(match first {
            Some((n, l)) => vec![group, sig(n, 3), sig(l, 3)],
            None => vec![
                group,
                "not reached".to_string(),
                format!("lowest {}", sig(lowest, 3)),
            ],
        });
    }
    t
}

/// The design matrix each (phase law, n_subbands) used: `reconstruction` of
/// `mc_spectra.parquet`, which resolves `auto`. Empty without spectra, or when the
/// matrix was swept (the curves are then already one per matrix).
fn matrices(b: &Builder) -> Result<Vec<Matrix>> {
    if b.grid.axes().any(|p| p.name == c::RECONSTRUCTION) {
        return Ok(Vec::new());
    }
    let keys = [c::PHASE_LAW, c::N_SUBBANDS];
    let Some(lf) = b.joined(TableKind::McSpectra, &FREE, &keys)? else {
        return Ok(Vec::new());
    };
    let t = TableKind::McSpectra;
    let df = b.collect(
        t,
        lf.group_by([
            col(c::PHASE_LAW),
            col(c::RECONSTRUCTION),
            num(c::N_SUBBANDS),
        ])
        .agg([len()])
        .sort(
            [c::PHASE_LAW, c::N_SUBBANDS, c::RECONSTRUCTION],
            SortMultipleOptions::default(),
        ),
    )?;
    let law = b.strs(t, &df, c::PHASE_LAW)?;
    let recon = b.strs(t, &df, c::RECONSTRUCTION)?;
    let n = b.f64s(t, &df, c::N_SUBBANDS)?;
    Ok((0..df.height())
        .map(|i| Matrix {
            phase_law: law[i].clone(),
            reconstruction: recon[i].clone(),
            n_subbands: n[i],
        })
        .collect())
}

/// The design matrix of one (phase law, n_subbands).
struct Matrix {
    phase_law: String,
    reconstruction: String,
    n_subbands: f64,
}

/// "constant law: n = 1 monochromatic; linear law: n = 1 monochromatic, n = 2, 3, 5
/// extended".
fn matrices_text(matrices: &[Matrix]) -> String {
    let mut groups = Vec::new();
    for (law, rows) in group_indices(matrices.iter().map(|m| &m.phase_law)) {
        // Consecutive n with the same matrix share one entry.
        let mut runs: Vec<(&str, Vec<String>)> = Vec::new();
        for m in rows.into_iter().map(|i| &matrices[i]) {
            let n = sig(m.n_subbands, 3);
            match runs.last_mut() {
                Some((r, ns)) if *r == m.reconstruction => ns.push(n),
                _ => runs.push((&m.reconstruction, vec![n])),
            }
        }
        let runs: Vec<String> = runs
            .into_iter()
            .map(|(m, ns)| format!("n = {} {m}", ns.join(", ")))
            .collect();
        groups.push(format!("{law} law: {}", runs.join(", ")));
    }
    groups.join("; ")
}

/// Leakage against n_subbands, one curve per group, the threshold dashed.
fn plot(rows: &[LeakRow], threshold: f64) -> Plot {
    let mut plot = Plot::new(
        "I → polarization leakage vs number of sub-bands",
        Axis::integer("number of virtual sub-bands n"),
        Axis::log("leakage rms(V_Q, V_U) / rms(V_I)"),
    );
    plot.series = curves(rows)
        .into_iter()
        .enumerate()
        .map(|(i, (group, pts))| {
            Series::line(group, palette(i), Stroke::Solid, pts).with_markers(4)
        })
        .collect();
    plot.hlines.push(HLine {
        label: format!("threshold {}", sig(threshold, 3)),
        y: threshold,
        color: palette(2),
        shade_below: false,
    });
    plot
}

fn reading(rows: &[LeakRow], threshold: f64) -> String {
    let parts: Vec<String> = requirement(rows, threshold)
        .iter()
        .map(|(group, first, lowest)| match first {
            Some((n, l)) => format!("{group}: n = {} (leakage {})", sig(*n, 3), sig(*l, 3)),
            None => format!("{group}: never (lowest {})", sig(*lowest, 3)),
        })
        .collect();
    format!(
        "With an unpolarized sky the instrument should report no polarization at all; whatever \
         it reports is intensity leaking into polarization, in units of the intensity signal. \
         Phase shifters whose phase changes with frequency (linear law) leak when the \
         reconstruction assumes one frequency; modelling the band as sub-bands removes it. \
         Sub-bands needed to get below {}: {}.",
        sig(threshold, 3),
        parts.join("; ")
    )
}
