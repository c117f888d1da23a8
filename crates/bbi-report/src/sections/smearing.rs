//! Sections 2–4: smearing penalty (paper Figs. 3–4), kernels (Fig. 2), sub-band inefficiency.
//! Figure numbers follow the order of the paper's LaTeX source: Fig. 3 is κ1 and the
//! ℓ-centroid shift (`fig:lshift-kappa`), Fig. 4 the smearing penalty (`fig:spf`).

use polars::prelude::*;

use super::{Builder, GridValue, group_xy, nearest};
use crate::columns as c;
use crate::context::{Fact, Section, Table};
use crate::dataset::{TableKind, near, num};
use crate::error::Result;
use crate::format::{pct, sig};
use crate::plot::{Axis, HLine, INK, Plot, Rgb, Series, Stroke, palette};

/// Gaussian bands dashed, top-hat solid (the paper's Fig. 3 convention); solid when only
/// one band shape was swept.
fn band_stroke(b: &Builder, bandpass: &str) -> Stroke {
    let shapes = b.param(c::BANDPASS).map_or(1, |p| p.values.len());
    if shapes > 1 && bandpass == "gaussian" {
        Stroke::Dashed
    } else {
        Stroke::Solid
    }
}

/// Colour of a value of a numeric parameter: its rank among the swept values.
fn value_color(b: &Builder, param: &str, value: f64) -> Rgb {
    let rank = b.param(param).map_or(0, |p| {
        p.values
            .iter()
            .position(|v| *v == GridValue::Num(value))
            .unwrap_or(0)
    });
    palette(rank)
}

/// (0.20/b)·K_sp at the reference ℓ, one row per (beam, band shape, bandwidth).
pub(crate) struct NoiseRow {
    pub fwhm: f64,
    pub bandpass: String,
    pub bandwidth: f64,
    pub k_sp: f64,
}

impl NoiseRow {
    /// The noise term of eq. sensfinal relative to a 20% band: (0.20/b)·K_sp.
    pub fn noise(&self) -> f64 {
        0.20 / self.bandwidth * self.k_sp
    }
}

const NOISE_FREE: [&str; 3] = [c::FWHM_DEG, c::BANDPASS, c::BANDWIDTH];

pub(crate) fn noise_rows(b: &Builder) -> Result<Option<Vec<NoiseRow>>> {
    let Some(ell) = b.ref_ell else {
        return Ok(None);
    };
    let Some(df) = at_ell(b, &NOISE_FREE, ell, c::K_SP)? else {
        return Ok(None);
    };
    let fwhm = b.f64s(TableKind::Ell, &df, c::FWHM_DEG)?;
    let bandpass = b.strs(TableKind::Ell, &df, c::BANDPASS)?;
    let bandwidth = b.f64s(TableKind::Ell, &df, c::BANDWIDTH)?;
    let k_sp = b.f64s(TableKind::Ell, &df, c::K_SP)?;
    Ok(Some(
        (0..df.height())
            .map(|i| NoiseRow {
                fwhm: fwhm[i],
                bandpass: bandpass[i].clone(),
                bandwidth: bandwidth[i],
                k_sp: k_sp[i],
            })
            .collect(),
    ))
}

/// Means of `value` per combination of the `free` parameters (sorted by them) at the
/// grid multipole `ell`; the other swept parameters at their reference values.
fn at_ell(b: &Builder, free: &[&str], ell: f64, value: &str) -> Result<Option<DataFrame>> {
    let Some(lf) = b.joined(TableKind::Ell, free, free)? else {
        return Ok(None);
    };
    let keys: Vec<Expr> = free.iter().map(|k| col(*k)).collect();
    let query = lf
        .filter(near(c::ELL, ell))
        .group_by(keys)
        .agg([num(value).mean()])
        .sort(free.to_vec(), SortMultipleOptions::default());
    Ok(Some(b.collect(TableKind::Ell, query)?))
}

/// The bandwidth that minimizes the noise term, per (beam, band shape).
pub(crate) struct Optimum<'r> {
    pub row: &'r NoiseRow,
    /// The optimum is the smallest or largest bandwidth swept: the true one may lie outside.
    pub at_edge: bool,
}

pub(crate) fn optima(rows: &[NoiseRow]) -> Vec<Optimum<'_>> {
    let mut groups: Vec<Vec<&NoiseRow>> = Vec::new();
    for r in rows {
        match groups
            .iter_mut()
            .find(|g| g[0].fwhm == r.fwhm && g[0].bandpass == r.bandpass)
        {
            Some(g) => g.push(r),
            None => groups.push(vec![r]),
        }
    }
    groups
        .into_iter()
        .filter_map(|members| {
            let best = members
                .iter()
                .copied()
                .filter(|r| r.noise().is_finite())
                .min_by(|a, b| a.noise().total_cmp(&b.noise()))?;
            let (lo, hi) = members
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), r| {
                    (lo.min(r.bandwidth), hi.max(r.bandwidth))
                });
            Some(Optimum {
                row: best,
                at_edge: members.len() < 3 || best.bandwidth == lo || best.bandwidth == hi,
            })
        })
        .collect()
}

/// Whether a row is at the reference beam and band shape (or those were not swept).
fn is_reference(b: &Builder, fwhm: f64, bandpass: &str) -> bool {
    let at = |name: &str, v: &GridValue| b.param(name).is_none_or(|p| p.reference == *v);
    at(c::FWHM_DEG, &GridValue::Num(fwhm)) && at(c::BANDPASS, &GridValue::Text(bandpass.into()))
}

/// The optima in words: each one when there are few, else their range and the one of
/// the reference beam (the tables list every case).
pub(crate) fn optima_text(b: &Builder, best: &[Optimum]) -> String {
    let one = |o: &Optimum| {
        format!(
            "{} for the {}° beam with a {} band{}",
            pct(o.row.bandwidth),
            sig(o.row.fwhm, 3),
            o.row.bandpass,
            if o.at_edge {
                " (edge of the swept range)"
            } else {
                ""
            }
        )
    };
    if best.len() <= 4 {
        return best.iter().map(one).collect::<Vec<_>>().join(", ");
    }
    let (lo, hi) = best
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), o| {
            (lo.min(o.row.bandwidth), hi.max(o.row.bandwidth))
        });
    let reference = best
        .iter()
        .find(|o| is_reference(b, o.row.fwhm, &o.row.bandpass))
        .map_or_else(String::new, |o| format!("; it is {}", one(o)));
    format!(
        "a bandwidth between {} and {} depending on the beam and band shape (every case in \
         the summary table){reference}",
        pct(lo),
        pct(hi)
    )
}

/// The optima at an edge of the swept bandwidth range, in words ("" when none is): there
/// the true optimum may lie outside the range.
pub(crate) fn edge_text(best: &[Optimum]) -> String {
    let (lo, hi) = best
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), o| {
            (lo.min(o.row.bandwidth), hi.max(o.row.bandwidth))
        });
    let at = |edge: f64| {
        best.iter()
            .filter(|o| o.at_edge && o.row.bandwidth == edge)
            .count()
    };
    let mut all_beams: Vec<f64> = best.iter().map(|o| o.row.fwhm).collect();
    all_beams.sort_by(f64::total_cmp);
    all_beams.dedup();
    // "the 7–12° beams" when the beams at the edge are a run of the swept ones.
    let beams = |edge: f64| {
        let mut at_edge: Vec<f64> = best
            .iter()
            .filter(|o| o.at_edge && o.row.bandwidth == edge)
            .map(|o| o.row.fwhm)
            .collect();
        at_edge.sort_by(f64::total_cmp);
        at_edge.dedup();
        let first = all_beams.iter().position(|f| *f == at_edge[0]).unwrap_or(0);
        let run = all_beams.get(first..first + at_edge.len()) == Some(&at_edge[..]);
        match at_edge.as_slice() {
            [one] => format!("the {}° beam", sig(*one, 3)),
            [lo, .., hi] if run => format!("the {}–{}° beams", sig(*lo, 3), sig(*hi, 3)),
            many => format!(
                "the {}° beams",
                many.iter()
                    .map(|f| sig(*f, 3))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        }
    };
    let describe = |n: usize, edge: f64, side: &str, beyond: &str| {
        let of = if n == best.len() {
            if n == 1 {
                "The optimum".to_string()
            } else {
                format!("All {n} optima")
            }
        } else {
            format!("{n} of the {} optima", best.len())
        };
        format!(
            "{of} ({}) {} at the {side} edge of the swept bandwidths ({}): the true optimum \
             may be {beyond}, outside the swept range.",
            beams(edge),
            if n == 1 { "sits" } else { "sit" },
            pct(edge)
        )
    };
    let mut parts = Vec::new();
    let (n_hi, n_lo) = (at(hi), if lo < hi { at(lo) } else { 0 });
    if n_hi > 0 {
        parts.push(describe(n_hi, hi, "upper", "wider"));
    }
    if n_lo > 0 {
        parts.push(describe(n_lo, lo, "lower", "narrower"));
    }
    parts.join(" ")
}

/// Most beams drawn in the trade-off figure (the summary table lists every one).
const MAX_BEAMS: usize = 5;

/// The beams drawn in the trade-off figure: all when few, else `MAX_BEAMS` spread evenly
/// over the swept values, the reference beam always among them.
fn shown_beams(b: &Builder) -> Vec<f64> {
    let Some(p) = b.param(c::FWHM_DEG) else {
        return Vec::new();
    };
    let all: Vec<f64> = p
        .values
        .iter()
        .filter_map(|v| match v {
            GridValue::Num(x) => Some(*x),
            GridValue::Text(_) => None,
        })
        .collect();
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

/// K_sp of one (beam FWHM in deg, band shape).
pub(crate) type KspRow = (f64, String, f64);

/// K_sp at the reference bandwidth for each (beam, band shape), at the ℓ of the grid
/// nearest to `ell`. Returns the ℓ used and the rows.
pub(crate) fn ksp_at(b: &Builder, ell: f64) -> Result<Option<(f64, Vec<KspRow>)>> {
    let Some(used) = nearest(&b.ells, ell) else {
        return Ok(None);
    };
    let Some(df) = at_ell(b, &[c::FWHM_DEG, c::BANDPASS], used, c::K_SP)? else {
        return Ok(None);
    };
    let fwhm = b.f64s(TableKind::Ell, &df, c::FWHM_DEG)?;
    let bandpass = b.strs(TableKind::Ell, &df, c::BANDPASS)?;
    let k_sp = b.f64s(TableKind::Ell, &df, c::K_SP)?;
    let rows = (0..df.height())
        .map(|i| (fwhm[i], bandpass[i].clone(), k_sp[i]))
        .collect();
    Ok(Some((used, rows)))
}

/// Per (bandpass, bandwidth, ℓ) means of `columns` over the given points.
fn ell_curves(b: &Builder, points: LazyFrame, columns: &[&str]) -> Result<Option<DataFrame>> {
    let Some(lf) = b.joined_with(TableKind::Ell, points, &[c::BANDWIDTH, c::BANDPASS])? else {
        return Ok(None);
    };
    let df = b.collect(
        TableKind::Ell,
        lf.group_by([col(c::BANDPASS), num(c::BANDWIDTH), num(c::ELL)])
            .agg(columns.iter().map(|n| num(n).mean()).collect::<Vec<_>>())
            .sort(
                [c::BANDPASS, c::BANDWIDTH, c::ELL],
                SortMultipleOptions::default(),
            ),
    )?;
    Ok(Some(df))
}

/// One series per (bandpass, bandwidth) of an [`ell_curves`] frame.
fn curve_series(b: &Builder, df: &DataFrame, column: &str) -> Result<Vec<Series>> {
    let bandpass = b.strs(TableKind::Ell, df, c::BANDPASS)?;
    let bandwidth = b.f64s(TableKind::Ell, df, c::BANDWIDTH)?;
    let ell = b.f64s(TableKind::Ell, df, c::ELL)?;
    let y = b.f64s(TableKind::Ell, df, column)?;
    let keys = bandpass
        .iter()
        .zip(&bandwidth)
        .map(|(bp, bw)| (bp.clone(), bw.to_bits()));
    Ok(group_xy(keys, &ell, &y)
        .into_iter()
        .map(|((bp, bits), pts)| {
            let bw = f64::from_bits(bits);
            Series::line(
                format!("{} {bp}", pct(bw)),
                value_color(b, c::BANDWIDTH, bw),
                band_stroke(b, &bp),
                pts,
            )
        })
        .collect())
}

/// Section 2: K_sp(ℓ), the bandwidth trade-off, κ1(ℓ) and the ℓ-centroid shift.
pub(crate) fn smearing(b: &mut Builder) -> Result<Section> {
    const TITLE: &str = "Smearing penalty";
    let free = [c::BANDWIDTH, c::BANDPASS];
    let Some(df) = ell_curves(b, b.points_slice(&free)?, &[c::K_SP, c::KAPPA1])? else {
        return Ok(Section::absent(
            2,
            "smearing",
            TITLE,
            "No analytic results (ell.parquet absent).",
        ));
    };
    let mut s = Section::new(2, "smearing", TITLE);
    if df.height() == 0 {
        s.absent = Some("No completed point has analytic results.".to_string());
        return Ok(s);
    }
    let bandpass = b.strs(TableKind::Ell, &df, c::BANDPASS)?;
    let bandwidth = b.f64s(TableKind::Ell, &df, c::BANDWIDTH)?;
    let ell = b.f64s(TableKind::Ell, &df, c::ELL)?;
    let slice = b.slice_text(&free);
    let style_note = if b.param(c::BANDPASS).is_some_and(|p| p.values.len() > 1) {
        " Dashed: Gaussian bands; solid: top-hat bands."
    } else {
        ""
    };

    let mut ksp = Plot::new(
        "Smearing penalty K_sp(ℓ) per bandwidth",
        Axis::linear("multipole ℓ"),
        Axis::linear("K_sp = κ1^(3/2) (noise multiplier)"),
    );
    ksp.series = curve_series(b, &df, c::K_SP)?;
    b.add_figure(
        &mut s,
        "ksp",
        &ksp,
        format!("Paper Fig. 4 left. One curve per bandwidth b = Δν/ν0.{style_note} {slice}"),
    )?;

    let noise = noise_rows(b)?.unwrap_or_default();
    let best = optima(&noise);
    let ref_ell = b.ref_ell.unwrap_or(f64::NAN);
    let mut trade = Plot::new(
        format!("Noise term (0.20/b)·K_sp at ℓ = {}", sig(ref_ell, 4)),
        Axis::linear("bandwidth b = Δν/ν0"),
        Axis::linear("(0.20/b)·K_sp (relative to a 20% band)"),
    );
    let beams = shown_beams(b);
    let drawn: Vec<&NoiseRow> = noise.iter().filter(|r| beams.contains(&r.fwhm)).collect();
    let noise_keys = drawn.iter().map(|r| (r.fwhm.to_bits(), r.bandpass.clone()));
    let bws: Vec<f64> = drawn.iter().map(|r| r.bandwidth).collect();
    let ys: Vec<f64> = drawn.iter().map(|r| r.noise()).collect();
    for ((fwhm_bits, bp), pts) in group_xy(noise_keys, &bws, &ys) {
        let fwhm = f64::from_bits(fwhm_bits);
        let rank = beams.iter().position(|x| *x == fwhm).unwrap_or(0);
        trade.series.push(
            Series::line(
                format!("FWHM {}° {bp}", sig(fwhm, 3)),
                palette(rank),
                band_stroke(b, &bp),
                pts,
            )
            .with_markers(3),
        );
    }
    trade.series.push(
        Series::line(
            "minimum",
            INK,
            Stroke::None,
            best.iter()
                .filter(|o| beams.contains(&o.row.fwhm))
                .map(|o| (o.row.bandwidth, o.row.noise()))
                .collect(),
        )
        .with_markers(6)
        .untabulated(),
    );
    let mut minima = Table::new(
        "Minimum of each curve",
        &["curve", "b* (optimal bandwidth)", "(0.20/b*)·K_sp", "note"],
    );
    minima.rows = best
        .iter()
        .filter(|o| beams.contains(&o.row.fwhm))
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
    let all_beams = b.param(c::FWHM_DEG).map_or(0, |p| p.values.len());
    let beams_note = if beams.len() < all_beams {
        format!(
            " Showing {} of the {all_beams} beams swept; the summary table lists the optimum of each.",
            beams.len()
        )
    } else {
        String::new()
    };
    b.add_figure_with(
        &mut s,
        "tradeoff",
        &trade,
        format!(
            "Paper Fig. 4 right. Wider bands lower the photon noise as 1/b but smear more (K_sp); \
             black dots mark the minimum of each curve.{beams_note} {}",
            b.slice_text(&NOISE_FREE)
        ),
        vec![minima],
    )?;

    let mut kappa = Plot::new(
        "Effective-beam factor κ1(ℓ) = Ω/Ω_s",
        Axis::linear("multipole ℓ"),
        Axis::linear("κ1"),
    );
    kappa.series = curve_series(b, &df, c::KAPPA1)?;
    b.add_figure(
        &mut s,
        "kappa1",
        &kappa,
        format!("Paper Fig. 3 right.{style_note} {slice}"),
    )?;

    // The centroid shift is a refined-kernel quantity (0 for kernel_model = approximate):
    // read it from the refined points, holding kernel_model's dimension (a zip group, e.g.
    // with beam_frequency_scaling) at its value `refined`.
    let refined = GridValue::Text("refined".to_string());
    let shift_df = if b
        .param(c::KERNEL_MODEL)
        .is_some_and(|p| p.values.contains(&refined))
    {
        let pin = Some((c::KERNEL_MODEL, &refined));
        let points = b.points_at(&free, pin)?.filter(
            col(c::KERNEL_MODEL)
                .cast(DataType::String)
                .eq(lit("refined")),
        );
        ell_curves(b, points, &[c::ELL_CENTROID_SHIFT])?
    } else {
        None
    };
    let shift_slice = b.slice_text_at(&free, Some((c::KERNEL_MODEL, &refined)));
    let shift_note = if let Some(shift_df) = shift_df.filter(|d| d.height() > 0) {
        let mut shift = Plot::new(
            "Shift of the effective ℓ window (refined kernel)",
            Axis::linear("multipole ℓ0 of the baseline"),
            Axis::linear("ℓ-centroid shift Δℓ"),
        );
        shift.series = curve_series(b, &shift_df, c::ELL_CENTROID_SHIFT)?;
        b.add_figure(
            &mut s,
            "ell-shift",
            &shift,
            format!("Paper Fig. 3 left, from the refined kernel.{style_note} {shift_slice}"),
        )?;
        "the refined kernel (black-body weighting across the band) moves the multipole each \
         baseline actually measures by the plotted Δℓ."
    } else {
        "the ℓ-centroid shift (paper Fig. 3 left) needs points with kernel_model = \"refined\", \
         which this sweep does not have."
    };

    // Reading: numbers straight from the tables.
    let k_sp = b.f64s(TableKind::Ell, &df, c::K_SP)?;
    let worst = (0..df.height())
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
            pct(bandwidth[i]),
            bandpass[i],
            sig(ell[i], 4)
        ));
    }
    if !best.is_empty() {
        reading.push(
            format!(
                "Wider bands collect more photons (noise ∝ 0.20/b) but smear more; the product \
             (0.20/b)·K_sp at ℓ = {} is lowest at {}. {}",
                sig(ref_ell, 4),
                optima_text(b, &best),
                edge_text(&best)
            )
            .trim_end()
            .to_string(),
        );
    }
    reading.push(format!(
        "κ1 is the same effect seen as a loss of effective beam area, and {shift_note}"
    ));
    s.reading = reading.join(" ");
    s.facts.push(Fact::new("Reference ℓ", sig(ref_ell, 4)));
    Ok(s)
}

/// Section 3: longitudinal kernel profiles (paper Fig. 2).
pub(crate) fn kernels(b: &mut Builder) -> Result<Section> {
    const TITLE: &str = "Kernels";
    let free = [c::BANDPASS];
    let Some(lf) = b.joined(TableKind::Kernels, &free, &free)? else {
        return Ok(Section::absent(
            3,
            "kernels",
            TITLE,
            "No kernel profiles (kernels.parquet absent).",
        ));
    };
    let df = b.collect(
        TableKind::Kernels,
        lf.group_by([
            col(c::BANDPASS),
            num(c::ELL0),
            col(c::KERNEL),
            num(c::W_OVER_U0),
        ])
        .agg([num(c::VALUE).mean()])
        .sort(
            [c::BANDPASS, c::ELL0, c::KERNEL, c::W_OVER_U0],
            SortMultipleOptions::default(),
        ),
    )?;
    let mut s = Section::new(3, "kernels", TITLE);
    if df.height() == 0 {
        s.absent =
            Some("No completed point at the reference configuration has kernel profiles.".into());
        return Ok(s);
    }
    let bandpass = b.strs(TableKind::Kernels, &df, c::BANDPASS)?;
    let ell0 = b.f64s(TableKind::Kernels, &df, c::ELL0)?;
    let kernel = b.strs(TableKind::Kernels, &df, c::KERNEL)?;
    let w = b.f64s(TableKind::Kernels, &df, c::W_OVER_U0)?;
    let value = b.f64s(TableKind::Kernels, &df, c::VALUE)?;
    let mut ell0s: Vec<f64> = ell0.clone();
    ell0s.sort_by(f64::total_cmp);
    ell0s.dedup();
    let keys =
        (0..df.height()).map(|i| (bandpass[i].clone(), ell0[i].to_bits(), kernel[i].clone()));
    let curves = group_xy(keys, &w, &value);
    let mut shapes: Vec<&str> = bandpass.iter().map(String::as_str).collect();
    shapes.dedup();
    let mut notes = Vec::new();
    for shape in shapes {
        let mut plot = Plot::new(
            format!("Kernel profiles along u0, {shape} band"),
            Axis::linear("w/u0 (position along the baseline direction)"),
            Axis::linear("β̃ (normalized to the monochromatic peak)"),
        );
        let mut mono_listed = false;
        for ((bp, bits, kind), pts) in curves.iter().filter(|(k, _)| k.0 == shape) {
            let e0 = f64::from_bits(*bits);
            let rank = ell0s.iter().position(|x| *x == e0).unwrap_or(0);
            let (color, stroke) = match kind.as_str() {
                "monochromatic" => (INK, Stroke::Solid),
                "refined" => (palette(rank), Stroke::Dotted),
                _ => (palette(rank), Stroke::Solid),
            };
            let label = format!("ℓ0 = {} {kind}", sig(e0, 4));
            let legend = if kind == "monochromatic" {
                // One black legend entry for all the monochromatic curves.
                (!mono_listed).then(|| "monochromatic".to_string())
            } else {
                Some(label.clone())
            };
            mono_listed |= kind == "monochromatic";
            plot.series
                .push(Series::line(label, color, stroke, pts.clone()).with_legend(legend));
            if kind == "approximate" {
                let peak = pts.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
                notes.push(format!("{} at ℓ0 = {} ({bp})", sig(peak, 3), sig(e0, 4)));
            }
        }
        b.add_figure(
            &mut s,
            &format!("kernel-{shape}"),
            &plot,
            format!(
                "Paper Fig. 2. Black: monochromatic kernel; solid colour: approximate broadband \
                 kernel; dotted: refined kernel. Each point's profiles hold all three kernels, whatever \
                 its kernel_model (which selects only the kernel of the ℓ quantities of \
                 sections 2 and 4). {}",
                b.slice_text(&free)
            ),
        )?;
    }
    s.reading = format!(
        "Each baseline does not measure the sky at a single point of the uv plane but averages \
         it over a kernel. Without bandwidth the kernel is the Fourier transform of the beam \
         (black). With a broad band, each frequency sees the baseline at a different length, so \
         the kernel stretches along the baseline direction and its peak drops: the approximate \
         broadband peak is {}. Wider kernels mix neighbouring multipoles, which is the origin of \
         the smearing penalty of section 2. Where the dotted refined curves sit on the solid ones, \
         the simpler approximate kernel is adequate.",
        notes.join(", ")
    );
    Ok(s)
}

/// Section 4: sub-band inefficiency K_sp^SB/K_sp vs n_subbands at the reference ℓ.
pub(crate) fn subbands(b: &mut Builder) -> Result<Section> {
    const TITLE: &str = "Sub-band inefficiency";
    let free = [c::BANDWIDTH, c::BANDPASS, c::N_SUBBANDS];
    let Some(ell) = b.ref_ell else {
        return Ok(Section::absent(
            4,
            "subbands",
            TITLE,
            "No analytic results (ell.parquet absent).",
        ));
    };
    if b.param(c::N_SUBBANDS).is_none_or(|p| p.values.len() < 2) {
        return Ok(Section::absent(
            4,
            "subbands",
            TITLE,
            "Only one number of sub-bands was swept; the inefficiency needs several.",
        ));
    }
    let Some(df) = at_ell(b, &free, ell, c::SUBBAND_INEFFICIENCY)? else {
        return Ok(Section::absent(
            4,
            "subbands",
            TITLE,
            "No analytic results (ell.parquet absent).",
        ));
    };
    let bandpass = b.strs(TableKind::Ell, &df, c::BANDPASS)?;
    let bandwidth = b.f64s(TableKind::Ell, &df, c::BANDWIDTH)?;
    let n = b.f64s(TableKind::Ell, &df, c::N_SUBBANDS)?;
    let ineff = b.f64s(TableKind::Ell, &df, c::SUBBAND_INEFFICIENCY)?;
    let mut s = Section::new(4, "subbands", TITLE);
    let mut plot = Plot::new(
        format!("Sub-band inefficiency K_sp^SB/K_sp at ℓ = {}", sig(ell, 4)),
        Axis::integer("number of virtual sub-bands n"),
        Axis::linear("K_sp^SB / K_sp"),
    );
    let keys = bandpass
        .iter()
        .zip(&bandwidth)
        .map(|(bp, bw)| (bp.clone(), bw.to_bits()));
    for ((bp, bits), pts) in group_xy(keys, &n, &ineff) {
        let bw = f64::from_bits(bits);
        plot.series.push(
            Series::line(
                format!("{} {bp}", pct(bw)),
                value_color(b, c::BANDWIDTH, bw),
                band_stroke(b, &bp),
                pts,
            )
            .with_markers(3),
        );
    }
    plot.hlines.push(HLine {
        label: "1 (shaded: sub-bands beat the full band)".to_string(),
        y: 1.0,
        color: palette(4),
        shade_below: true,
    });
    b.add_figure(
        &mut s,
        "inefficiency",
        &plot,
        format!(
            "One curve per bandwidth; the shaded region (below 1) is where splitting the band \
             costs less than the smearing it removes. {}",
            b.slice_text(&free)
        ),
    )?;
    let below: Vec<String> = (0..df.height())
        .filter(|&i| ineff[i] < 1.0 && n[i] > 1.0)
        .map(|i| {
            format!(
                "{} {} with n = {}",
                pct(bandwidth[i]),
                bandpass[i],
                sig(n[i], 3)
            )
        })
        .collect();
    let worst = (0..df.height())
        .filter(|&i| ineff[i].is_finite())
        .max_by(|&i, &j| ineff[i].total_cmp(&ineff[j]));
    s.reading = format!(
        "Reconstructing the band as n virtual sub-bands removes most of the smearing, but each \
         sub-band's visibilities are estimated from the same samples, which costs noise. The \
         ratio K_sp^SB/K_sp is the net noise factor of doing so at ℓ = {}: above 1 the sub-bands \
         cost more than they save. {} {}",
        sig(ell, 4),
        worst.map_or_else(String::new, |i| format!(
            "The largest value here is {} ({} {} band, n = {}).",
            sig(ineff[i], 4),
            pct(bandwidth[i]),
            bandpass[i],
            sig(n[i], 3)
        )),
        if below.is_empty() {
            "No configuration of this sweep falls below 1.".to_string()
        } else {
            format!(
                "It falls below 1 (contrary to the paper's claim that K_sp^SB ≥ K_sp always) for {}.",
                below.join("; ")
            )
        }
    );
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(fwhm: f64, bandwidth: f64, k_sp: f64) -> NoiseRow {
        NoiseRow {
            fwhm,
            bandpass: "gaussian".to_string(),
            bandwidth,
            k_sp,
        }
    }

    #[test]
    fn edge_text_names_the_beams_at_each_edge() {
        // Noise (0.20/b)·K_sp: the 7° and 8° beams fall monotonically (optimum at 40%),
        // the 9° beam has an interior optimum at 30%, the 10° beam is lowest at 20%.
        let rows = vec![
            row(7.0, 0.2, 1.0),
            row(7.0, 0.3, 1.1),
            row(7.0, 0.4, 1.2),
            row(8.0, 0.2, 1.0),
            row(8.0, 0.3, 1.2),
            row(8.0, 0.4, 1.4),
            row(9.0, 0.2, 1.0),
            row(9.0, 0.3, 1.4),
            row(9.0, 0.4, 2.0),
            row(10.0, 0.2, 1.0),
            row(10.0, 0.3, 2.0),
            row(10.0, 0.4, 3.0),
        ];
        let best = optima(&rows);
        let bws: Vec<f64> = best.iter().map(|o| o.row.bandwidth).collect();
        assert_eq!(bws, [0.4, 0.4, 0.3, 0.2]);
        assert_eq!(
            edge_text(&best),
            "2 of the 4 optima (the 7–8° beams) sit at the upper edge of the swept bandwidths \
             (40%): the true optimum may be wider, outside the swept range. 1 of the 4 optima \
             (the 10° beam) sits at the lower edge of the swept bandwidths (20%): the true \
             optimum may be narrower, outside the swept range."
        );
        assert_eq!(edge_text(&best[2..3]), "");
    }
}
