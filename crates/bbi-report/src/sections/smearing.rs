//! Smearing penalty: K_sp(ℓ), the bandwidth trade-off (paper Fig. 4), κ1(ℓ) and the
//! ℓ-centroid shift (Fig. 3). Figure numbers follow the order of the paper's LaTeX
//! source: Fig. 3 is κ1 and the ℓ-centroid shift (`fig:lshift-kappa`), Fig. 4 the
//! smearing penalty (`fig:spf`).

use polars::prelude::*;

use super::ell::{self, BandRows, band_stroke, ell_curves};
use super::optimum::{self, NoiseRow, Optimum};
use bbi_results::KernelKind;

use crate::builder::Builder;
use crate::columns as c;
use crate::context::{Fact, Section, Table};
use crate::error::Result;
use crate::format::{pct, sig};
use crate::grid::GridValue;
use crate::group::group_xy;
use crate::plot::{Axis, INK, Plot, Series, Stroke, palette};

/// What the ℓ curves vary.
const FREE: [&str; 2] = [c::BANDWIDTH, c::BANDPASS];
/// Columns of [`BandRows::y`] in the curves.
const K_SP: usize = 0;
const KAPPA1: usize = 1;

/// Title, x label and y label of the figures of ℓ curves.
const KSP_FIGURE: [&str; 3] = [
    "Smearing penalty K_sp(ℓ) per bandwidth",
    "multipole ℓ",
    "K_sp = κ1^(3/2) (noise multiplier)",
];
const KAPPA1_FIGURE: [&str; 3] = ["Effective-beam factor κ1(ℓ) = Ω/Ω_s", "multipole ℓ", "κ1"];
const SHIFT_FIGURE: [&str; 3] = [
    "Shift of the effective ℓ window (refined kernel)",
    "multipole ℓ0 of the baseline",
    "ℓ-centroid shift Δℓ",
];

/// Most beams drawn in the trade-off figure (the summary table lists every one).
const MAX_BEAMS: usize = 5;

pub(super) fn build(b: &mut Builder, s: &mut Section) -> Result<()> {
    let Some(curves) = ell_curves(b, b.points_slice(&FREE)?, &[c::K_SP, c::KAPPA1])? else {
        s.absent = Some(ell::ABSENT.to_string());
        return Ok(());
    };
    if curves.is_empty() {
        s.absent = Some("No completed point has analytic results.".to_string());
        return Ok(());
    }
    let slice = b.slice_text(&FREE);
    let style = style_note(b);
    let ksp = curve_plot(b, &curves, K_SP, KSP_FIGURE);
    b.add_figure(
        s,
        "ksp",
        &ksp,
        format!("Paper Fig. 4 left. One curve per bandwidth b = Δν/ν0.{style} {slice}"),
    )?;

    let noise = optimum::noise_rows(b)?.unwrap_or_default();
    let best = optimum::optima(&noise);
    let beams = shown_beams(b);
    let ref_ell = b.ref_ell.unwrap_or(f64::NAN);
    let trade = tradeoff_plot(b, ref_ell, &noise, &best, &beams);
    let caption = tradeoff_caption(b, &beams);
    b.add_figure_with(
        s,
        "tradeoff",
        &trade,
        caption,
        vec![minima_table(&best, &beams)],
    )?;

    let kappa = curve_plot(b, &curves, KAPPA1, KAPPA1_FIGURE);
    b.add_figure(
        s,
        "kappa1",
        &kappa,
        format!("Paper Fig. 3 right.{style} {slice}"),
    )?;

    let refined = GridValue::Text(KernelKind::Refined.name().to_string());
    let shift_slice = b.slice_text_at(&FREE, Some((c::KERNEL_MODEL, &refined)));
    let shift = shift_curves(b, &refined)?;
    if let Some(shift) = &shift {
        let plot = curve_plot(b, shift, 0, SHIFT_FIGURE);
        b.add_figure(
            s,
            "ell-shift",
            &plot,
            format!("Paper Fig. 3 left, from the refined kernel.{style} {shift_slice}"),
        )?;
    }
    s.reading = reading(b, &curves, ref_ell, &best, shift.is_some());
    s.facts.push(Fact::new("Reference ℓ", sig(ref_ell, 4)));
    Ok(())
}

/// The ℓ-centroid shift of the refined points, `None` when the sweep has none. It is a
/// refined-kernel quantity (0 for kernel_model = approximate): kernel_model's dimension
/// (a zip group, e.g. with beam_frequency_scaling) is held at its value `refined`.
fn shift_curves(b: &Builder, refined: &GridValue) -> Result<Option<BandRows>> {
    if !b
        .grid
        .param(c::KERNEL_MODEL)
        .is_some_and(|p| p.values.contains(refined))
    {
        return Ok(None);
    }
    let points = b
        .points_at(&FREE, Some((c::KERNEL_MODEL, refined)))?
        .filter(
            col(c::KERNEL_MODEL)
                .cast(DataType::String)
                .eq(lit(KernelKind::Refined.name())),
        );
    Ok(ell_curves(b, points, &[c::ELL_CENTROID_SHIFT])?.filter(|rows| !rows.is_empty()))
}

/// The beams drawn in the trade-off figure: all when few, else `MAX_BEAMS` spread evenly
/// over the swept values, the reference beam always among them.
fn shown_beams(b: &Builder) -> Vec<f64> {
    let Some(p) = b.grid.param(c::FWHM_DEG) else {
        return Vec::new();
    };
    let all = p.numbers();
    if all.len() <= MAX_BEAMS {
        return all;
    }
    let step = (all.len() - 1) as f64 / (MAX_BEAMS - 1) as f64;
    let mut shown: Vec<f64> = (0..MAX_BEAMS)
        .map(|k| all[(k as f64 * step).round() as usize])
        .collect();
    if let GridValue::Num(r) = p.reference
        && !shown.contains(&r)
        && let Some(i) = (1..MAX_BEAMS - 1)
            .min_by(|&i, &j| (shown[i] - r).abs().total_cmp(&(shown[j] - r).abs()))
    {
        shown[i] = r;
        shown.sort_by(f64::total_cmp);
    }
    shown
}

/// Column `k` of ℓ curves on linear axes, one curve per (band shape, bandwidth).
fn curve_plot(b: &Builder, rows: &BandRows, k: usize, [title, x, y]: [&str; 3]) -> Plot {
    let mut plot = Plot::new(title, Axis::linear(x), Axis::linear(y));
    plot.series = rows.series(b, k);
    plot
}

/// (0.20/b)·K_sp against b, one curve per shown beam and band shape, minima marked.
fn tradeoff_plot(
    b: &Builder,
    ref_ell: f64,
    noise: &[NoiseRow],
    best: &[Optimum],
    beams: &[f64],
) -> Plot {
    let mut plot = Plot::new(
        format!("Noise term (0.20/b)·K_sp at ℓ = {}", sig(ref_ell, 4)),
        Axis::linear("bandwidth b = Δν/ν0"),
        Axis::linear("(0.20/b)·K_sp (relative to a 20% band)"),
    );
    let drawn: Vec<&NoiseRow> = noise.iter().filter(|r| beams.contains(&r.fwhm)).collect();
    let keys = drawn.iter().map(|r| (r.fwhm.to_bits(), r.bandpass.clone()));
    let bws: Vec<f64> = drawn.iter().map(|r| r.bandwidth).collect();
    let ys: Vec<f64> = drawn.iter().map(|r| r.noise()).collect();
    for ((fwhm_bits, bp), pts) in group_xy(keys, &bws, &ys) {
        let fwhm = f64::from_bits(fwhm_bits);
        let rank = beams.iter().position(|x| *x == fwhm).unwrap_or(0);
        plot.series.push(
            Series::line(
                format!("FWHM {}° {bp}", sig(fwhm, 3)),
                palette(rank),
                band_stroke(b, &bp),
                pts,
            )
            .with_markers(3),
        );
    }
    plot.series.push(
        Series::line(
            "minimum",
            INK,
            Stroke::None,
            shown(best, beams)
                .map(|o| (o.row.bandwidth, o.row.noise()))
                .collect(),
        )
        .with_markers(6)
        .untabulated(),
    );
    plot
}

/// The optima of the beams drawn.
fn shown<'o, 'r>(
    best: &'o [Optimum<'r>],
    beams: &'o [f64],
) -> impl Iterator<Item = &'o Optimum<'r>> {
    best.iter().filter(|o| beams.contains(&o.row.fwhm))
}

fn minima_table(best: &[Optimum], beams: &[f64]) -> Table {
    let mut t = Table::new(
        "Minimum of each curve",
        &["curve", "b* (optimal bandwidth)", "(0.20/b*)·K_sp", "note"],
    );
    t.rows = shown(best, beams)
        .map(|o| {
            vec![
                format!("FWHM {}° {}", sig(o.row.fwhm, 3), o.row.bandpass),
                pct(o.row.bandwidth),
                sig(o.row.noise(), 4),
                if o.at_edge {
                    "edge of the swept range".to_string()
                } else {
                    String::new()
                },
            ]
        })
        .collect();
    t
}

fn tradeoff_caption(b: &Builder, beams: &[f64]) -> String {
    let all_beams = b.grid.param(c::FWHM_DEG).map_or(0, |p| p.values.len());
    let beams_note = if beams.len() < all_beams {
        format!(
            " Showing {} of the {all_beams} beams swept; the summary table lists the optimum of each.",
            beams.len()
        )
    } else {
        String::new()
    };
    format!(
        "Paper Fig. 4 right. Wider bands lower the photon noise as 1/b but smear more (K_sp); \
         black dots mark the minimum of each curve.{beams_note} {}",
        b.slice_text(&optimum::FREE)
    )
}

/// " Dashed: Gaussian bands; solid: top-hat bands." when both shapes were swept.
fn style_note(b: &Builder) -> &'static str {
    if ell::several_shapes(b) {
        " Dashed: Gaussian bands; solid: top-hat bands."
    } else {
        ""
    }
}

/// The reading: numbers straight from the tables.
fn reading(b: &Builder, curves: &BandRows, ref_ell: f64, best: &[Optimum], shift: bool) -> String {
    let k_sp = &curves.y[K_SP];
    let worst = (0..curves.len())
        .filter(|&i| k_sp[i].is_finite())
        .max_by(|&i, &j| k_sp[i].total_cmp(&k_sp[j]));
    let mut reading = vec![String::from(
        "K_sp says by how much bandwidth smearing multiplies the noise of a power-spectrum \
         estimate compared with a monochromatic instrument of the same sensitivity (1 = no loss).",
    )];
    if let Some(i) = worst {
        reading.push(format!(
            "It grows with multipole and with bandwidth; the worst case in this sweep is K_sp = {} \
             for a {} {} band at ℓ = {}.",
            sig(k_sp[i], 4),
            pct(curves.bandwidth[i]),
            curves.bandpass[i],
            sig(curves.x[i], 4)
        ));
    }
    if !best.is_empty() {
        reading.push(
            format!(
                "Wider bands collect more photons (noise ∝ 0.20/b) but smear more; the product \
             (0.20/b)·K_sp at ℓ = {} is lowest at {}. {}",
                sig(ref_ell, 4),
                optimum::optima_text(b, best),
                optimum::edge_text(best)
            )
            .trim_end()
            .to_string(),
        );
    }
    let shift_note = if shift {
        "the refined kernel (black-body weighting across the band) moves the multipole each \
         baseline actually measures by the plotted Δℓ."
    } else {
        "the ℓ-centroid shift (paper Fig. 3 left) needs points with kernel_model = \"refined\", \
         which this sweep does not have."
    };
    reading.push(format!(
        "κ1 is the same effect seen as a loss of effective beam area, and {shift_note}"
    ));
    reading.join(" ")
}
