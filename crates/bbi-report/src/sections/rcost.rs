//! What bandwidth costs in r: the tensor-to-scalar ratio that a design's spurious B modes
//! fake (`r_spurious`) and the error on r that its noise allows (`sigma_r`), against
//! bandwidth, with the exact leakages of the same designs (exact-stage scalars of
//! `points.parquet`).

use std::fmt::Write as _;

use polars::prelude::*;

use bbi_results::ReconstructionChoice;

use super::ell::value_color;
use super::leakage::law_label;
use super::number;
use crate::builder::{Builder, EXACT};
use crate::columns as c;
use crate::context::{Fact, Section, Table};
use crate::dataset::{TableKind, num};
use crate::error::Result;
use crate::format::{pct, sig};
use crate::grid::{Grid, GridParam};
use crate::group::{group_indices, group_xy};
use crate::plot::{Axis, HLine, Panels, Plot, Series, Stroke, palette};

/// What the figures vary (panels: phase law and design matrix; curves: n; x: bandwidth).
const FREE: [&str; 4] = [c::BANDWIDTH, c::N_SUBBANDS, c::PHASE_LAW, c::RECONSTRUCTION];

/// Parameters every row of the tables shows; other swept ones get a column when they vary.
const SHOWN: [&str; 5] = [
    c::BANDWIDTH,
    c::BANDPASS,
    c::N_SUBBANDS,
    c::PHASE_LAW,
    c::RECONSTRUCTION,
];

/// Below this, |r_spurious| is the rounding residue of sums over many modes in double
/// precision (an exact reconstruction gives about 1e-16), not a bias.
const R_ROUNDING: f64 = 1e-12;
/// The same for a power ratio such as the E → B leakage (the square of an amplitude's).
const POWER_ROUNDING: f64 = 1e-24;

/// Significant digits to which σ(r) and noise penalties are compared: designs that share a
/// band have the same σ(r) up to the last bits of the sums.
const SAME_DIGITS: i32 = 9;

/// The ranked table is shown open up to this many rows, collapsed beyond.
const OPEN_ROWS: usize = 15;

/// A Julian year in s, to read the observing time.
const YEAR_S: f64 = 3.155_76e7;

/// The exact results of one point.
struct Design {
    bandwidth: f64,
    bandpass: String,
    n_subbands: f64,
    phase_law: String,
    reconstruction: String,
    /// Values of [`Exact::others`], in that order.
    others: Vec<String>,
    r_spurious: f64,
    sigma_r: f64,
    noise_penalty: f64,
    leakage: f64,
    eb_leakage: f64,
}

/// The points the exact stage completed, and their own grid.
struct Exact {
    points: LazyFrame,
    grid: Grid,
    /// Swept parameters of those points beyond [`SHOWN`] (a column each in the tables).
    others: Vec<String>,
    /// Whether the design matrix varies among them (then it names the panels too).
    by_matrix: bool,
}

impl Exact {
    /// "constant law" or "linear law, extended matrix": the panel of a design.
    fn panel(&self, d: &Design) -> String {
        law_label(
            &d.phase_law,
            if self.by_matrix {
                &d.reconstruction
            } else {
                ""
            },
        )
    }
}

pub(super) fn build(b: &mut Builder, s: &mut Section) -> Result<()> {
    let Some(exact) = exact_points(b)? else {
        s.absent = Some(b.no_stage_reason(&EXACT, "results")?);
        return Ok(());
    };
    let all = designs(b, &exact, exact.points.clone())?;
    let sliced = exact.grid.slice(exact.points.clone(), &FREE, None);
    add_figures(b, s, &exact, &designs(b, &exact, sliced)?)?;
    let threshold = b.opts.r_threshold;
    let ranked = choices(&all, threshold);
    let panels = per_panel(&exact, &all, threshold);
    s.facts = facts(&exact, all.len(), &ranked, threshold);
    s.tables.push(best_table(&exact, &panels, threshold));
    s.tables
        .push(ranked_table(&exact, &ranked, all.len(), threshold));
    s.reading = reading(&panels, &ranked, threshold, &noise_text(&exact));
    Ok(())
}

/// The completed points with exact results and their grid; `None` when there are none.
fn exact_points(b: &Builder) -> Result<Option<Exact>> {
    let cols = b.ds.columns(TableKind::Points)?;
    if !cols.iter().any(|n| n == c::R_SPURIOUS) {
        return Ok(None);
    }
    let points = b
        .ok_points()?
        .filter(col(c::EXACT_RUN).and(col(c::R_SPURIOUS).is_not_null()));
    let ids = b.collect(TableKind::Points, points.clone().select([col(c::POINT_ID)]))?;
    if ids.height() == 0 {
        return Ok(None);
    }
    let grid = Grid::of(b.ds, &points)?;
    let others = grid
        .axes()
        .map(|p| p.name.clone())
        .filter(|n| !SHOWN.contains(&n.as_str()))
        .collect();
    let by_matrix = grid.axes().any(|p| p.name == c::RECONSTRUCTION);
    Ok(Some(Exact {
        points,
        grid,
        others,
        by_matrix,
    }))
}

/// The designs of `points`, sorted by panel, n, band shape and bandwidth.
fn designs(b: &Builder, exact: &Exact, points: LazyFrame) -> Result<Vec<Design>> {
    let values = [
        c::R_SPURIOUS,
        c::SIGMA_R,
        c::NOISE_PENALTY_I_BROADBAND,
        c::EXACT_LEAKAGE,
        c::EXACT_EB_LEAKAGE_RECONSTRUCTION,
    ];
    let mut select: Vec<Expr> = SHOWN.iter().map(|n| col(*n)).collect();
    select.extend(exact.others.iter().map(|n| col(n.as_str())));
    select.extend(values.iter().map(|n| num(n)));
    let order = [
        c::PHASE_LAW,
        c::RECONSTRUCTION,
        c::N_SUBBANDS,
        c::BANDPASS,
        c::BANDWIDTH,
    ];
    let t = TableKind::Points;
    let df = b.collect(
        t,
        points
            .select(select)
            .sort(order, SortMultipleOptions::default()),
    )?;
    let text = |n: &str| b.strs(t, &df, n);
    let number = |n: &str| b.f64s(t, &df, n);
    let (bandwidth, bandpass, n_subbands) = (
        number(c::BANDWIDTH)?,
        text(c::BANDPASS)?,
        number(c::N_SUBBANDS)?,
    );
    let (law, recon) = (text(c::PHASE_LAW)?, text(c::RECONSTRUCTION)?);
    let others: Vec<Vec<String>> = exact
        .others
        .iter()
        .map(|n| text(n))
        .collect::<Result<_>>()?;
    let v: Vec<Vec<f64>> = values.iter().map(|n| number(n)).collect::<Result<_>>()?;
    Ok((0..df.height())
        .map(|i| Design {
            bandwidth: bandwidth[i],
            bandpass: bandpass[i].clone(),
            n_subbands: n_subbands[i],
            phase_law: law[i].clone(),
            reconstruction: recon[i].clone(),
            others: others.iter().map(|o| o[i].clone()).collect(),
            r_spurious: v[0][i],
            sigma_r: v[1][i],
            noise_penalty: v[2][i],
            leakage: v[3][i],
            eb_leakage: v[4][i],
        })
        .collect())
}

/// One small-multiples figure: what it plots of each design.
struct Quantity {
    slug: &'static str,
    title: &'static str,
    y: &'static str,
    /// Logarithmic y axis.
    log: bool,
    value: fn(&Design) -> f64,
    /// Below this value the quantity is rounding, with what that means: such points are
    /// drawn on a floor under the others rather than stretching the axis over decades.
    rounding: Option<(f64, &'static str)>,
}

const QUANTITIES: [Quantity; 4] = [
    Quantity {
        slug: "r-spurious",
        title: "Spurious r faked by the reconstruction, |r_spurious|, vs bandwidth",
        y: "|r_spurious|",
        log: true,
        value: |d| d.r_spurious.abs(),
        rounding: Some((R_ROUNDING, "no spurious B modes")),
    },
    Quantity {
        slug: "sigma-r",
        title: "Error on r from the noise, σ(r), vs bandwidth",
        y: "σ(r) at r = 0",
        log: false,
        value: |d| d.sigma_r,
        rounding: None,
    },
    Quantity {
        slug: "exact-leakage",
        title: "Exact I → P leakage vs bandwidth",
        y: "leakage (exact)",
        log: true,
        value: |d| d.leakage,
        rounding: None,
    },
    Quantity {
        slug: "eb-leakage",
        title: "E → B leakage of the reconstruction vs bandwidth",
        y: "Σ E|V̂_B − V_B|² / Σ E|V_E|²",
        log: true,
        value: |d| d.eb_leakage,
        rounding: Some((POWER_ROUNDING, "no E → B leakage")),
    },
];

/// The four figures, each with one panel per phase law (and design matrix).
fn add_figures(b: &mut Builder, s: &mut Section, exact: &Exact, shown: &[Design]) -> Result<()> {
    let common = common_caption(exact, shown);
    let lines: [Vec<HLine>; 4] = [
        vec![threshold_line("r threshold", b.opts.r_threshold)],
        Vec::new(),
        vec![threshold_line(
            "leakage threshold",
            b.opts.leakage_threshold,
        )],
        Vec::new(),
    ];
    let notes = [
        format!(
            "The tensor-to-scalar ratio that the noise-free spurious BB (reconstructed − true) \
             fakes, by its magnitude (negative values, reconstructed BB below the true one, \
             carry their sign in the tables); dashed: the r threshold {} (--r-threshold).",
            sig(b.opts.r_threshold, 3)
        ),
        sigma_note(shown),
        format!(
            "The exact value of the Monte-Carlo leakage of section {}: √(Σ E|V̂_Q|² + \
             E|V̂_U|² / Σ E|V_I|²) on the unpolarized sky; dashed: the leakage threshold \
             (--leakage-threshold).",
            number("leakage")
        ),
        "E-only sky: the B power that the reconstruction itself adds (the band-averaged \
         kernel's own E/B mixing excluded), relative to the E power."
            .to_string(),
    ];
    for ((q, hlines), note) in QUANTITIES.iter().zip(lines).zip(notes) {
        let panels = panels(b, exact, shown, q, &hlines);
        let rounding = rounding_note(exact, shown, q, &hlines);
        b.add_panels(s, q.slug, &panels, format!("{note}{rounding} {common}"))?;
    }
    Ok(())
}

fn threshold_line(what: &str, y: f64) -> HLine {
    HLine {
        label: format!("{what} {}", sig(y, 3)),
        y,
        color: palette(2),
        shade_below: false,
    }
}

/// One panel per phase law (and design matrix), one curve per number of sub-bands
/// (coloured by its rank in the grid), rounding-level values on a floor.
fn panels(b: &Builder, exact: &Exact, shown: &[Design], q: &Quantity, hlines: &[HLine]) -> Panels {
    let y_axis = if q.log {
        Axis::log(q.y)
    } else {
        Axis::linear(q.y)
    };
    let floor = floor_clip(shown, q, hlines);
    let plots = group_indices(shown.iter().map(|d| exact.panel(d)))
        .into_iter()
        .map(|(title, rows)| {
            let mut plot = Plot::new(title, Axis::linear("bandwidth b = Δν/ν0"), y_axis.clone());
            let x: Vec<f64> = rows.iter().map(|&i| shown[i].bandwidth).collect();
            let y: Vec<f64> = rows.iter().map(|&i| (q.value)(&shown[i])).collect();
            let n = rows.iter().map(|&i| shown[i].n_subbands.to_bits());
            plot.series = group_xy(n, &x, &y)
                .into_iter()
                .map(|(bits, pts)| {
                    let n = f64::from_bits(bits);
                    let color = value_color(b, c::N_SUBBANDS, n);
                    Series::line(format!("n = {}", sig(n, 3)), color, Stroke::Solid, pts)
                        .with_markers(3)
                })
                .collect();
            plot.hlines = hlines.to_vec();
            plot.y_clip = floor;
            plot
        })
        .collect();
    Panels {
        title: q.title.to_string(),
        plots,
    }
}

/// The shown y range when some values are at rounding level and others are not: from a
/// floor under the smallest value above it to the largest value (or reference line).
fn floor_clip(shown: &[Design], q: &Quantity, hlines: &[HLine]) -> Option<(f64, f64)> {
    let (cut, _) = q.rounding?;
    let values: Vec<f64> = shown.iter().map(q.value).collect();
    let above = values.iter().copied().filter(|v| *v >= cut);
    let lowest = above.clone().fold(f64::INFINITY, f64::min);
    if !values.iter().any(|v| *v < cut) || !lowest.is_finite() {
        return None;
    }
    let top = above.chain(hlines.iter().map(|h| h.y)).fold(0.0, f64::max);
    Some((lowest / 4.0, top))
}

/// The panels whose values are all at rounding level, and where they are drawn.
fn rounding_note(exact: &Exact, shown: &[Design], q: &Quantity, hlines: &[HLine]) -> String {
    let Some((cut, meaning)) = q.rounding else {
        return String::new();
    };
    let floored = if floor_clip(shown, q, hlines).is_some() {
        ", drawn as triangles on the bottom edge"
    } else {
        ""
    };
    group_indices(shown.iter().map(|d| exact.panel(d)))
        .into_iter()
        .filter_map(|(panel, rows)| {
            let largest = rows
                .iter()
                .map(|&i| (q.value)(&shown[i]))
                .fold(0.0, f64::max);
            (largest < cut).then(|| {
                format!(
                    " In the {panel} panel, {} ≤ {} is rounding ({meaning}){floored}.",
                    q.y,
                    sig(largest, 2)
                )
            })
        })
        .collect()
}

/// What every figure's caption ends with: the layout, the design matrix and the slice.
fn common_caption(exact: &Exact, shown: &[Design]) -> String {
    let mut text = String::from(
        "One panel per phase law, one curve per number of virtual sub-bands n; the panels \
         share their axes.",
    );
    if shown
        .iter()
        .any(|d| d.reconstruction == ReconstructionChoice::Auto.name())
    {
        let _ = write!(
            text,
            " reconstruction = auto: “{}” (parameter registry).",
            c::doc(c::RECONSTRUCTION)
        );
    }
    let slice = exact.grid.slice_text(&FREE, None);
    if !slice.is_empty() {
        text.push(' ');
        text.push_str(&slice);
    }
    text
}

/// The σ(r) figure's caption: says when the curves coincide.
fn sigma_note(shown: &[Design]) -> String {
    let mut text = String::from(
        "Fisher error on r at r = 0 from the BB band powers of the exact stage's ℓ bins, with \
         the paper's ΔC_ℓ^BI (lensing BB as sample variance).",
    );
    if band_only(shown) {
        text.push_str(
            " σ(r) is the same for every n and phase law at a given band (the curves \
             coincide): its noise model depends on the band, not on the design matrix.",
        );
    }
    text
}

/// Whether σ(r) depends only on the band (bandwidth and shape) among `designs`.
fn band_only(designs: &[Design]) -> bool {
    let band = designs
        .iter()
        .map(|d| (d.bandwidth.to_bits(), d.bandpass.clone()));
    group_indices(band).iter().all(|(_, rows)| {
        let first = rounded(designs[rows[0]].sigma_r);
        rows.iter().all(|&i| rounded(designs[i].sigma_r) == first)
    })
}

/// `x` to [`SAME_DIGITS`] significant digits, so that equal results compare equal.
fn rounded(x: f64) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    let scale = 10f64.powi(SAME_DIGITS - 1 - x.abs().log10().floor() as i32);
    (x * scale).round() / scale
}

/// Designs under the threshold that differ only in n and give the same σ(r) and noise
/// penalty: one choice for the designer.
struct Choice<'d> {
    /// The one with the fewest sub-bands.
    first: &'d Design,
    /// Their numbers of sub-bands, ascending.
    ns: Vec<f64>,
    /// The range of their r_spurious.
    r_range: (f64, f64),
}

impl Choice<'_> {
    /// "40% gaussian band, n = 1–8".
    fn text(&self) -> String {
        format!(
            "{} {} band, n = {}",
            pct(self.first.bandwidth),
            self.first.bandpass,
            ns_text(&self.ns)
        )
    }

    /// "-7.52e-4", or "-3.89e-17 to 2.48e-16" for designs that differ.
    fn r_text(&self) -> String {
        let (lo, hi) = self.r_range;
        if lo == hi {
            sig(lo, 3)
        } else {
            format!("{} to {}", sig(lo, 3), sig(hi, 3))
        }
    }
}

/// Whether two designs differ at most in n.
fn same_family(a: &Design, b: &Design) -> bool {
    a.bandwidth == b.bandwidth
        && a.bandpass == b.bandpass
        && a.phase_law == b.phase_law
        && a.reconstruction == b.reconstruction
        && a.others == b.others
}

/// The designs with |r_spurious| below `threshold`, best first (smallest σ(r), then
/// smallest noise penalty), those that differ only in n with the same results merged.
fn choices<'d>(designs: impl IntoIterator<Item = &'d Design>, threshold: f64) -> Vec<Choice<'d>> {
    let mut under: Vec<&Design> = designs
        .into_iter()
        .filter(|d| d.r_spurious.abs() < threshold && d.sigma_r.is_finite())
        .collect();
    under.sort_by(|a, b| {
        rounded(a.sigma_r)
            .total_cmp(&rounded(b.sigma_r))
            .then(rounded(a.noise_penalty).total_cmp(&rounded(b.noise_penalty)))
            .then_with(|| (&a.phase_law, &a.reconstruction).cmp(&(&b.phase_law, &b.reconstruction)))
            .then_with(|| (&a.bandpass, &a.others).cmp(&(&b.bandpass, &b.others)))
            .then(a.bandwidth.total_cmp(&b.bandwidth))
            .then(a.n_subbands.total_cmp(&b.n_subbands))
    });
    let mut out: Vec<Choice> = Vec::new();
    for d in under {
        match out.last_mut() {
            Some(c)
                if same_family(c.first, d)
                    && rounded(c.first.sigma_r) == rounded(d.sigma_r)
                    && rounded(c.first.noise_penalty) == rounded(d.noise_penalty) =>
            {
                c.ns.push(d.n_subbands);
                c.r_range = (c.r_range.0.min(d.r_spurious), c.r_range.1.max(d.r_spurious));
            }
            _ => out.push(Choice {
                first: d,
                ns: vec![d.n_subbands],
                r_range: (d.r_spurious, d.r_spurious),
            }),
        }
    }
    out
}

/// "1–8", "2, 4" or "1, 2": runs of three or more consecutive integers as ranges.
fn ns_text(ns: &[f64]) -> String {
    let mut runs: Vec<(f64, f64)> = Vec::new();
    for &n in ns {
        match runs.last_mut() {
            Some((_, hi)) if n == *hi + 1.0 => *hi = n,
            _ => runs.push((n, n)),
        }
    }
    runs.iter()
        .flat_map(|&(lo, hi)| match hi - lo {
            d if d >= 2.0 => vec![format!("{}–{}", sig(lo, 3), sig(hi, 3))],
            d if d >= 1.0 => vec![sig(lo, 3), sig(hi, 3)],
            _ => vec![sig(lo, 3)],
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// Header of the design tables: [`SHOWN`], the other swept parameters, the results.
fn design_columns(exact: &Exact) -> Vec<String> {
    let mut columns: Vec<String> = [
        "bandwidth",
        "band shape",
        "n_subbands",
        "phase law",
        "reconstruction",
    ]
    .map(String::from)
    .to_vec();
    columns.extend(exact.others.iter().cloned());
    columns.extend(["r_spurious", "σ(r)", "noise_penalty_i_broadband"].map(String::from));
    columns
}

/// A row of the design tables, in [`design_columns`] order.
fn choice_row(c: &Choice) -> Vec<String> {
    let d = c.first;
    let mut row = vec![
        pct(d.bandwidth),
        d.bandpass.clone(),
        ns_text(&c.ns),
        d.phase_law.clone(),
        d.reconstruction.clone(),
    ];
    row.extend(d.others.iter().cloned());
    row.extend([c.r_text(), sig(d.sigma_r, 4), sig(d.noise_penalty, 4)]);
    row
}

/// Every design under the threshold, ranked (collapsed when long).
fn ranked_table(exact: &Exact, ranked: &[Choice], total: usize, threshold: f64) -> Table {
    let mut columns = vec!["rank".to_string()];
    columns.extend(design_columns(exact));
    let designs: usize = ranked.iter().map(|c| c.ns.len()).sum();
    let rows = ranked
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let mut row = vec![(i + 1).to_string()];
            row.extend(choice_row(c));
            row
        })
        .collect();
    Table {
        caption: format!(
            "The {designs} of {total} designs with |r_spurious| < {}, by σ(r) (best first; \
             ties: smaller noise penalty). Designs that differ only in n_subbands with the \
             same σ(r) and noise penalty share a row.",
            sig(threshold, 3)
        ),
        columns,
        collapsed: ranked.len() > OPEN_ROWS,
        rows,
    }
}

/// The best choice under the threshold of each phase law (and design matrix).
fn best_table(exact: &Exact, panels: &[PanelBest], threshold: f64) -> Table {
    let mut t = Table::new(
        format!(
            "Smallest σ(r) with |r_spurious| < {}, per phase law",
            sig(threshold, 3)
        ),
        &[],
    );
    t.columns = design_columns(exact);
    t.rows = panels
        .iter()
        .filter_map(|p| p.best.as_ref().map(choice_row))
        .collect();
    t
}

/// One panel's (phase law's) designs against the threshold.
struct PanelBest<'d> {
    panel: String,
    /// Designs of the panel, and how many are under the threshold.
    total: usize,
    under: usize,
    /// The best choice under the threshold.
    best: Option<Choice<'d>>,
    /// The widest band with a design under the threshold (0 without one).
    widest_under: f64,
    /// The design of the panel's widest band with the smallest |r_spurious|.
    widest: &'d Design,
}

/// [`PanelBest`] of each panel, in panel order.
fn per_panel<'d>(exact: &Exact, all: &'d [Design], threshold: f64) -> Vec<PanelBest<'d>> {
    group_indices(all.iter().map(|d| exact.panel(d)))
        .into_iter()
        .map(|(panel, rows)| {
            let members: Vec<&Design> = rows.iter().map(|&i| &all[i]).collect();
            let ranked = choices(members.iter().copied(), threshold);
            let wide = members.iter().map(|d| d.bandwidth).fold(0.0, f64::max);
            let widest = members
                .iter()
                .copied()
                .filter(|d| d.bandwidth == wide)
                .min_by(|a, b| a.r_spurious.abs().total_cmp(&b.r_spurious.abs()))
                .expect("a panel has designs");
            PanelBest {
                panel,
                total: members.len(),
                under: ranked.iter().map(|c| c.ns.len()).sum(),
                widest_under: ranked.iter().map(|c| c.first.bandwidth).fold(0.0, f64::max),
                best: ranked.into_iter().next(),
                widest,
            }
        })
        .collect()
}

fn facts(exact: &Exact, total: usize, ranked: &[Choice], threshold: f64) -> Vec<Fact> {
    let under: usize = ranked.iter().map(|c| c.ns.len()).sum();
    let mut facts = vec![
        Fact::new("Designs with exact results", total),
        Fact::new("r threshold", sig(threshold, 3)),
        Fact::new("Under the threshold", format!("{under} of {total}")),
    ];
    if let Some(c) = ranked.first() {
        facts.push(Fact::new(
            "Smallest σ(r) under it",
            format!(
                "{} ({}, {})",
                sig(c.first.sigma_r, 3),
                exact.panel(c.first),
                c.text()
            ),
        ));
    }
    facts
}

/// "40% gaussian band, n = 1".
fn band_text(d: &Design) -> String {
    format!(
        "{} {} band, n = {}",
        pct(d.bandwidth),
        d.bandpass,
        sig(d.n_subbands, 3)
    )
}

/// σ(r)'s noise settings in words, from the exact points.
fn noise_text(exact: &Exact) -> String {
    let net = setting(exact, c::NET_BI_20);
    let time = setting(exact, c::OBSERVING_TIME_S);
    let years = match time.as_slice() {
        [t] => format!(" ≈ {} yr", sig(t / YEAR_S, 3)),
        _ => String::new(),
    };
    format!(
        "NET_20% = {} μK√s and t = {} s{years} ({})",
        values_text(&net),
        values_text(&time),
        defaults_text(&[(c::NET_BI_20, &net), (c::OBSERVING_TIME_S, &time)])
    )
}

/// The distinct values of a numeric parameter among the exact points.
fn setting(exact: &Exact, name: &str) -> Vec<f64> {
    exact
        .grid
        .param(name)
        .map_or_else(Vec::new, GridParam::numbers)
}

/// "300", or "from 200 to 300" when the points differ.
fn values_text(values: &[f64]) -> String {
    match values {
        [] => "–".to_string(),
        [one] => sig(*one, 4),
        [lo, .., hi] => format!("from {} to {}", sig(*lo, 4), sig(*hi, 4)),
    }
}

/// Whether the settings are the registry defaults, naming their columns.
fn defaults_text(settings: &[(&str, &Vec<f64>)]) -> String {
    let names = settings
        .iter()
        .map(|(n, _)| *n)
        .collect::<Vec<_>>()
        .join(" and ");
    let defaults = settings
        .iter()
        .all(|(n, v)| v.len() == 1 && c::default_number(n) == Some(v[0]));
    if defaults {
        format!("the registry defaults, columns {names} of points.parquet")
    } else {
        format!("columns {names} of points.parquet, not all at their registry defaults")
    }
}

/// One sentence per panel: its best choice under the threshold, or its closest miss.
fn panel_sentence(p: &PanelBest, threshold: f64) -> String {
    let Some(best) = &p.best else {
        return format!(
            "With the {}, no design keeps |r_spurious| below {}; at the widest band the \
             smallest is r_spurious = {} ({}).",
            p.panel,
            sig(threshold, 3),
            sig(p.widest.r_spurious, 3),
            band_text(p.widest)
        );
    };
    let d = best.first;
    let results = if best.ns.len() > 1 {
        format!(
            "these n give the same σ(r) and noise penalty {}; r_spurious from {}",
            sig(d.noise_penalty, 3),
            best.r_text()
        )
    } else {
        format!(
            "r_spurious = {}, noise penalty {}",
            best.r_text(),
            sig(d.noise_penalty, 3)
        )
    };
    let beyond = if p.widest.bandwidth > p.widest_under {
        format!(
            " Bands wider than {} exceed the threshold at every n swept (at {} the smallest \
             is r_spurious = {}, n = {}).",
            pct(p.widest_under),
            pct(p.widest.bandwidth),
            sig(p.widest.r_spurious, 3),
            sig(p.widest.n_subbands, 3)
        )
    } else {
        String::new()
    };
    format!(
        "With the {}, {} of {} designs keep |r_spurious| below {}; the smallest σ(r) among \
         them, {}, comes with a {} ({results}).{beyond}",
        p.panel,
        p.under,
        p.total,
        sig(threshold, 3),
        sig(d.sigma_r, 3),
        best.text()
    )
}

fn reading(panels: &[PanelBest], ranked: &[Choice], threshold: f64, noise: &str) -> String {
    let mut parts = vec![String::from(
        "An imperfect polarization reconstruction leaves spurious B modes, which fake a \
         tensor-to-scalar ratio r_spurious; the noise sets the error σ(r) a design can reach. \
         Wider bands collect more photons (smaller σ(r)) but, with frequency-dependent phase \
         shifters, leave more spurious B modes. A design is affordable while |r_spurious| \
         stays below the threshold (and well below σ(r)).",
    )];
    parts.extend(panels.iter().map(|p| panel_sentence(p, threshold)));
    parts.push(format!(
        "σ(r) is the Fisher error of the exact stage's BB band powers with the paper's noise \
         model ΔC_ℓ^BI (eq. sensfinal): the lensing BB as sample variance plus the noise term \
         2 N_h NET²_20% Ω (0.20/b) K_sp / (N_eq² t), with {noise}. It leaves out the design \
         matrix's own noise penalty, listed in the tables as noise_penalty_i_broadband (the \
         factor by which the recombined broadband V_I noise variance grows).{}",
        penalty_warning(ranked)
    ));
    parts.join(" ")
}

/// Says where the noise penalty left out of σ(r) is large among the designs under the
/// threshold ("" when it stays below 2).
fn penalty_warning(ranked: &[Choice]) -> String {
    let Some(worst) = ranked
        .iter()
        .max_by(|a, b| a.first.noise_penalty.total_cmp(&b.first.noise_penalty))
        .filter(|c| c.first.noise_penalty >= 2.0)
    else {
        return String::new();
    };
    format!(
        " Among the designs under the threshold it reaches {} ({} law, {}), a noise that \
         σ(r) does not count.",
        sig(worst.first.noise_penalty, 3),
        worst.first.phase_law,
        worst.text()
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sub_band_counts_read_as_ranges() {
        assert_eq!(ns_text(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0]), "1–8");
        assert_eq!(ns_text(&[2.0, 4.0]), "2, 4");
        assert_eq!(ns_text(&[1.0, 2.0, 4.0, 5.0, 6.0]), "1, 2, 4–6");
        assert_eq!(rounded(0.133_745_000_000_1), rounded(0.133_745));
        assert_ne!(rounded(0.133_745_1), rounded(0.133_745));
    }
}
