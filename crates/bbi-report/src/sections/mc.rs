//! Section 6: Monte-Carlo validation, reconstructed vs input spectra and relative errors
//! with the sample-variance bands (paper Figs. 5–7), for every MC point.

use polars::prelude::*;

use super::{Builder, group_indices};
use crate::columns as c;
use crate::context::{Fact, Section, Table};
use crate::dataset::{TableKind, num};
use crate::error::Result;
use crate::format::sig;
use crate::plot::{Axis, Band, Plot, Series, Stroke, palette};

/// A bin this many expected σ off is a bias, not sample variance (p ≈ 6e-5 per bin).
const OUTLIER_SIGMA: f64 = 4.0;

pub(crate) fn section(b: &mut Builder) -> Result<Section> {
    const TITLE: &str = "Monte-Carlo validation";
    let axes: Vec<String> = b.axes().map(|p| p.name.clone()).collect();
    let keep: Vec<&str> = axes.iter().map(String::as_str).collect();
    let has_leakage =
        b.ds.columns(TableKind::Points)?
            .iter()
            .any(|n| n == c::LEAKAGE);
    let mut joined_cols = keep.clone();
    if has_leakage {
        joined_cols.push(c::LEAKAGE);
    }
    let Some(lf) = b.joined_with(TableKind::McSpectra, b.ok_points()?, &joined_cols)? else {
        return Ok(Section::absent(
            6,
            "mc",
            TITLE,
            "No Monte-Carlo spectra in this dataset (the sweep did not run the mc stage).",
        ));
    };
    let df = b.collect(
        TableKind::McSpectra,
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
    let mut s = Section::new(6, "mc", TITLE);
    if df.height() == 0 {
        s.absent = Some("No completed point has Monte-Carlo spectra.".into());
        return Ok(s);
    }
    let t = TableKind::McSpectra;
    let id = b.strs(t, &df, c::POINT_ID)?;
    let recon = b.strs(t, &df, c::RECONSTRUCTION)?;
    let spectrum = b.strs(t, &df, c::SPECTRUM)?;
    let ell = b.f64s(t, &df, c::ELL)?;
    let cl_in = b.f64s(t, &df, c::CL_IN)?;
    let cl_rec = b.f64s(t, &df, c::CL_REC)?;
    let rel = b.f64s(t, &df, c::REL_ERR)?;
    let expected = b.f64s(t, &df, c::REL_ERR_EXPECTED)?;
    let leakage = if has_leakage {
        b.f64s(t, &df, c::LEAKAGE)?
    } else {
        vec![f64::NAN; df.height()]
    };
    let threshold = b.opts.leakage_threshold;
    // Describe each run by the swept parameters that differ between MC runs.
    let mut varying: Vec<(&str, Vec<String>)> = Vec::new();
    for k in &keep {
        let values = b.strs(t, &df, k)?;
        if values.iter().any(|v| *v != values[0]) {
            varying.push((k, values));
        }
    }

    let mut summary = Table::new(
        "Relative errors per point and spectrum, in units of the expected 1σ scatter",
        &[
            "point",
            "configuration",
            "reconstruction",
            "spectrum",
            "max |rel. error|/σ",
            "ℓ bins within 2σ",
        ],
    );
    let mut flagged = Vec::new();
    let runs = group_indices((0..df.height()).map(|i| (id[i].clone(), recon[i].clone())));
    for ((pid, rec), rows) in &runs {
        let first = rows[0];
        let config = varying
            .iter()
            .map(|(k, v)| format!("{k} = {}", v[first]))
            .collect::<Vec<_>>()
            .join(", ");
        let mut spectra: Vec<(String, Vec<usize>)> =
            group_indices(rows.iter().map(|&i| spectrum[i].clone()))
                .into_iter()
                .map(|(name, local)| (name, local.into_iter().map(|j| rows[j]).collect()))
                .collect();
        spectra.sort_by_key(|(name, _)| spectrum_rank(name));
        let positive = rows.iter().all(|&i| cl_in[i] > 0.0 && cl_rec[i] > 0.0);
        let mut cls = Plot::new(
            format!("Point {pid} ({rec}): input and reconstructed spectra"),
            Axis::linear("multipole ℓ"),
            if positive {
                Axis::log("C_ℓ (μK²)")
            } else {
                Axis::linear("C_ℓ (μK²)")
            },
        );
        let mut errs = Plot::new(
            format!("Point {pid} ({rec}): relative error"),
            Axis::linear("multipole ℓ"),
            Axis::linear("(Ĉ_ℓ − C_ℓ) / C_ℓ"),
        );
        let mut biased = Vec::new();
        for (k, (name, idx)) in spectra.iter().enumerate() {
            let color = palette(k);
            cls.series.push(Series::line(
                format!("{name} input"),
                color,
                Stroke::Solid,
                idx.iter().map(|&i| (ell[i], cl_in[i])).collect(),
            ));
            cls.series.push(
                Series::line(
                    format!("{name} reconstructed"),
                    color,
                    Stroke::None,
                    idx.iter().map(|&i| (ell[i], cl_rec[i])).collect(),
                )
                .with_markers(4),
            );
            errs.series.push(
                Series::line(
                    name.clone(),
                    color,
                    Stroke::Dotted,
                    idx.iter().map(|&i| (ell[i], rel[i])).collect(),
                )
                .with_markers(4),
            );
            let ratios: Vec<f64> = idx.iter().map(|&i| rel[i].abs() / expected[i]).collect();
            let max = ratios.iter().copied().fold(0.0, f64::max);
            let within = ratios.iter().filter(|r| **r <= 2.0).count();
            if max > OUTLIER_SIGMA {
                biased.push(name.clone());
            }
            summary.rows.push(vec![
                pid.clone(),
                config.clone(),
                rec.clone(),
                name.clone(),
                sig(max, 3),
                format!("{within}/{}", ratios.len()),
            ]);
        }
        if !biased.is_empty() {
            flagged.push(Flagged {
                text: format!("point {pid} ({rec}: {}", biased.join(", ")),
                leakage: leakage[first],
                polarization: biased.iter().any(|n| n != "TT"),
            });
        }
        // σ per ℓ: the expected scatter of the first spectrum (1/√N_maps, the same for all).
        let sigma: Vec<(f64, f64)> = spectra
            .first()
            .map(|(_, idx)| idx.iter().map(|&i| (ell[i], expected[i])).collect())
            .unwrap_or_default();
        errs.bands.push(Band {
            label: "±2σ".into(),
            color: palette(5),
            points: sigma.iter().map(|&(l, e)| (l, -2.0 * e, 2.0 * e)).collect(),
        });
        errs.bands.push(Band {
            label: "±1σ".into(),
            color: palette(4),
            points: sigma.iter().map(|&(l, e)| (l, -e, e)).collect(),
        });
        let config_note = if config.is_empty() {
            String::new()
        } else {
            format!(" {config}.")
        };
        let clip_note = clip_to_bands(&mut errs, &sigma);
        let slug = format!("p{pid}-{rec}");
        b.add_figure(
            &mut s,
            &format!("{slug}-spectra"),
            &cls,
            format!("Lines: input spectra; dots: Monte-Carlo reconstruction.{config_note}"),
        )?;
        b.add_figure(
            &mut s,
            &format!("{slug}-relerr"),
            &errs,
            format!(
                "Green and yellow bands: expected 1σ and 2σ sample-variance scatter.{clip_note}\
                 {config_note}"
            ),
        )?;
    }
    s.facts.push(Fact::new(
        "Monte-Carlo runs (point × reconstruction)",
        runs.len(),
    ));
    s.reading = format!(
        "Each Monte-Carlo point simulates skies, observes them with the bolometric \
         interferometer, reconstructs the visibilities and re-estimates the power spectra. A \
         faithful instrument and reconstruction give relative errors that scatter inside the \
         green band (1σ, set by the finite number of simulated skies) and leave the yellow band \
         (2σ) rarely. {}",
        bias_text(&flagged, threshold)
    );
    s.tables.push(summary);
    Ok(s)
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
