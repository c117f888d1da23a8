//! Kernels: longitudinal kernel profiles along u0 (paper Fig. 2).

use polars::prelude::*;

use super::number;
use crate::builder::Builder;
use crate::columns as c;
use crate::context::Section;
use crate::dataset::{TableKind, num};
use crate::error::Result;
use crate::format::sig;
use crate::group::group_xy;
use crate::plot::{Axis, INK, Plot, Series, Stroke, palette};

/// What the profiles vary.
const FREE: [&str; 1] = [c::BANDPASS];

pub(super) fn build(b: &mut Builder, s: &mut Section) -> Result<()> {
    let Some(profiles) = profiles(b)? else {
        s.absent = Some("No kernel profiles (kernels.parquet absent).".into());
        return Ok(());
    };
    if profiles.curves.is_empty() {
        s.absent =
            Some("No completed point at the reference configuration has kernel profiles.".into());
        return Ok(());
    }
    let mut shapes: Vec<&str> = profiles
        .curves
        .iter()
        .map(|k| k.bandpass.as_str())
        .collect();
    shapes.dedup();
    for shape in shapes {
        let plot = shape_plot(&profiles, shape);
        b.add_figure(s, &format!("kernel-{shape}"), &plot, caption(b))?;
    }
    s.reading = reading(&profiles);
    Ok(())
}

/// One kernel profile.
struct Curve {
    bandpass: String,
    ell0: f64,
    /// `monochromatic`, `approximate` or `refined`.
    kernel: String,
    /// (w/u0, β̃).
    points: Vec<(f64, f64)>,
}

/// The profiles at the reference configuration, sorted by band shape, ℓ0 and kernel.
struct Profiles {
    curves: Vec<Curve>,
    /// The distinct ℓ0, sorted (they pick the colours).
    ell0s: Vec<f64>,
}

/// The mean profiles per (band shape, ℓ0, kernel); `None` without a kernels table.
fn profiles(b: &Builder) -> Result<Option<Profiles>> {
    let Some(lf) = b.joined(TableKind::Kernels, &FREE, &FREE)? else {
        return Ok(None);
    };
    let t = TableKind::Kernels;
    let df = b.collect(
        t,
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
    let bandpass = b.strs(t, &df, c::BANDPASS)?;
    let ell0 = b.f64s(t, &df, c::ELL0)?;
    let kernel = b.strs(t, &df, c::KERNEL)?;
    let w = b.f64s(t, &df, c::W_OVER_U0)?;
    let value = b.f64s(t, &df, c::VALUE)?;
    let mut ell0s: Vec<f64> = ell0.clone();
    ell0s.sort_by(f64::total_cmp);
    ell0s.dedup();
    let keys =
        (0..df.height()).map(|i| (bandpass[i].clone(), ell0[i].to_bits(), kernel[i].clone()));
    let curves = group_xy(keys, &w, &value)
        .into_iter()
        .map(|((bandpass, bits, kernel), points)| Curve {
            bandpass,
            ell0: f64::from_bits(bits),
            kernel,
            points,
        })
        .collect();
    Ok(Some(Profiles { curves, ell0s }))
}

/// The profiles of one band shape: black monochromatic (one legend entry), coloured by
/// ℓ0 otherwise, the refined kernel dotted.
fn shape_plot(profiles: &Profiles, shape: &str) -> Plot {
    let mut plot = Plot::new(
        format!("Kernel profiles along u0, {shape} band"),
        Axis::linear("w/u0 (position along the baseline direction)"),
        Axis::linear("β̃ (normalized to the monochromatic peak)"),
    );
    let mut mono_listed = false;
    for k in profiles.curves.iter().filter(|k| k.bandpass == shape) {
        let rank = profiles
            .ell0s
            .iter()
            .position(|x| *x == k.ell0)
            .unwrap_or(0);
        let (color, stroke) = match k.kernel.as_str() {
            "monochromatic" => (INK, Stroke::Solid),
            "refined" => (palette(rank), Stroke::Dotted),
            _ => (palette(rank), Stroke::Solid),
        };
        let label = format!("ℓ0 = {} {}", sig(k.ell0, 4), k.kernel);
        let mono = k.kernel == "monochromatic";
        let legend = if mono {
            (!mono_listed).then(|| "monochromatic".to_string())
        } else {
            Some(label.clone())
        };
        mono_listed |= mono;
        plot.series
            .push(Series::line(label, color, stroke, k.points.clone()).with_legend(legend));
    }
    plot
}

fn caption(b: &Builder) -> String {
    format!(
        "Paper Fig. 2. Black: monochromatic kernel; solid colour: approximate broadband \
         kernel; dotted: refined kernel. Each point's profiles hold all three kernels, whatever \
         its kernel_model (which selects only the kernel of the ℓ quantities of \
         sections {} and {}). {}",
        number("smearing"),
        number("subbands"),
        b.slice_text(&FREE)
    )
}

fn reading(profiles: &Profiles) -> String {
    let peaks: Vec<String> = profiles
        .curves
        .iter()
        .filter(|k| k.kernel == "approximate")
        .map(|k| {
            let peak = k
                .points
                .iter()
                .map(|p| p.1)
                .fold(f64::NEG_INFINITY, f64::max);
            format!(
                "{} at ℓ0 = {} ({})",
                sig(peak, 3),
                sig(k.ell0, 4),
                k.bandpass
            )
        })
        .collect();
    format!(
        "Each baseline does not measure the sky at a single point of the uv plane but averages \
         it over a kernel. Without bandwidth the kernel is the Fourier transform of the beam \
         (black). With a broad band, each frequency sees the baseline at a different length, so \
         the kernel stretches along the baseline direction and its peak drops: the approximate \
         broadband peak is {}. Wider kernels mix neighbouring multipoles, which is the origin of \
         the smearing penalty of section {}. Where the dotted refined curves sit on the solid ones, \
         the simpler approximate kernel is adequate.",
        peaks.join(", "),
        number("smearing")
    )
}
