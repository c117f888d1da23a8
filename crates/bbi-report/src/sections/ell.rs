//! Queries of `ell.parquet` and the curve styles that the analytic sections share.

use polars::prelude::*;

use bbi_results::BandShape;

use crate::builder::Builder;
use crate::columns as c;
use crate::dataset::{TableKind, near, num};
use crate::error::Result;
use crate::format::pct;
use crate::grid::GridValue;
use crate::group::group_xy;
use crate::plot::{Rgb, Series, Stroke, palette};

/// Why an analytic section is empty when the ell table is missing.
pub(super) const ABSENT: &str = "No analytic results (ell.parquet absent).";

/// Means of `value` per combination of the `free` parameters (sorted by them) at the
/// grid multipole `ell`; the other swept parameters at their reference values.
pub(super) fn at_ell(
    b: &Builder,
    free: &[&str],
    ell: f64,
    value: &str,
) -> Result<Option<DataFrame>> {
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

/// Rows of (band shape, bandwidth, x) with the values of some columns: one curve per
/// (band shape, bandwidth).
pub(super) struct BandRows {
    pub bandpass: Vec<String>,
    pub bandwidth: Vec<f64>,
    pub x: Vec<f64>,
    /// One vector per column asked for, in that order.
    pub y: Vec<Vec<f64>>,
}

impl BandRows {
    /// Reads the rows of an ell-table frame, with `x` and the `y` columns.
    pub fn read(b: &Builder, df: &DataFrame, x: &str, y: &[&str]) -> Result<Self> {
        let t = TableKind::Ell;
        Ok(Self {
            bandpass: b.strs(t, df, c::BANDPASS)?,
            bandwidth: b.f64s(t, df, c::BANDWIDTH)?,
            x: b.f64s(t, df, x)?,
            y: y.iter()
                .map(|name| b.f64s(t, df, name))
                .collect::<Result<_>>()?,
        })
    }

    pub fn len(&self) -> usize {
        self.x.len()
    }

    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// One series per (band shape, bandwidth) of the `k`-th column, coloured by
    /// bandwidth and stroked by band shape.
    pub fn series(&self, b: &Builder, k: usize) -> Vec<Series> {
        let keys = self
            .bandpass
            .iter()
            .zip(&self.bandwidth)
            .map(|(bp, bw)| (bp.clone(), bw.to_bits()));
        group_xy(keys, &self.x, &self.y[k])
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
            .collect()
    }
}

/// Per (bandpass, bandwidth, ℓ) means of `columns` over the given points; `None` without
/// an ell table.
pub(super) fn ell_curves(
    b: &Builder,
    points: LazyFrame,
    columns: &[&str],
) -> Result<Option<BandRows>> {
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
    Ok(Some(BandRows::read(b, &df, c::ELL, columns)?))
}

/// Gaussian bands dashed, top-hat solid (the paper's Fig. 3 convention); solid when only
/// one band shape was swept.
pub(super) fn band_stroke(b: &Builder, bandpass: &str) -> Stroke {
    if several_shapes(b) && bandpass == BandShape::Gaussian.name() {
        Stroke::Dashed
    } else {
        Stroke::Solid
    }
}

/// Whether more than one band shape was swept (then [`band_stroke`] tells them apart).
pub(super) fn several_shapes(b: &Builder) -> bool {
    b.grid
        .param(c::BANDPASS)
        .is_some_and(|p| p.values.len() > 1)
}

/// Colour of a value of a numeric parameter: its rank among the swept values.
pub(super) fn value_color(b: &Builder, param: &str, value: f64) -> Rgb {
    let rank = b.grid.param(param).map_or(0, |p| {
        p.values
            .iter()
            .position(|v| *v == GridValue::Num(value))
            .unwrap_or(0)
    });
    palette(rank)
}
