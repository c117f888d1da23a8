//! Focal plane: what the combiner's geometrical phases do to the spectra, bolometer by
//! bolometer. Every bolometer of a study observes the same skies (its position is not
//! part of the point's seed), so sample variance largely cancels in the ratio of its
//! Monte-Carlo band powers to the on-axis bolometer's; beside it, the analytic power
//! kept ⟨L⟩ of `ell.parquet` and the K_sp it implies.

use std::collections::BTreeMap;

use polars::prelude::*;

use crate::builder::{Builder, MC};
use crate::columns as c;
use crate::context::{Section, Table};
use crate::dataset::{TableKind, num};
use crate::error::Result;
use crate::format::sig;
use crate::plot::{Axis, Plot, Series, Stroke, palette};

/// The spectra compared, in table order.
const SPECTRA: [&str; 3] = ["TT", "EE", "BB"];

/// One bolometer position of one instrument: its band powers over the on-axis ones.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Position {
    /// The other swept parameters, "name = value, ..." (empty when only the position
    /// was swept).
    pub instrument: String,
    pub x_mm: f64,
    pub y_mm: f64,
    /// |θ| = |r|/F, rad.
    pub theta_rad: f64,
    /// Mean over the ℓ bins of Ĉ_ℓ(θ)/Ĉ_ℓ(0), per [`SPECTRA`] entry.
    pub ratio: [f64; 3],
    /// The analytic ⟨L⟩ of `ell.parquet` at the same bins' ℓ, averaged (NaN without it).
    pub analytic: f64,
    /// K_sp/⟨L⟩ at the reference ℓ: the noise term of ΔC_ℓ (NaN without it).
    pub k_sp_kept: f64,
}

pub(super) fn build(b: &mut Builder, s: &mut Section) -> Result<()> {
    let positions = positions(b)?;
    if positions.iter().all(|p| p.theta_rad == 0.0) {
        s.absent = Some(if b.points_run(&MC)? == 0 {
            b.no_stage_reason(&MC, "focal-plane comparison")?
        } else if positions.is_empty() {
            "No Monte-Carlo point off the combiner's axis has an on-axis point with the same \
             other parameters to compare with: add bolometer_x_mm = bolometer_y_mm = 0."
                .to_string()
        } else {
            "Every Monte-Carlo point holds the on-axis bolometer: sweep bolometer_x_mm or \
             bolometer_y_mm, 0 included, to see the combiner's geometrical phases."
                .to_string()
        });
        return Ok(());
    }
    let first = positions[0].instrument.clone();
    let shown: Vec<&Position> = positions.iter().filter(|p| p.instrument == first).collect();
    let caption = format!(
        "Each marker is one bolometer's Monte-Carlo band powers over the on-axis bolometer's, \
         averaged over the ℓ bins; both see the same skies, so sample variance largely \
         cancels. The dashed line is the analytic power kept, ⟨L⟩ of ell.parquet at the same \
         bins (those inside the study's ℓ grid). Read the power each position loses.{}",
        if first.is_empty() {
            String::new()
        } else {
            format!(" Instrument: {first}.")
        }
    );
    b.add_figure(s, "ratio", &plot(&shown), caption)?;
    s.tables
        .push(table(&positions, b.ref_ell).collapsed_if_long());
    s.reading = reading(&positions);
    Ok(())
}

/// One Monte-Carlo run: (instrument, x, y and focal length as bits) → spectrum → ℓ as
/// bits → Ĉ_ℓ.
type Key = (String, u64, u64, u64);
type Runs = BTreeMap<Key, BTreeMap<String, BTreeMap<u64, f64>>>;
/// The point id of each run.
type Ids = BTreeMap<Key, String>;
/// Per point id: (ℓ, ⟨L⟩, K_sp) of its `ell.parquet` rows in increasing ℓ.
type Analytic = BTreeMap<String, Vec<(f64, f64, f64)>>;

/// Every completed Monte-Carlo point with a matching on-axis point (same other
/// parameters), sorted by instrument then |θ|; empty without the columns.
fn positions(b: &Builder) -> Result<Vec<Position>> {
    let (runs, ids) = runs(b)?;
    let analytic = analytic_rows(b)?;
    let mut out: Vec<Position> = runs
        .iter()
        .filter_map(|(key, run)| {
            let (name, xb, yb, fb) = key;
            let on_axis = runs.get(&(name.clone(), 0.0f64.to_bits(), 0.0f64.to_bits(), *fb))?;
            let (x, y, f) = (
                f64::from_bits(*xb),
                f64::from_bits(*yb),
                f64::from_bits(*fb),
            );
            let rows = ids.get(key).and_then(|id| analytic.get(id));
            let bins = run.get(SPECTRA[0]);
            Some(Position {
                instrument: name.clone(),
                x_mm: x,
                y_mm: y,
                theta_rad: x.hypot(y) / f,
                ratio: SPECTRA.map(|sp| mean_ratio(run.get(sp), on_axis.get(sp))),
                analytic: rows
                    .zip(bins)
                    .map_or(f64::NAN, |(r, bins)| mean_at(r, bins)),
                k_sp_kept: rows
                    .zip(b.ref_ell)
                    .map_or(f64::NAN, |(r, ell)| k_sp_kept_at(r, ell)),
            })
        })
        .collect();
    out.sort_by(|a, b| {
        (a.instrument.cmp(&b.instrument))
            .then(a.theta_rad.total_cmp(&b.theta_rad))
            .then(a.x_mm.total_cmp(&b.x_mm))
            .then(a.y_mm.total_cmp(&b.y_mm))
    });
    Ok(out)
}

/// The Monte-Carlo band powers of every completed point, keyed by instrument (the swept
/// parameters other than the position) and position, and each run's point id.
fn runs(b: &Builder) -> Result<(Runs, Ids)> {
    let (mut runs, mut ids) = (Runs::new(), Ids::new());
    if !b.has_column(TableKind::Points, c::BOLOMETER_X_MM)? {
        return Ok((runs, ids));
    }
    let others: Vec<String> = b
        .grid
        .axes()
        .map(|p| p.name.clone())
        .filter(|n| n != c::BOLOMETER_X_MM && n != c::BOLOMETER_Y_MM)
        .collect();
    let mut keep: Vec<&str> = others.iter().map(String::as_str).collect();
    keep.extend([c::BOLOMETER_X_MM, c::BOLOMETER_Y_MM, c::FOCAL_LENGTH_MM]);
    let Some(lf) = b.joined_with(TableKind::McSpectra, b.ok_points()?, &keep)? else {
        return Ok((runs, ids));
    };
    let t = TableKind::McSpectra;
    let df = b.collect(
        t,
        lf.with_columns([
            num(c::ELL),
            num(c::CL_REC),
            num(c::BOLOMETER_X_MM),
            num(c::BOLOMETER_Y_MM),
            num(c::FOCAL_LENGTH_MM),
        ]),
    )?;
    let columns: Vec<Vec<String>> = others
        .iter()
        .map(|n| b.strs(t, &df, n))
        .collect::<Result<_>>()?;
    let instrument = |i: usize| -> String {
        let parts = others.iter().zip(&columns);
        let parts: Vec<String> = parts.map(|(n, v)| format!("{n} = {}", v[i])).collect();
        parts.join(", ")
    };
    let (x, y, f) = (
        b.f64s(t, &df, c::BOLOMETER_X_MM)?,
        b.f64s(t, &df, c::BOLOMETER_Y_MM)?,
        b.f64s(t, &df, c::FOCAL_LENGTH_MM)?,
    );
    let (spectrum, point) = (b.strs(t, &df, c::SPECTRUM)?, b.strs(t, &df, c::POINT_ID)?);
    let (ell, cl) = (b.f64s(t, &df, c::ELL)?, b.f64s(t, &df, c::CL_REC)?);
    for i in 0..df.height() {
        let key = (
            instrument(i),
            x[i].to_bits(),
            y[i].to_bits(),
            f[i].to_bits(),
        );
        ids.insert(key.clone(), point[i].clone());
        let bins = runs.entry(key).or_default();
        let bins = bins.entry(spectrum[i].clone()).or_default();
        bins.insert(ell[i].to_bits(), cl[i]);
    }
    Ok((runs, ids))
}

/// The analytic rows of every point (empty for results without the column).
fn analytic_rows(b: &Builder) -> Result<Analytic> {
    let mut out = Analytic::new();
    let t = TableKind::Ell;
    if !b.has_column(t, c::BOLOMETER_POWER_RATIO)? {
        return Ok(out);
    }
    let Some(lf) = b.ds.scan(t)? else {
        return Ok(out);
    };
    let df = b.collect(
        t,
        lf.select([
            col(c::POINT_ID),
            num(c::ELL),
            num(c::BOLOMETER_POWER_RATIO),
            num(c::K_SP),
        ])
        .sort([c::POINT_ID, c::ELL], SortMultipleOptions::default()),
    )?;
    let point = b.strs(t, &df, c::POINT_ID)?;
    let (ell, kept) = (
        b.f64s(t, &df, c::ELL)?,
        b.f64s(t, &df, c::BOLOMETER_POWER_RATIO)?,
    );
    let k_sp = b.f64s(t, &df, c::K_SP)?;
    for i in 0..df.height() {
        let rows = out.entry(point[i].clone()).or_default();
        rows.push((ell[i], kept[i], k_sp[i]));
    }
    Ok(out)
}

/// ⟨L⟩ interpolated linearly in ℓ at each of the run's bins inside the analytic ℓ grid,
/// averaged (NaN when none is inside).
fn mean_at(rows: &[(f64, f64, f64)], bins: &BTreeMap<u64, f64>) -> f64 {
    let at = |ell: f64| {
        let i = rows.partition_point(|r| r.0 < ell);
        if i == 0 || i == rows.len() {
            return rows.get(i).filter(|r| r.0 == ell).map(|r| r.1);
        }
        let ((l0, k0, _), (l1, k1, _)) = (rows[i - 1], rows[i]);
        Some(k0 + (k1 - k0) * (ell - l0) / (l1 - l0))
    };
    let values: Vec<f64> = bins.keys().filter_map(|&l| at(f64::from_bits(l))).collect();
    if values.is_empty() {
        return f64::NAN;
    }
    values.iter().sum::<f64>() / values.len() as f64
}

/// K_sp/⟨L⟩ on the analytic row at `ell` (the reference ℓ, a grid value).
fn k_sp_kept_at(rows: &[(f64, f64, f64)], ell: f64) -> f64 {
    rows.iter()
        .find(|r| r.0 == ell)
        .map_or(f64::NAN, |&(_, kept, k_sp)| k_sp / kept)
}

/// Mean over the bins both hold, with a nonzero on-axis power, of their ratio (NaN,
/// shown as a dash, when there is none).
fn mean_ratio(bins: Option<&BTreeMap<u64, f64>>, on_axis: Option<&BTreeMap<u64, f64>>) -> f64 {
    let (Some(bins), Some(on_axis)) = (bins, on_axis) else {
        return f64::NAN;
    };
    let ratios: Vec<f64> = bins
        .iter()
        .filter_map(|(ell, cl)| on_axis.get(ell).filter(|r| **r != 0.0).map(|r| cl / r))
        .collect();
    if ratios.is_empty() {
        f64::NAN
    } else {
        ratios.iter().sum::<f64>() / ratios.len() as f64
    }
}

/// Band-power ratio against |θ|, one marker series per spectrum, the analytic ⟨L⟩ as a
/// line.
fn plot(positions: &[&Position]) -> Plot {
    let mut plot = Plot::new(
        "Band power of each bolometer over the on-axis bolometer's",
        Axis::linear("bolometer direction |θ| = |r|/F (rad)"),
        Axis::linear("Ĉ_ℓ(θ) / Ĉ_ℓ(0), mean over ℓ bins"),
    );
    let finite = |points: Vec<(f64, f64)>| points.into_iter().filter(|p| p.1.is_finite()).collect();
    plot.series = SPECTRA
        .iter()
        .enumerate()
        .map(|(k, name)| {
            let points = positions
                .iter()
                .map(|p| (p.theta_rad, p.ratio[k]))
                .collect();
            let label = format!("{name}, Monte-Carlo");
            Series::line(label, palette(k), Stroke::None, finite(points)).with_markers(4)
        })
        .collect();
    let analytic: Vec<(f64, f64)> = finite(
        positions
            .iter()
            .map(|p| (p.theta_rad, p.analytic))
            .collect(),
    );
    if !analytic.is_empty() {
        let label = "analytic ⟨L⟩ (Gaussian beam, flat spectrum)";
        plot.series
            .push(Series::line(label, palette(3), Stroke::Dashed, analytic));
    }
    plot
}

/// One row per position; the instrument column only when other parameters were swept.
fn table(positions: &[Position], ref_ell: Option<f64>) -> Table {
    let named = positions.iter().any(|p| !p.instrument.is_empty());
    let k_sp = format!(
        "K_sp/⟨L⟩ at ℓ = {}",
        ref_ell.map_or_else(|| "—".to_string(), |l| sig(l, 4))
    );
    let columns = [
        "instrument",
        "x (mm)",
        "y (mm)",
        "|θ| (rad)",
        "TT",
        "EE",
        "BB",
        "analytic ⟨L⟩",
        &k_sp,
    ];
    let mut t = Table::new(
        "Band power of each bolometer over the on-axis bolometer's (mean over the Monte-Carlo \
         ℓ bins), the analytic ⟨L⟩ at the same bins and what it does to K_sp",
        &columns[usize::from(!named)..],
    );
    for p in positions {
        let mut row = if named {
            vec![p.instrument.clone()]
        } else {
            Vec::new()
        };
        row.extend([sig(p.x_mm, 4), sig(p.y_mm, 4), sig(p.theta_rad, 3)]);
        row.extend(p.ratio.iter().map(|r| sig(*r, 4)));
        row.extend([sig(p.analytic, 4), sig(p.k_sp_kept, 4)]);
        t.rows.push(row);
    }
    t
}

fn reading(positions: &[Position]) -> String {
    let farthest = positions
        .iter()
        .max_by(|a, b| a.theta_rad.total_cmp(&b.theta_rad))
        .map_or_else(String::new, |p| {
            format!(
                " The farthest bolometer, at |θ| = {} rad, keeps {} of the on-axis TT power, \
                 {} of EE and {} of BB (analytic: {}); its K_sp at the reference ℓ becomes {}.",
                sig(p.theta_rad, 3),
                sig(p.ratio[0], 3),
                sig(p.ratio[1], 3),
                sig(p.ratio[2], 3),
                sig(p.analytic, 3),
                sig(p.k_sp_kept, 3)
            )
        });
    format!(
        "A bolometer off the combiner's axis sees every baseline with an extra phase that \
         grows linearly with frequency. With achromatic shifters and the monochromatic \
         matrix it does not spoil the reconstruction (docs/physics.md), but it rotates \
         the kernels: across the band the fringes add coherently only near the direction \
         they point to, where the primary beam is lower, so off-axis bolometers measure \
         less power. An estimator that ignores this reads it as a bias; one that corrects \
         for it divides the noise term of ΔC_ℓ by the power kept ⟨L⟩, i.e. K_sp becomes \
         K_sp/⟨L⟩.{farthest}"
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bins(values: &[(f64, f64)]) -> BTreeMap<u64, f64> {
        values.iter().map(|(l, c)| (l.to_bits(), *c)).collect()
    }

    #[test]
    fn analytic_rows_are_interpolated_at_the_bins_inside_the_grid() {
        // (ℓ, ⟨L⟩, K_sp) on a grid 100, 200, 300.
        let rows = [(100.0, 0.9, 1.2), (200.0, 0.7, 1.5), (300.0, 0.5, 2.0)];
        // 150 → 0.8, 300 → 0.5 (a grid point), 350 is outside and left out.
        let got = mean_at(&rows, &bins(&[(150.0, 1.0), (300.0, 1.0), (350.0, 1.0)]));
        assert!((got - 0.65).abs() < 1e-15, "{got}");
        assert!(mean_at(&rows, &bins(&[(50.0, 1.0)])).is_nan());
        assert!((k_sp_kept_at(&rows, 200.0) - 1.5 / 0.7).abs() < 1e-15);
        assert!(k_sp_kept_at(&rows, 250.0).is_nan());
    }

    #[test]
    fn mean_ratio_averages_the_shared_bins_with_power() {
        let run = bins(&[(50.0, 1.0), (70.0, 3.0), (90.0, 5.0)]);
        let axis = bins(&[(50.0, 2.0), (70.0, 4.0), (90.0, 0.0)]);
        // 90 has no on-axis power: (0.5 + 0.75) / 2.
        assert!((mean_ratio(Some(&run), Some(&axis)) - 0.625).abs() < 1e-15);
        assert!(mean_ratio(None, Some(&axis)).is_nan());
        assert!(mean_ratio(Some(&run), Some(&bins(&[(10.0, 1.0)]))).is_nan());
    }
}
