use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

use crate::PhysicsError;
use crate::quadrature::{composite, gauss_hermite, uniform_edges};

/// Half-width, in σ_ν, at which [`Bandpass::quadrature`] truncates a Gaussian band when
/// it cannot use Gauss–Hermite (the neglected mass, 2·10⁻⁹, is put back by
/// renormalising the weights).
pub const GAUSSIAN_CUT: f64 = 6.0;

/// Truncation of Gaussian bands inside the crate's own integrals (neglected mass 10⁻¹⁷).
pub(crate) const GAUSSIAN_CUT_INTEGRALS: f64 = 8.5;

/// Nodes per Gauss–Legendre panel in the crate's integrals.
const NODES_PER_PANEL: usize = 12;

/// Upper bound on the panels of one integral (guards absurd resolutions).
const MAX_PANELS: usize = 4096;

/// Normalised spectral response J_N(ν) (∫J_N dν = 1), described in x = ν/ν0.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Bandpass {
    /// Gaussian of σ_ν = Δν/√(2π) (paper's Δν = ∫J/J(0)), so b = 0.2 ⇒ σ_ν/ν0 = 0.0798.
    Gaussian {
        /// Paper bandwidth b = Δν/ν0.
        bandwidth: f64,
    },
    /// Top-hat of full width Δν = b ν0 centred on ν0.
    TopHat {
        /// Paper bandwidth b = Δν/ν0.
        bandwidth: f64,
    },
    /// Tabulated response, piecewise linear between samples, normalised.
    Tabulated {
        /// Sample abscissae x = ν/ν0, strictly increasing.
        x: Vec<f64>,
        /// Response (per unit x), normalised so that ∫J dx = 1.
        weight: Vec<f64>,
    },
}

/// Checks a paper bandwidth: 0 < b < 2 (a top-hat's lower edge must stay above ν = 0).
pub(crate) fn check_bandwidth(bandwidth: f64) -> Result<f64, PhysicsError> {
    if bandwidth.is_finite() && bandwidth > 0.0 && bandwidth < 2.0 {
        Ok(bandwidth)
    } else {
        Err(PhysicsError::OutOfRange {
            parameter: "bandwidth",
            value: bandwidth,
            reason: "must be in (0, 2) (paper convention Δν/ν0)",
        })
    }
}

fn table_error(line: usize, reason: impl Into<String>) -> PhysicsError {
    PhysicsError::Table {
        what: "bandpass",
        line,
        reason: reason.into(),
    }
}

/// Content of one table line without its `#` comment; `None` for blank lines.
fn row_content(raw: &str) -> Option<&str> {
    let content = raw.split('#').next().unwrap_or("").trim();
    (!content.is_empty()).then_some(content)
}

/// 1-based line numbers of the data rows of a table.
fn lines_of_rows(text: &str) -> Vec<usize> {
    text.lines()
        .enumerate()
        .filter(|(_, raw)| row_content(raw).is_some())
        .map(|(i, _)| i + 1)
        .collect()
}

/// Parses a two-column text table "frequency in GHz, value" (`#` comments, whitespace or
/// commas between columns, extra columns ignored) into (x = ν/ν0, value). Errors name
/// the line: unparsable or missing numbers, frequency ≤ 0, frequencies not increasing.
pub(crate) fn parse_table(
    text: &str,
    what: &'static str,
    nu0_ghz: f64,
    value_name: &str,
) -> Result<(Vec<f64>, Vec<f64>), PhysicsError> {
    let error = |line: usize, reason: String| PhysicsError::Table { what, line, reason };
    let (mut x, mut values) = (Vec::new(), Vec::new());
    for (index, raw) in text.lines().enumerate() {
        let line = index + 1;
        let Some(content) = row_content(raw) else {
            continue;
        };
        let mut fields = content
            .split(|c: char| c.is_whitespace() || c == ',')
            .filter(|f| !f.is_empty());
        let mut number = |name: &str| -> Result<f64, PhysicsError> {
            let field = fields
                .next()
                .ok_or_else(|| error(line, format!("missing {name} column")))?;
            field
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| error(line, format!("{name} {field:?} is not a number")))
        };
        let frequency = number("frequency")?;
        let value = number(value_name)?;
        if frequency <= 0.0 {
            return Err(error(
                line,
                format!("frequency {frequency} GHz must be > 0"),
            ));
        }
        if let Some(&previous) = x.last()
            && frequency / nu0_ghz <= previous
        {
            return Err(error(
                line,
                format!("frequency {frequency} GHz does not increase"),
            ));
        }
        x.push(frequency / nu0_ghz);
        values.push(value);
    }
    Ok((x, values))
}

impl Bandpass {
    /// Gaussian band of paper bandwidth `bandwidth` (error unless 0 < b < 2).
    pub fn gaussian(bandwidth: f64) -> Result<Self, PhysicsError> {
        Ok(Self::Gaussian {
            bandwidth: check_bandwidth(bandwidth)?,
        })
    }

    /// Top-hat band of paper bandwidth `bandwidth` (error unless 0 < b < 2).
    pub fn top_hat(bandwidth: f64) -> Result<Self, PhysicsError> {
        Ok(Self::TopHat {
            bandwidth: check_bandwidth(bandwidth)?,
        })
    }

    /// Parses a two-column text table (frequency in GHz, weight; `#` comments) and
    /// expresses it in x = ν/ν0. Errors on fewer than 2 rows, non-increasing frequencies,
    /// negative weights, zero total weight or unparsable lines (with the line number).
    /// Columns are separated by whitespace or commas; extra columns are ignored. The
    /// response is zero outside the table and linear between its rows.
    pub fn from_table(text: &str, nu0_ghz: f64) -> Result<Self, PhysicsError> {
        crate::planck::check_positive("nu0_ghz", nu0_ghz)?;
        let (x, weight) = parse_table(text, "bandpass", nu0_ghz, "weight")?;
        if let Some(i) = weight.iter().position(|&w| w < 0.0) {
            return Err(table_error(
                lines_of_rows(text)[i],
                format!("weight {} must be ≥ 0", weight[i]),
            ));
        }
        Self::tabulated(x, weight)
    }

    /// Tabulated band from samples in x = ν/ν0 (any positive scale of weights; they are
    /// normalised here). Errors as [`Bandpass::from_table`] (line 0: the table as a whole).
    pub fn tabulated(x: Vec<f64>, weight: Vec<f64>) -> Result<Self, PhysicsError> {
        if x.len() != weight.len() {
            return Err(table_error(0, "x and weight lengths differ"));
        }
        if x.len() < 2 {
            return Err(table_error(
                0,
                format!("needs at least 2 rows, found {}", x.len()),
            ));
        }
        if x.windows(2).any(|p| p[1] <= p[0]) || x[0] <= 0.0 {
            return Err(table_error(
                0,
                "frequencies must be positive and increasing",
            ));
        }
        if weight.iter().any(|w| !(w.is_finite() && *w >= 0.0)) {
            return Err(table_error(0, "weights must be finite and ≥ 0"));
        }
        let total = trapezoid(&x, &weight);
        if total <= 0.0 {
            return Err(table_error(0, "total weight is zero"));
        }
        let weight: Vec<f64> = weight.into_iter().map(|w| w / total).collect();
        let band = Self::Tabulated { x, weight };
        if band.density(1.0) <= 0.0 {
            return Err(table_error(
                0,
                "zero response at ν0: the paper bandwidth ∫J/J(ν0) is undefined",
            ));
        }
        Ok(band)
    }

    /// Paper bandwidth b = ∫J dν / (ν0 J(ν0)).
    pub fn bandwidth(&self) -> f64 {
        match self {
            Self::Gaussian { bandwidth } | Self::TopHat { bandwidth } => *bandwidth,
            Self::Tabulated { .. } => 1.0 / self.density(1.0),
        }
    }

    /// The same shape stretched about ν0 to paper bandwidth `bandwidth`
    /// (J_k(x) = J(1 + (x − 1)/k)/k). Errors if a table would reach ν ≤ 0.
    pub fn stretched(&self, bandwidth: f64) -> Result<Self, PhysicsError> {
        match self {
            Self::Gaussian { .. } => Self::gaussian(bandwidth),
            Self::TopHat { .. } => Self::top_hat(bandwidth),
            Self::Tabulated { x, weight } => {
                if !(bandwidth.is_finite() && bandwidth > 0.0) {
                    return Err(check_bandwidth(bandwidth).unwrap_err());
                }
                let k = bandwidth / self.bandwidth();
                let x: Vec<f64> = x.iter().map(|x| 1.0 + k * (x - 1.0)).collect();
                if x[0] <= 0.0 {
                    return Err(PhysicsError::OutOfRange {
                        parameter: "bandwidth",
                        value: bandwidth,
                        reason: "stretches the tabulated band below ν = 0",
                    });
                }
                Self::tabulated(x, weight.clone())
            }
        }
    }

    /// Largest paper bandwidth [`Bandpass::stretched`] accepts (exclusive): 2 for the
    /// analytic shapes, b/(1 − x_min) for a table starting at x_min < 1.
    pub fn max_stretch_bandwidth(&self) -> f64 {
        match self {
            Self::Tabulated { x, .. } if x[0] < 1.0 => {
                (0.999 * self.bandwidth() / (1.0 - x[0])).min(2.0)
            }
            _ => 2.0,
        }
    }

    /// Relative Gaussian width σ_ν/ν0 = b/√(2π) (Gaussian bands only).
    pub fn sigma_x(&self) -> Option<f64> {
        match self {
            Self::Gaussian { bandwidth } => Some(bandwidth / (2.0 * PI).sqrt()),
            _ => None,
        }
    }

    /// Normalised response J_N per unit x at x = ν/ν0.
    pub fn density(&self, x: f64) -> f64 {
        match self {
            Self::Gaussian { bandwidth } => {
                let s = bandwidth / (2.0 * PI).sqrt();
                let t = (x - 1.0) / s;
                (-0.5 * t * t).exp() / (s * (2.0 * PI).sqrt())
            }
            Self::TopHat { bandwidth } => {
                if (x - 1.0).abs() <= 0.5 * bandwidth {
                    1.0 / bandwidth
                } else {
                    0.0
                }
            }
            Self::Tabulated { x: xs, weight } => interpolate(xs, weight, x),
        }
    }

    /// True when J_N(1 + t) = J_N(1 − t): the approximate kernel is then symmetric about
    /// u0 along u0 (no centroid shift).
    pub fn is_symmetric(&self) -> bool {
        !matches!(self, Self::Tabulated { .. })
    }

    /// Support [lo, hi] in x; Gaussians cut at ±`cut` σ and clipped at x = 0.
    pub(crate) fn support(&self, cut: f64) -> (f64, f64) {
        match self {
            Self::Gaussian { .. } => {
                let s = self.sigma_x().unwrap_or(0.0);
                ((1.0 - cut * s).max(0.0), 1.0 + cut * s)
            }
            Self::TopHat { bandwidth } => (1.0 - 0.5 * bandwidth, 1.0 + 0.5 * bandwidth),
            Self::Tabulated { x, .. } => (x[0], x[x.len() - 1]),
        }
    }

    /// Quadrature nodes and weights in x for ∫ f(x) J_N dx ≈ Σ w_i f(x_i) with Σ w_i = 1.
    /// `n` is the number of nodes; the same rule feeds the MC frequency grid.
    ///
    /// Gaussian: n-point Gauss–Hermite, x_i = 1 + √2 σ t_i, exact for polynomials of
    /// degree 2n − 1 (n = 8 already gives the variance to 10⁻¹⁵, where Gauss–Legendre on
    /// ±6σ is 30% off); its outer nodes reach ±√(2n)σ, so when one of them would fall at
    /// ν ≤ 0 (wide bands, large n) the rule is n-point Gauss–Legendre on ±`GAUSSIAN_CUT`σ
    /// (6σ, clipped at ν = 0) with weights J_N(x_i)·w_i renormalised (good for n ≳ 24).
    /// Top-hat: n-point Gauss–Legendre on the support (exact up to degree 2n − 1).
    /// Tabulated: when n is at
    /// least twice the number of non-zero segments, Gauss–Legendre inside each segment
    /// (nodes shared out as evenly as possible), so kinks never fall inside a panel;
    /// otherwise one rule over the whole support. Returns an empty rule for n = 0.
    pub fn quadrature(&self, n: usize) -> Vec<(f64, f64)> {
        if n == 0 {
            return Vec::new();
        }
        let mut nodes = if let Self::Tabulated { x, weight } = self {
            let active: Vec<usize> = (0..x.len() - 1)
                .filter(|&i| weight[i] > 0.0 || weight[i + 1] > 0.0)
                .collect();
            if n >= 2 * active.len() {
                let (base, extra) = (n / active.len(), n % active.len());
                active
                    .iter()
                    .enumerate()
                    .flat_map(|(k, &i)| {
                        let m = base + usize::from(k < extra);
                        composite(&[x[i], x[i + 1]], m)
                    })
                    .collect()
            } else {
                let lo = x[active[0]];
                let hi = x[active[active.len() - 1] + 1];
                composite(&[lo, hi], n)
            }
        } else {
            if let Some(sigma) = self.sigma_x() {
                let rule = gauss_hermite(n);
                let scale = std::f64::consts::SQRT_2 * sigma;
                if rule.iter().all(|&(t, _)| 1.0 + scale * t > 0.0) {
                    let total: f64 = rule.iter().map(|r| r.1).sum();
                    return rule
                        .iter()
                        .map(|&(t, w)| (1.0 + scale * t, w / total))
                        .collect();
                }
            }
            let (lo, hi) = self.support(GAUSSIAN_CUT);
            composite(&[lo, hi], n)
        };
        for node in &mut nodes {
            node.1 *= self.density(node.0);
        }
        let total: f64 = nodes.iter().map(|n| n.1).sum();
        for node in &mut nodes {
            node.1 /= total;
        }
        nodes
    }

    /// Accurate nodes (x, J_N·dx) for the crate's own integrals: composite 12-point
    /// Gauss–Legendre panels no wider than `max_panel` (in x) and, for tables, breaking
    /// at every table row. Not renormalised: Σ w = ∫J_N over the support (1 to 10⁻¹⁶
    /// unless a wide Gaussian is clipped at ν = 0).
    pub(crate) fn integration_nodes(&self, max_panel: f64) -> Vec<(f64, f64)> {
        let panels_for = |a: f64, b: f64| -> usize {
            (((b - a) / max_panel).ceil() as usize).clamp(1, MAX_PANELS)
        };
        let edges = if let Self::Tabulated { x, weight } = self {
            let mut edges = vec![x[0]];
            for i in 0..x.len() - 1 {
                if weight[i] == 0.0 && weight[i + 1] == 0.0 {
                    edges.push(x[i + 1]);
                    continue;
                }
                let inner = uniform_edges(x[i], x[i + 1], panels_for(x[i], x[i + 1]));
                edges.extend_from_slice(&inner[1..]);
            }
            edges.dedup();
            edges
        } else {
            let (lo, hi) = self.support(GAUSSIAN_CUT_INTEGRALS);
            // Band scale: a Gaussian needs panels ≲ 1.5σ_ν for 12-point accuracy.
            let scale = self.sigma_x().map_or(f64::INFINITY, |s| 1.5 * s);
            let panels = panels_for(lo, hi).max(((hi - lo) / scale).ceil() as usize);
            uniform_edges(lo, hi, panels)
        };
        let mut nodes = composite(&edges, NODES_PER_PANEL);
        nodes.retain(|node| self.density(node.0) > 0.0);
        for node in &mut nodes {
            node.1 *= self.density(node.0);
        }
        nodes
    }

    /// ∫J_N² dx; the litebird_sim bandwidth in units of ν0 is its inverse.
    fn square_integral(&self) -> f64 {
        match self {
            Self::Gaussian { .. } => {
                let s = self.sigma_x().unwrap_or(1.0);
                1.0 / (2.0 * PI.sqrt() * s)
            }
            Self::TopHat { bandwidth } => 1.0 / bandwidth,
            Self::Tabulated { x, weight } => x
                .windows(2)
                .zip(weight.windows(2))
                .map(|(xs, ws)| {
                    (xs[1] - xs[0]) * (ws[0] * ws[0] + ws[0] * ws[1] + ws[1] * ws[1]) / 3.0
                })
                .sum(),
        }
    }

    /// Half-maximum points (x_lo, x_hi): the band "edges" of the QUBIC convention.
    fn half_maximum_edges(&self) -> (f64, f64) {
        match self {
            Self::Gaussian { .. } => {
                let half = (2.0 * 2f64.ln()).sqrt() * self.sigma_x().unwrap_or(0.0);
                (1.0 - half, 1.0 + half)
            }
            Self::TopHat { bandwidth } => (1.0 - 0.5 * bandwidth, 1.0 + 0.5 * bandwidth),
            Self::Tabulated { x, weight } => {
                let half = 0.5 * weight.iter().copied().fold(0.0, f64::max);
                let crossing = |i: usize, j: usize| {
                    // Linear crossing of `half` between rows i (below) and j (at or above).
                    let t = (half - weight[i]) / (weight[j] - weight[i]);
                    x[i] + t * (x[j] - x[i])
                };
                let first = weight.iter().position(|&w| w >= half).unwrap_or(0);
                let last = weight
                    .iter()
                    .rposition(|&w| w >= half)
                    .unwrap_or(x.len() - 1);
                let lo = if first == 0 {
                    x[0]
                } else {
                    crossing(first - 1, first)
                };
                let hi = if last + 1 == x.len() {
                    x[last]
                } else {
                    crossing(last + 1, last)
                };
                (lo, hi)
            }
        }
    }
}

/// ∫ of the piecewise-linear interpolant.
fn trapezoid(x: &[f64], y: &[f64]) -> f64 {
    x.windows(2)
        .zip(y.windows(2))
        .map(|(xs, ys)| 0.5 * (xs[1] - xs[0]) * (ys[0] + ys[1]))
        .sum()
}

/// Piecewise-linear interpolation, zero outside [x_0, x_last].
pub(crate) fn interpolate(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    if x < xs[0] || x > xs[xs.len() - 1] {
        return 0.0;
    }
    let i = xs.partition_point(|&v| v <= x).clamp(1, xs.len() - 1);
    let t = (x - xs[i - 1]) / (xs[i] - xs[i - 1]);
    ys[i - 1] + t * (ys[i] - ys[i - 1])
}

/// How a bandwidth number is defined.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum BandwidthConvention {
    /// The paper's Δν/ν0 with Δν = ∫J dν / J(ν0).
    Paper,
    /// QUBIC: 2(ν_max − ν_min)/(ν_max + ν_min) from the band edges.
    QubicEdges,
    /// litebird_sim: (∫J)² / ∫J² over ν0.
    LitebirdSim,
}

/// Converts a bandwidth value between conventions for a given band shape
/// (`shape` is the band described in the paper's convention; only its shape matters).
///
/// The shape is stretched about ν0 by a factor k, J_k(x) = J(1 + (x − 1)/k)/k; `value`
/// fixes k in the `from` convention and the result is the `to` bandwidth of J_k. Paper
/// and litebird_sim bandwidths scale linearly with k; the QUBIC one,
/// 2k(e_hi − e_lo)/(2 + k(e_lo + e_hi − 2)), does not for asymmetric bands. QUBIC edges
/// are the half-maximum points (exact edges for a top-hat; ν0 ± FWHM/2 for a Gaussian).
/// Gaussian: QUBIC = 0.9394 b, litebird_sim = √2 b; top-hat: all three equal.
pub fn convert_bandwidth(
    value: f64,
    from: BandwidthConvention,
    to: BandwidthConvention,
    shape: &Bandpass,
) -> Result<f64, PhysicsError> {
    if !(value.is_finite() && value > 0.0) {
        return Err(PhysicsError::OutOfRange {
            parameter: "bandwidth",
            value,
            reason: "must be finite and > 0",
        });
    }
    let paper = shape.bandwidth();
    let litebird = 1.0 / shape.square_integral();
    let (lo, hi) = shape.half_maximum_edges();
    let (width, offset) = (hi - lo, lo + hi - 2.0);
    let stretch = match from {
        BandwidthConvention::Paper => value / paper,
        BandwidthConvention::LitebirdSim => value / litebird,
        BandwidthConvention::QubicEdges => {
            let denominator = 2.0 * width - value * offset;
            if denominator <= 0.0 {
                return Err(PhysicsError::OutOfRange {
                    parameter: "bandwidth",
                    value,
                    reason: "no stretch of this band shape has that QUBIC bandwidth",
                });
            }
            2.0 * value / denominator
        }
    };
    Ok(match to {
        BandwidthConvention::Paper => stretch * paper,
        BandwidthConvention::LitebirdSim => stretch * litebird,
        BandwidthConvention::QubicEdges => 2.0 * stretch * width / (2.0 + stretch * offset),
    })
}
