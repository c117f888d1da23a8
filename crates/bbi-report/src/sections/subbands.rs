//! Sub-band inefficiency: K_sp^SB/K_sp against the number of sub-bands at the
//! reference ℓ.

use super::ell::{self, BandRows, at_ell};
use crate::builder::Builder;
use crate::columns as c;
use crate::context::Section;
use crate::error::Result;
use crate::format::{pct, sig};
use crate::plot::{Axis, HLine, Plot, palette};

/// What the curves vary.
const FREE: [&str; 3] = [c::BANDWIDTH, c::BANDPASS, c::N_SUBBANDS];

pub(super) fn build(b: &mut Builder, s: &mut Section) -> Result<()> {
    let Some(ell) = b.ref_ell else {
        s.absent = Some(ell::ABSENT.to_string());
        return Ok(());
    };
    if b.grid
        .param(c::N_SUBBANDS)
        .is_none_or(|p| p.values.len() < 2)
    {
        s.absent =
            Some("Only one number of sub-bands was swept; the inefficiency needs several.".into());
        return Ok(());
    }
    let Some(rows) = inefficiency(b, ell)? else {
        s.absent = Some(ell::ABSENT.to_string());
        return Ok(());
    };
    let plot = plot(b, ell, &rows);
    let caption = format!(
        "One curve per bandwidth; the shaded region (below 1) is where splitting the band \
         costs less than the smearing it removes. {}",
        b.slice_text(&FREE)
    );
    b.add_figure(s, "inefficiency", &plot, caption)?;
    s.reading = reading(ell, &rows);
    Ok(())
}

/// K_sp^SB/K_sp per (bandwidth, band shape, n) at `ell`, x = n; `None` without an ell table.
fn inefficiency(b: &Builder, ell: f64) -> Result<Option<BandRows>> {
    let Some(df) = at_ell(b, &FREE, ell, c::SUBBAND_INEFFICIENCY)? else {
        return Ok(None);
    };
    Ok(Some(BandRows::read(
        b,
        &df,
        c::N_SUBBANDS,
        &[c::SUBBAND_INEFFICIENCY],
    )?))
}

fn plot(b: &Builder, ell: f64, rows: &BandRows) -> Plot {
    let mut plot = Plot::new(
        format!("Sub-band inefficiency K_sp^SB/K_sp at ℓ = {}", sig(ell, 4)),
        Axis::integer("number of virtual sub-bands n"),
        Axis::linear("K_sp^SB / K_sp"),
    );
    plot.series = rows
        .series(b, 0)
        .into_iter()
        .map(|s| s.with_markers(3))
        .collect();
    plot.hlines.push(HLine {
        label: "1 (shaded: sub-bands beat the full band)".to_string(),
        y: 1.0,
        color: palette(4),
        shade_below: true,
    });
    plot
}

fn reading(ell: f64, rows: &BandRows) -> String {
    let (n, ineff) = (&rows.x, &rows.y[0]);
    let band = |i: usize| format!("{} {}", pct(rows.bandwidth[i]), rows.bandpass[i]);
    let below: Vec<String> = (0..rows.len())
        .filter(|&i| ineff[i] < 1.0 && n[i] > 1.0)
        .map(|i| format!("{} with n = {}", band(i), sig(n[i], 3)))
        .collect();
    let worst = (0..rows.len())
        .filter(|&i| ineff[i].is_finite())
        .max_by(|&i, &j| ineff[i].total_cmp(&ineff[j]));
    format!(
        "Reconstructing the band as n virtual sub-bands removes most of the smearing, but each \
         sub-band's visibilities are estimated from the same samples, which costs noise. The \
         ratio K_sp^SB/K_sp is the net noise factor of doing so at ℓ = {}: above 1 the sub-bands \
         cost more than they save. {} {}",
        sig(ell, 4),
        worst.map_or_else(String::new, |i| format!(
            "The largest value here is {} ({} band, n = {}).",
            sig(ineff[i], 4),
            band(i),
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
    )
}
