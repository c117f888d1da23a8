//! Section 5: I → polarization leakage vs number of sub-bands, per phase law and
//! reconstruction (Monte-Carlo scalars of `points.parquet`).

use polars::prelude::*;

use super::{Builder, group_indices, group_xy};
use crate::columns as c;
use crate::context::{Section, Table};
use crate::dataset::{TableKind, num};
use crate::error::Result;
use crate::format::sig;
use crate::plot::{Axis, HLine, Plot, Series, Stroke, palette};

/// Leakage of one (phase law, reconstruction, n_subbands) at the reference configuration.
pub(crate) struct LeakRow {
    pub phase_law: String,
    /// Empty unless the design matrix was swept.
    pub reconstruction: String,
    pub n_subbands: f64,
    pub leakage: f64,
}

impl LeakRow {
    pub fn group(&self) -> String {
        if self.reconstruction.is_empty() {
            format!("{} law", self.phase_law)
        } else {
            format!("{} law, {} matrix", self.phase_law, self.reconstruction)
        }
    }
}

const FREE: [&str; 3] = [c::PHASE_LAW, c::RECONSTRUCTION, c::N_SUBBANDS];

/// Leakage rows of the completed MC points, sorted by group then n_subbands; empty
/// when no point ran the Monte-Carlo.
pub(crate) fn leak_rows(b: &Builder) -> Result<Vec<LeakRow>> {
    let cols = b.ds.columns(TableKind::Points)?;
    if !cols.iter().any(|n| n == c::LEAKAGE) {
        return Ok(Vec::new());
    }
    // The design matrix names the curves only when it was swept.
    let by_matrix = b.axes().any(|p| p.name == c::RECONSTRUCTION);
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

/// [`Requirement`] of each group of `rows`.
pub(crate) fn requirement(rows: &[LeakRow], threshold: f64) -> Vec<Requirement> {
    let keys = rows.iter().map(LeakRow::group);
    let n: Vec<f64> = rows.iter().map(|r| r.n_subbands).collect();
    let l: Vec<f64> = rows.iter().map(|r| r.leakage).collect();
    group_xy(keys, &n, &l)
        .into_iter()
        .map(|(group, pts)| {
            let first = pts.iter().copied().find(|p| p.1 < threshold);
            let lowest = pts.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
            (group, first, lowest)
        })
        .collect()
}

/// The summary table of [`requirement`].
pub(crate) fn requirement_table(rows: &[LeakRow], threshold: f64) -> Table {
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

/// "constant law: n = 1 monochromatic; linear law: n = 1 monochromatic, n = 2, 3, 5
/// extended": the design matrix each curve's points used (`reconstruction` of
/// `mc_spectra.parquet`, which resolves `auto`); empty without spectra.
fn matrices_text(b: &Builder) -> Result<String> {
    if b.axes().any(|p| p.name == c::RECONSTRUCTION) {
        // Swept: the curves are already one per design matrix.
        return Ok(String::new());
    }
    let keys = [c::PHASE_LAW, c::N_SUBBANDS];
    let Some(lf) = b.joined(TableKind::McSpectra, &FREE, &keys)? else {
        return Ok(String::new());
    };
    let df = b.collect(
        TableKind::McSpectra,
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
    let law = b.strs(TableKind::McSpectra, &df, c::PHASE_LAW)?;
    let recon = b.strs(TableKind::McSpectra, &df, c::RECONSTRUCTION)?;
    let n = b.f64s(TableKind::McSpectra, &df, c::N_SUBBANDS)?;
    let mut groups = Vec::new();
    for (l, rows) in group_indices(law.iter().cloned()) {
        // Consecutive n with the same matrix share one entry.
        let mut runs: Vec<(String, Vec<String>)> = Vec::new();
        for i in rows {
            match runs.last_mut() {
                Some((m, ns)) if *m == recon[i] => ns.push(sig(n[i], 3)),
                _ => runs.push((recon[i].clone(), vec![sig(n[i], 3)])),
            }
        }
        let runs: Vec<String> = runs
            .into_iter()
            .map(|(m, ns)| format!("n = {} {m}", ns.join(", ")))
            .collect();
        groups.push(format!("{l} law: {}", runs.join(", ")));
    }
    Ok(groups.join("; "))
}

pub(crate) fn section(b: &mut Builder) -> Result<Section> {
    const TITLE: &str = "Leakage";
    let rows = leak_rows(b)?;
    if rows.is_empty() {
        return Ok(Section::absent(
            5,
            "leakage",
            TITLE,
            "No Monte-Carlo leakage in this dataset (the sweep did not run the mc stage).",
        ));
    }
    let thr = b.opts.leakage_threshold;
    let matrices = matrices_text(b)?;
    let mut s = Section::new(5, "leakage", TITLE);
    let mut plot = Plot::new(
        "I → polarization leakage vs number of sub-bands",
        Axis::integer("number of virtual sub-bands n"),
        Axis::log("leakage rms(V_Q, V_U) / rms(V_I)"),
    );
    let keys = rows.iter().map(LeakRow::group);
    let n: Vec<f64> = rows.iter().map(|r| r.n_subbands).collect();
    let l: Vec<f64> = rows.iter().map(|r| r.leakage).collect();
    for (i, (group, pts)) in group_xy(keys, &n, &l).into_iter().enumerate() {
        plot.series
            .push(Series::line(group, palette(i), Stroke::Solid, pts).with_markers(4));
    }
    plot.hlines.push(HLine {
        label: format!("threshold {}", sig(thr, 3)),
        y: thr,
        color: palette(2),
        shade_below: false,
    });
    b.add_figure(
        &mut s,
        "leakage",
        &plot,
        format!(
            "Unpolarized input sky: any reconstructed Q, U is leakage. Log scale.{} {}",
            if matrices.is_empty() {
                String::new()
            } else {
                format!(" Design matrix of each point: {matrices}.")
            },
            b.slice_text(&FREE)
        ),
    )?;
    let req = requirement(&rows, thr);
    let parts: Vec<String> = req
        .iter()
        .map(|(group, first, lowest)| match first {
            Some((n, l)) => format!("{group}: n = {} (leakage {})", sig(*n, 3), sig(*l, 3)),
            None => format!("{group}: never (lowest {})", sig(*lowest, 3)),
        })
        .collect();
    s.reading = format!(
        "With an unpolarized sky the instrument should report no polarization at all; whatever \
         it reports is intensity leaking into polarization, in units of the intensity signal. \
         Phase shifters whose phase changes with frequency (linear law) leak when the \
         reconstruction assumes one frequency; modelling the band as sub-bands removes it. \
         Sub-bands needed to get below {}: {}.",
        sig(thr, 3),
        parts.join("; ")
    );
    s.tables.push(requirement_table(&rows, thr));
    Ok(s)
}
