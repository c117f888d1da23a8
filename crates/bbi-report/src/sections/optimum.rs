//! The bandwidth minimizing the noise term (0.20/b)·K_sp per beam and band shape: the
//! smearing section plots it, the summary tabulates it.

use super::ell::at_ell;
use crate::builder::Builder;
use crate::columns as c;
use crate::dataset::TableKind;
use crate::error::Result;
use crate::format::{pct, sig};
use crate::grid::GridValue;

/// (0.20/b)·K_sp at the reference ℓ, one row per (beam, band shape, bandwidth).
pub(super) struct NoiseRow {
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

/// What the noise rows vary; every other swept parameter is at its reference.
pub(super) const FREE: [&str; 3] = [c::FWHM_DEG, c::BANDPASS, c::BANDWIDTH];

/// The noise rows at the reference ℓ; `None` without an ℓ grid.
pub(super) fn noise_rows(b: &Builder) -> Result<Option<Vec<NoiseRow>>> {
    let Some(ell) = b.ref_ell else {
        return Ok(None);
    };
    let Some(df) = at_ell(b, &FREE, ell, c::K_SP)? else {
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

/// The bandwidth that minimizes the noise term, per (beam, band shape).
pub(super) struct Optimum<'r> {
    pub row: &'r NoiseRow,
    /// The optimum is the smallest or largest bandwidth swept: the true one may lie outside.
    pub at_edge: bool,
}

/// The smallest and largest of `values`.
fn span(values: impl Iterator<Item = f64>) -> (f64, f64) {
    values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    })
}

/// The [`Optimum`] of each (beam, band shape), in first-seen order.
pub(super) fn optima(rows: &[NoiseRow]) -> Vec<Optimum<'_>> {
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
            let (lo, hi) = span(members.iter().map(|r| r.bandwidth));
            Some(Optimum {
                row: best,
                at_edge: members.len() < 3 || best.bandwidth == lo || best.bandwidth == hi,
            })
        })
        .collect()
}

/// Whether a row is at the reference beam and band shape (or those were not swept).
fn is_reference(b: &Builder, fwhm: f64, bandpass: &str) -> bool {
    let at = |name: &str, v: &GridValue| b.grid.param(name).is_none_or(|p| p.reference == *v);
    at(c::FWHM_DEG, &GridValue::Num(fwhm)) && at(c::BANDPASS, &GridValue::Text(bandpass.into()))
}

/// The optima in words: each one when there are few, else their range and the one of
/// the reference beam (the tables list every case).
pub(super) fn optima_text(b: &Builder, best: &[Optimum]) -> String {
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
    let (lo, hi) = span(best.iter().map(|o| o.row.bandwidth));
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
pub(super) fn edge_text(best: &[Optimum]) -> String {
    let (lo, hi) = span(best.iter().map(|o| o.row.bandwidth));
    let mut parts = Vec::new();
    if !at_edge(best, hi).is_empty() {
        parts.push(edge_sentence(best, hi, "upper", "wider"));
    }
    if lo < hi && !at_edge(best, lo).is_empty() {
        parts.push(edge_sentence(best, lo, "lower", "narrower"));
    }
    parts.join(" ")
}

/// The optima flagged at an edge whose bandwidth is `edge`.
fn at_edge<'o, 'r>(best: &'o [Optimum<'r>], edge: f64) -> Vec<&'o Optimum<'r>> {
    best.iter()
        .filter(|o| o.at_edge && o.row.bandwidth == edge)
        .collect()
}

/// "2 of the 4 optima (the 7–8° beams) sit at the upper edge of the swept bandwidths
/// (40%): the true optimum may be wider, outside the swept range."
fn edge_sentence(best: &[Optimum], edge: f64, side: &str, beyond: &str) -> String {
    let n = at_edge(best, edge).len();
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
        edge_beams(best, edge),
        if n == 1 { "sits" } else { "sit" },
        pct(edge)
    )
}

/// The beams of the optima at `edge`: "the 7–12° beams" when they are a run of the beams
/// swept, else each one.
fn edge_beams(best: &[Optimum], edge: f64) -> String {
    let mut all_beams: Vec<f64> = best.iter().map(|o| o.row.fwhm).collect();
    all_beams.sort_by(f64::total_cmp);
    all_beams.dedup();
    let mut beams: Vec<f64> = at_edge(best, edge).iter().map(|o| o.row.fwhm).collect();
    beams.sort_by(f64::total_cmp);
    beams.dedup();
    let first = all_beams.iter().position(|f| *f == beams[0]).unwrap_or(0);
    let run = all_beams.get(first..first + beams.len()) == Some(&beams[..]);
    match beams.as_slice() {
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
}

#[cfg(test)]
mod tests {
    use super::*;
    use bbi_results::BandShape;

    fn row(fwhm: f64, bandwidth: f64, k_sp: f64) -> NoiseRow {
        NoiseRow {
            fwhm,
            bandpass: BandShape::Gaussian.name().to_string(),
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
