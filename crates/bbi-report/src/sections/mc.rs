//! Monte-Carlo validation: reconstructed against input spectra and relative errors with
//! the sample-variance bands (paper Figs. 5–7), for every MC point.

use std::collections::HashMap;

use polars::prelude::*;

use crate::builder::{Builder, MC};
use crate::columns as c;
use crate::context::{Fact, Section, Table};
use crate::dataset::{TableKind, num};
use crate::error::Result;
use crate::format::sig;
use crate::group::group_indices;
use crate::plot::{Axis, Band, HLine, Plot, Series, Stroke, palette};

/// A bin this many expected σ off is a bias, not sample variance (p ≈ 6e-5 per bin).
const OUTLIER_SIGMA: f64 = 4.0;

/// Most runs drawn one by one (two figures each); beyond, an overview figure and the
/// most biased runs, so that a report of a large Monte-Carlo grid stays readable and small.
const MAX_RUNS_DRAWN: usize = 8;

/// The runs drawn one by one: all of them, or the [`MAX_RUNS_DRAWN`] most biased (in
/// their table order).
fn shown_runs(runs: &[Run]) -> Vec<&Run> {
    if runs.len() <= MAX_RUNS_DRAWN {
        return runs.iter().collect();
    }
    let mut order: Vec<usize> = (0..runs.len()).collect();
    order.sort_by(|&a, &b| worst(&runs[b]).total_cmp(&worst(&runs[a])));
    order.truncate(MAX_RUNS_DRAWN);
    order.sort_unstable();
    order.into_iter().map(|i| &runs[i]).collect()
}

/// A run's largest |relative error|/σ over its spectra and bins.
fn worst(run: &Run) -> f64 {
    run.spectra
        .iter()
        .map(|sp| max_ratio(&sp.ratios()))
        .fold(0.0, f64::max)
}

/// Largest |relative error|/σ per run (x: the run's position in the table), one series
/// per spectrum, with the bias threshold.
fn overview_plot(runs: &[Run]) -> Plot {
    let mut plot = Plot::new(
        "Monte-Carlo runs: largest relative error / expected σ",
        Axis::linear("run (table order)"),
        Axis::log("max |Ĉ_ℓ/C_ℓ − 1| / σ"),
    );
    let names: Vec<&str> = runs
        .first()
        .map(|r| r.spectra.iter().map(|sp| sp.name.as_str()).collect())
        .unwrap_or_default();
    for (k, name) in names.iter().enumerate() {
        let points: Vec<(f64, f64)> = runs
            .iter()
            .enumerate()
            .filter_map(|(i, run)| {
                let sp = run.spectra.iter().find(|sp| sp.name == *name)?;
                Some(((i + 1) as f64, max_ratio(&sp.ratios()).max(1e-3)))
            })
            .collect();
        plot.series
            .push(Series::line(*name, palette(k), Stroke::None, points).with_markers(4));
    }
    plot.hlines.push(HLine {
        label: format!("{OUTLIER_SIGMA}σ"),
        y: OUTLIER_SIGMA,
        color: palette(3),
        shade_below: false,
    });
    plot
}

pub(super) fn build(b: &mut Builder, s: &mut Section) -> Result<()> {
    let Some(rows) = rows(b)? else {
        s.absent = Some(b.no_stage_reason(&MC, "spectra")?);
        return Ok(());
    };
    let runs = runs(&rows, &exact_expectation(b, &rows)?);
    if runs.is_empty() {
        s.absent = Some("No completed point has Monte-Carlo spectra.".into());
        return Ok(());
    }
    let shown = if b.opts.all_mc_figures {
        runs.iter().collect()
    } else {
        shown_runs(&runs)
    };
    if shown.len() < runs.len() {
        b.add_figure(
            s,
            "mc-overview",
            &overview_plot(&runs),
            format!(
                "Every run's largest relative error in units of its expected 1σ scatter; above \
                 the line ({OUTLIER_SIGMA}σ) a spectrum is biased. The {} most biased runs are \
                 drawn below; the table lists all {}.",
                shown.len(),
                runs.len()
            ),
        )?;
    }
    for run in shown {
        let config_note = if run.config.is_empty() {
            String::new()
        } else {
            format!(" {}.", run.config)
        };
        let slug = format!("p{}-{}", run.point, run.reconstruction);
        let (spectra_note, error_note) = if run.has_exact() {
            (EXACT_SPECTRA_NOTE, EXACT_ERROR_NOTE)
        } else {
            ("", "")
        };
        b.add_figure(
            s,
            &format!("{slug}-spectra"),
            &spectra_plot(run),
            format!(
                "Lines: input spectra; dots: Monte-Carlo reconstruction.{spectra_note}\
                 {config_note}"
            ),
        )?;
        let (errors, clip_note) = error_plot(run);
        b.add_figure(
            s,
            &format!("{slug}-relerr"),
            &errors,
            format!(
                "Green and yellow bands: expected 1σ and 2σ sample-variance scatter.\
                 {error_note}{clip_note}{config_note}"
            ),
        )?;
    }
    s.facts.push(Fact::new(
        "Monte-Carlo runs (point × reconstruction)",
        runs.len(),
    ));
    let flagged: Vec<Flagged> = runs.iter().filter_map(flag).collect();
    s.reading = format!(
        "Each Monte-Carlo point simulates skies, observes them with the bolometric \
         interferometer, reconstructs the visibilities and re-estimates the power spectra. A \
         faithful instrument and reconstruction give relative errors that scatter inside the \
         green band (1σ, set by the finite number of simulated skies) and leave the yellow band \
         (2σ) rarely. {}{}",
        bias_text(&flagged, b.opts.leakage_threshold),
        exact_text(&runs)
    );
    s.tables.push(summary_table(&runs));
    Ok(())
}

/// The rows of `mc_spectra.parquet` for the completed points, as columns.
struct Rows {
    point: Vec<String>,
    reconstruction: Vec<String>,
    spectrum: Vec<String>,
    ell: Vec<f64>,
    cl_in: Vec<f64>,
    cl_rec: Vec<f64>,
    rel: Vec<f64>,
    expected: Vec<f64>,
    /// The point's I → P leakage (NaN when not recorded).
    leakage: Vec<f64>,
    /// The swept parameters that differ between rows, with their values.
    varying: Vec<(String, Vec<String>)>,
}

/// [`Rows`] sorted by point, reconstruction, spectrum and ℓ; `None` without the table.
fn rows(b: &Builder) -> Result<Option<Rows>> {
    let axes: Vec<&str> = b.grid.axes().map(|p| p.name.as_str()).collect();
    let has_leakage =
        b.ds.columns(TableKind::Points)?
            .iter()
            .any(|n| n == c::LEAKAGE);
    let mut keep = axes.clone();
    if has_leakage {
        keep.push(c::LEAKAGE);
    }
    let Some(lf) = b.joined_with(TableKind::McSpectra, b.ok_points()?, &keep)? else {
        return Ok(None);
    };
    let t = TableKind::McSpectra;
    let df = b.collect(
        t,
        lf.sort(
            [c::POINT_ID, c::RECONSTRUCTION, c::SPECTRUM, c::ELL],
            SortMultipleOptions::default(),
        )
        .with_columns([
            num(c::ELL),
            num(c::CL_IN),
            num(c::CL_REC),
            num(c::REL_ERR),
            num(c::REL_ERR_EXPECTED),
        ]),
    )?;
    // Describe each run by the swept parameters that differ between MC runs.
    let mut varying = Vec::new();
    for name in axes {
        let values = b.strs(t, &df, name)?;
        if values.iter().any(|v| *v != values[0]) {
            varying.push((name.to_string(), values));
        }
    }
    Ok(Some(Rows {
        point: b.strs(t, &df, c::POINT_ID)?,
        reconstruction: b.strs(t, &df, c::RECONSTRUCTION)?,
        spectrum: b.strs(t, &df, c::SPECTRUM)?,
        ell: b.f64s(t, &df, c::ELL)?,
        cl_in: b.f64s(t, &df, c::CL_IN)?,
        cl_rec: b.f64s(t, &df, c::CL_REC)?,
        rel: b.f64s(t, &df, c::REL_ERR)?,
        expected: b.f64s(t, &df, c::REL_ERR_EXPECTED)?,
        leakage: if has_leakage {
            b.f64s(t, &df, c::LEAKAGE)?
        } else {
            vec![f64::NAN; df.height()]
        },
        varying,
    }))
}

/// Relative tolerance of matching an ℓ bin of `mc_spectra.parquet` with one of
/// `exact_spectra.parquet` (both are 2π|u| of the bin's first class).
const ELL_MATCH: f64 = 1e-9;

/// Per row of `rows`, the exact stage's expectation of the reconstructed band power in
/// the Monte-Carlo's normalization: cl_in × cl_rec / cl_true of the exact bin at the same
/// point and ℓ (the two stages weight the band powers by different kernels, so only the
/// ratio carries over). NaN where the point has no exact result.
fn exact_expectation(b: &Builder, rows: &Rows) -> Result<Vec<f64>> {
    let nan = vec![f64::NAN; rows.ell.len()];
    let (Some(exact), Some(mc)) = (
        b.ds.scan(TableKind::ExactSpectra)?,
        b.ds.scan(TableKind::McSpectra)?,
    ) else {
        return Ok(nan);
    };
    let ids = mc.group_by([col(c::POINT_ID)]).agg([len()]);
    let mut select = vec![col(c::POINT_ID), num(c::ELL)];
    for (_, truth, rec) in c::EXACT_BAND_POWERS {
        select.extend([num(truth), num(rec)]);
    }
    let t = TableKind::ExactSpectra;
    let df = b.collect(
        t,
        exact
            .inner_join(ids, col(c::POINT_ID), col(c::POINT_ID))
            .select(select),
    )?;
    let point = b.strs(t, &df, c::POINT_ID)?;
    let ell = b.f64s(t, &df, c::ELL)?;
    let mut ratios = Vec::new();
    for (_, truth, rec) in c::EXACT_BAND_POWERS {
        let (truth, rec) = (b.f64s(t, &df, truth)?, b.f64s(t, &df, rec)?);
        ratios.push(
            rec.iter()
                .zip(&truth)
                .map(|(r, t)| r / t)
                .collect::<Vec<_>>(),
        );
    }
    let bins: HashMap<&str, Vec<usize>> = group_indices(point.iter().map(String::as_str))
        .into_iter()
        .collect();
    Ok((0..rows.ell.len())
        .map(|i| {
            let Some(k) = c::EXACT_BAND_POWERS
                .iter()
                .position(|(name, _, _)| *name == rows.spectrum[i])
            else {
                return f64::NAN;
            };
            let tol = ELL_MATCH * rows.ell[i].abs().max(1.0);
            bins.get(rows.point[i].as_str())
                .and_then(|at| at.iter().find(|&&j| (ell[j] - rows.ell[i]).abs() <= tol))
                .map_or(f64::NAN, |&j| rows.cl_in[i] * ratios[k][j])
        })
        .collect())
}

/// Caption notes of a run with exact results.
const EXACT_SPECTRA_NOTE: &str = " Dashed: the exact stage's expectation of the reconstruction \
     (no sample variance), in the Monte-Carlo's normalization (input × exact reconstructed / \
     exact true band power): dots that follow it away from the input are a bias of the \
     reconstruction, not chance.";
const EXACT_ERROR_NOTE: &str = " Dashed: the exact expectation (cl_rec/cl_true − 1 of the \
     exact stage), the bias about which the dots scatter.";

/// The reading's sentence on the runs whose point also ran the exact stage.
fn exact_text(runs: &[Run]) -> String {
    match runs.iter().filter(|r| r.has_exact()).count() {
        0 => String::new(),
        n => format!(
            " {n} of the {} runs are of points that also ran the exact stage: their figures \
             draw its noise-free expectation dashed, so that a bias (dots following the dashed \
             line away from the input) stands apart from sample variance (dots scattering \
             about it).",
            runs.len()
        ),
    }
}

/// One Monte-Carlo run: a point reconstructed with one design matrix.
struct Run {
    point: String,
    reconstruction: String,
    /// `fwhm_deg = 15, phase_law = linear`: what differs between runs (may be empty).
    config: String,
    leakage: f64,
    /// In [`spectrum_rank`] order.
    spectra: Vec<Spectrum>,
}

impl Run {
    /// Whether the exact stage ran on the run's point (an expectation to draw).
    fn has_exact(&self) -> bool {
        self.spectra
            .iter()
            .any(|sp| sp.exact.iter().any(|e| e.is_finite()))
    }
}

/// One spectrum of a run, per ℓ bin.
struct Spectrum {
    name: String,
    ell: Vec<f64>,
    cl_in: Vec<f64>,
    cl_rec: Vec<f64>,
    rel: Vec<f64>,
    expected: Vec<f64>,
    /// The exact expectation of `cl_rec` (NaN without exact results).
    exact: Vec<f64>,
}

impl Spectrum {
    fn of(rows: &Rows, exact: &[f64], name: String, idx: &[usize]) -> Self {
        let pick = |v: &[f64]| idx.iter().map(|&i| v[i]).collect();
        Self {
            name,
            ell: pick(&rows.ell),
            cl_in: pick(&rows.cl_in),
            cl_rec: pick(&rows.cl_rec),
            rel: pick(&rows.rel),
            expected: pick(&rows.expected),
            exact: pick(exact),
        }
    }

    /// `(ℓ, exact expectation)` where there is one.
    fn exact_points(&self) -> Vec<(f64, f64)> {
        self.points(&self.exact)
            .into_iter()
            .filter(|p| p.1.is_finite())
            .collect()
    }

    /// `(ℓ, exact relative bias)`, cl_rec/cl_true − 1 of the exact stage.
    fn exact_bias(&self) -> Vec<(f64, f64)> {
        let bias: Vec<f64> = self
            .exact
            .iter()
            .zip(&self.cl_in)
            .map(|(e, i)| e / i - 1.0)
            .collect();
        self.points(&bias)
            .into_iter()
            .filter(|p| p.1.is_finite())
            .collect()
    }

    /// Largest |exact relative bias| in units of the expected σ (NaN without one).
    fn exact_ratio(&self) -> f64 {
        let ratios: Vec<f64> = self
            .exact_bias()
            .iter()
            .filter_map(|&(l, bias)| {
                let k = self.ell.iter().position(|x| *x == l)?;
                Some(bias.abs() / self.expected[k])
            })
            .collect();
        if ratios.is_empty() {
            f64::NAN
        } else {
            max_ratio(&ratios)
        }
    }

    /// `(ℓ, y)` of a column.
    fn points(&self, y: &[f64]) -> Vec<(f64, f64)> {
        self.ell.iter().copied().zip(y.iter().copied()).collect()
    }

    /// |relative error| in units of the expected σ, per bin.
    fn ratios(&self) -> Vec<f64> {
        self.rel
            .iter()
            .zip(&self.expected)
            .map(|(r, e)| r.abs() / e)
            .collect()
    }
}

/// The runs of `rows`, in row order, with the exact expectation of each row.
fn runs(rows: &Rows, exact: &[f64]) -> Vec<Run> {
    let keys =
        (0..rows.point.len()).map(|i| (rows.point[i].clone(), rows.reconstruction[i].clone()));
    group_indices(keys)
        .into_iter()
        .map(|((point, reconstruction), idx)| {
            let first = idx[0];
            let mut spectra: Vec<Spectrum> =
                group_indices(idx.iter().map(|&i| rows.spectrum[i].clone()))
                    .into_iter()
                    .map(|(name, local)| {
                        let at: Vec<usize> = local.into_iter().map(|j| idx[j]).collect();
                        Spectrum::of(rows, exact, name, &at)
                    })
                    .collect();
            spectra.sort_by_key(|sp| spectrum_rank(&sp.name));
            Run {
                point,
                reconstruction,
                config: rows
                    .varying
                    .iter()
                    .map(|(k, v)| format!("{k} = {}", v[first]))
                    .collect::<Vec<_>>()
                    .join(", "),
                leakage: rows.leakage[first],
                spectra,
            }
        })
        .collect()
}

/// Input spectra as lines, reconstructed ones as dots (log scale when all are positive).
fn spectra_plot(run: &Run) -> Plot {
    let positive = run.spectra.iter().all(|sp| {
        sp.cl_in
            .iter()
            .zip(&sp.cl_rec)
            .all(|(i, r)| *i > 0.0 && *r > 0.0)
    });
    let mut plot = Plot::new(
        format!(
            "Point {} ({}): input and reconstructed spectra",
            run.point, run.reconstruction
        ),
        Axis::linear("multipole ℓ"),
        if positive {
            Axis::log("C_ℓ (μK²)")
        } else {
            Axis::linear("C_ℓ (μK²)")
        },
    );
    for (k, sp) in run.spectra.iter().enumerate() {
        let color = palette(k);
        plot.series.push(Series::line(
            format!("{} input", sp.name),
            color,
            Stroke::Solid,
            sp.points(&sp.cl_in),
        ));
        plot.series.push(
            Series::line(
                format!("{} reconstructed", sp.name),
                color,
                Stroke::None,
                sp.points(&sp.cl_rec),
            )
            .with_markers(4),
        );
        let exact = sp.exact_points();
        if !exact.is_empty() {
            plot.series.push(Series::line(
                format!("{} exact expectation", sp.name),
                color,
                Stroke::Dashed,
                exact,
            ));
        }
    }
    plot
}

/// Relative errors over the 1σ and 2σ bands, clipped when far beyond them; returns the
/// caption's clipping note.
fn error_plot(run: &Run) -> (Plot, String) {
    let mut plot = Plot::new(
        format!(
            "Point {} ({}): relative error",
            run.point, run.reconstruction
        ),
        Axis::linear("multipole ℓ"),
        Axis::linear("(Ĉ_ℓ − C_ℓ) / C_ℓ"),
    );
    for (k, sp) in run.spectra.iter().enumerate() {
        plot.series.push(
            Series::line(
                sp.name.clone(),
                palette(k),
                Stroke::Dotted,
                sp.points(&sp.rel),
            )
            .with_markers(4),
        );
        let exact = sp.exact_bias();
        if !exact.is_empty() {
            plot.series.push(Series::line(
                format!("{} exact", sp.name),
                palette(k),
                Stroke::Dashed,
                exact,
            ));
        }
    }
    // σ per ℓ: the expected scatter of the first spectrum (1/√N_maps, the same for all).
    let sigma: Vec<(f64, f64)> = run
        .spectra
        .first()
        .map(|sp| sp.points(&sp.expected))
        .unwrap_or_default();
    plot.bands.push(Band {
        label: "±2σ".into(),
        color: palette(5),
        points: sigma.iter().map(|&(l, e)| (l, -2.0 * e, 2.0 * e)).collect(),
    });
    plot.bands.push(Band {
        label: "±1σ".into(),
        color: palette(4),
        points: sigma.iter().map(|&(l, e)| (l, -e, e)).collect(),
    });
    let note = clip_to_bands(&mut plot, &sigma);
    (plot, note)
}

fn summary_table(runs: &[Run]) -> Table {
    let mut t = Table::new(
        "Relative errors per point and spectrum, in units of the expected 1σ scatter",
        &[
            "point",
            "configuration",
            "reconstruction",
            "spectrum",
            "max |rel. error|/σ",
            "ℓ bins within 2σ",
            "max |exact bias|/σ",
        ],
    );
    for run in runs {
        for sp in &run.spectra {
            let ratios = sp.ratios();
            let within = ratios.iter().filter(|r| **r <= 2.0).count();
            t.rows.push(vec![
                run.point.clone(),
                run.config.clone(),
                run.reconstruction.clone(),
                sp.name.clone(),
                sig(max_ratio(&ratios), 3),
                format!("{within}/{}", ratios.len()),
                sig(sp.exact_ratio(), 3),
            ]);
        }
    }
    t
}

fn max_ratio(ratios: &[f64]) -> f64 {
    ratios.iter().copied().fold(0.0, f64::max)
}

/// The run's spectra with a bin beyond [`OUTLIER_SIGMA`], if any.
fn flag(run: &Run) -> Option<Flagged> {
    let biased: Vec<&str> = run
        .spectra
        .iter()
        .filter(|sp| max_ratio(&sp.ratios()) > OUTLIER_SIGMA)
        .map(|sp| sp.name.as_str())
        .collect();
    (!biased.is_empty()).then(|| Flagged {
        text: format!(
            "point {} ({}: {}",
            run.point,
            run.reconstruction,
            biased.join(", ")
        ),
        leakage: run.leakage,
        polarization: biased.iter().any(|n| *n != "TT"),
    })
}

/// TT, EE, BB first (the paper's order), then the cross spectra, then anything else.
fn spectrum_rank(name: &str) -> usize {
    const ORDER: [&str; 6] = ["TT", "EE", "BB", "TE", "TB", "EB"];
    ORDER
        .iter()
        .position(|s| s.eq_ignore_ascii_case(name))
        .unwrap_or(ORDER.len())
}

/// A run with an ℓ bin beyond [`OUTLIER_SIGMA`].
struct Flagged {
    /// `point 929 (monochromatic: EE, BB` (closed by [`bias_text`], after the leakage).
    text: String,
    /// The point's I → P leakage (NaN when not recorded).
    leakage: f64,
    /// Whether a polarization spectrum is among the biased ones.
    polarization: bool,
}

/// The reading's sentence on biased runs: intensity leakage is named only where the
/// point's leakage exceeds the threshold; elsewhere the excess is in polarization itself.
fn bias_text(flagged: &[Flagged], threshold: f64) -> String {
    if flagged.is_empty() {
        return format!(
            "No run has an ℓ bin more than {OUTLIER_SIGMA}σ off: the reconstructions are \
             consistent with sample variance."
        );
    }
    let list = |keep: &dyn Fn(&Flagged) -> bool| {
        flagged
            .iter()
            .filter(|f| keep(f))
            .map(|f| {
                if f.leakage.is_finite() {
                    format!("{}; leakage {})", f.text, sig(f.leakage, 2))
                } else {
                    format!("{})", f.text)
                }
            })
            .collect::<Vec<_>>()
    };
    let leaky = list(&|f| f.leakage > threshold);
    let clean_pol = list(&|f| f.leakage <= threshold && f.polarization);
    let other = list(&|f| !(f.leakage > threshold || f.leakage <= threshold && f.polarization));
    let mut parts = vec![format!(
        "Spectra with an ℓ bin more than {OUTLIER_SIGMA}σ off are biased beyond what sample \
         variance explains."
    )];
    if !leaky.is_empty() {
        parts.push(format!(
            "Where the point's I → P leakage exceeds the threshold {}, intensity contaminates \
             the polarization: {}.",
            sig(threshold, 3),
            leaky.join("; ")
        ));
    }
    if !clean_pol.is_empty() {
        parts.push(format!(
            "Where the leakage is below it, the excess is in the polarization reconstruction \
             itself with negligible I → P leakage (E → B mixing of the finite kernel, or Q, U \
             columns of the design matrix that do not model the band): {}.",
            clean_pol.join("; ")
        ));
    }
    if !other.is_empty() {
        parts.push(format!(
            "Other biased runs (intensity only, or no leakage recorded): {}.",
            other.join("; ")
        ));
    }
    parts.join(" ")
}

/// Shown range of a relative-error plot, in expected σ: beyond it a point is drawn on the
/// edge, so that one huge error does not flatten the bands and the other spectra.
const CLIP_SIGMA: f64 = 5.0;

/// Clips `plot`'s y range to ±[`CLIP_SIGMA`]·σ when some point lies beyond it; returns
/// the caption's note (empty when nothing is clipped).
fn clip_to_bands(plot: &mut Plot, sigma: &[(f64, f64)]) -> String {
    let max_sigma = sigma.iter().map(|p| p.1).fold(0.0, f64::max);
    let limit = CLIP_SIGMA * max_sigma;
    if limit.is_nan() || limit <= 0.0 {
        return String::new();
    }
    let beyond: Vec<&str> = plot
        .series
        .iter()
        .filter(|s| s.points.iter().any(|p| p.1.abs() > limit))
        .map(|s| s.label.as_str())
        .collect();
    if beyond.is_empty() {
        return String::new();
    }
    let count: usize = plot
        .series
        .iter()
        .map(|s| s.points.iter().filter(|p| p.1.abs() > limit).count())
        .sum();
    let largest = plot
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.1.abs()))
        .fold(0.0, f64::max);
    plot.y_clip = Some((-limit, limit));
    format!(
        " The y axis is clipped to ±{}σ (±{}): {count} point{} of {} lie beyond it (up to {}) \
         and are drawn as triangles on the edge; the table lists their values.",
        sig(CLIP_SIGMA, 2),
        sig(limit, 3),
        if count == 1 { "" } else { "s" },
        beyond.join(", "),
        sig(largest, 3)
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A run whose EE bins are `bias` expected σ off.
    fn run(point: usize, bias: f64) -> Run {
        Run {
            point: point.to_string(),
            reconstruction: "extended".into(),
            config: String::new(),
            leakage: 1e-6,
            spectra: vec![Spectrum {
                name: "EE".into(),
                ell: vec![100.0, 200.0],
                cl_in: vec![1.0, 1.0],
                cl_rec: vec![1.0 + 0.1 * bias, 1.0],
                rel: vec![0.1 * bias, 0.0],
                expected: vec![0.1, 0.1],
                exact: vec![f64::NAN; 2],
            }],
        }
    }

    #[test]
    fn many_runs_draw_an_overview_and_the_most_biased() {
        let few: Vec<Run> = (0..MAX_RUNS_DRAWN).map(|i| run(i, 1.0)).collect();
        assert_eq!(shown_runs(&few).len(), MAX_RUNS_DRAWN);
        // Bias grows with the point id except the first two, the least biased.
        let many: Vec<Run> = (0..12)
            .map(|i| run(i, if i < 4 { 0.5 } else { i as f64 }))
            .collect();
        let shown: Vec<&str> = shown_runs(&many).iter().map(|r| r.point.as_str()).collect();
        assert_eq!(shown, ["4", "5", "6", "7", "8", "9", "10", "11"]);
        let overview = overview_plot(&many);
        assert_eq!(overview.series[0].points.len(), 12);
        assert!((overview.series[0].points[11].1 - 11.0).abs() < 1e-9);
    }

    #[test]
    fn bias_is_blamed_on_intensity_only_where_leakage_is_large() {
        let flagged = [
            Flagged {
                text: "point 1 (monochromatic: EE, BB".into(),
                leakage: 0.03,
                polarization: true,
            },
            Flagged {
                text: "point 2 (extended: BB".into(),
                leakage: 3e-7,
                polarization: true,
            },
        ];
        let text = bias_text(&flagged, 1e-3);
        let (leaky, clean) = text.split_once("Where the leakage is below it").unwrap();
        assert!(leaky.contains("intensity contaminates the polarization: point 1 (monochromatic: EE, BB; leakage 0.03)."));
        assert!(!leaky.contains("point 2"));
        assert!(clean.contains("negligible I → P leakage"));
        assert!(clean.contains("point 2 (extended: BB; leakage 3.0e-7)"));
        assert!(bias_text(&[], 1e-3).starts_with("No run has an ℓ bin"));
    }
}
