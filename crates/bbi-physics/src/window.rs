//! ℓ-independent quadrature grids for the window-function integrals of one instrument.
//!
//! For a kernel K(u0, w) = Σ_x weight(x) Ã_x(x u0 − w) (Gaussian Ã_x of solid angle
//! Ω_x), the w-integral of a product of two beams is exact:
//! ∫ Ã_a(x u0 − w) Ã_b(x' u0 − w) d²w = A exp(−π A u0² (x − x')²), A = Ω_aΩ_b/(Ω_a + Ω_b),
//! with w·û0 centroid u0 C, C = (Ω_a x + Ω_b x')/(Ω_a + Ω_b). So ∫|K|² d²w and its first
//! moment are double integrals over (x, x'), done here in s = x − x' ≥ 0 (symmetry) and
//! m = (x + x')/2. The Gaussian factor exp(−π A u0² s²) narrows as ℓ grows: geometric
//! panels in s (edges s_max·2⁻ᵏ, k ≤ 12) resolve it without an ℓ-dependent grid while its
//! width 1/(u0√(πΩ/2)) exceeds s_max/4096 (ℓ ≲ 6·10⁴ for 15° and a 20% Gaussian band),
//! and the m-panels break at every kink of a tabulated band (x_k ± s/2).

use std::f64::consts::PI;

use crate::bandpass::GAUSSIAN_CUT_INTEGRALS;
use crate::quadrature::{composite, gauss_hermite, gauss_legendre, uniform_edges};
use crate::{Bandpass, Instrument, KernelModel};

/// Geometric s-panels: s_max·2⁻ᵏ for k ≤ this.
const GEOMETRIC_LEVELS: i32 = 12;
/// Gauss–Legendre nodes per s-panel.
const NODES: usize = 8;
/// Smooth m-ranges: 4 panels of this many nodes (a Gaussian band's e^{−(m−1)²/σ²} over
/// ±6σ needs 12 for 10⁻¹¹).
const NODES_SMOOTH_M: usize = 12;
/// Gauss–Hermite nodes in m for a Gaussian band, whose J(m + s/2)J(m − s/2) is exactly
/// e^{−s²/4σ²}e^{−(m−1)²/σ²}/(2πσ²) (used unless ν = 0 is within 6.5σ of ν0).
const NODES_HERMITE_M: usize = 16;
/// Nodes per m-panel between the kinks of a table.
const NODES_BETWEEN_KINKS: usize = 4;
/// Tables with more rows skip the s-kinks at row differences (O(rows²) edges).
const MAX_ROWS_FOR_KINKS: usize = 40;
/// exp(−45) ≈ 3·10⁻²⁰: beyond, a pair no longer contributes.
const CUTOFF: f64 = 45.0;

/// Spectral weight of the kernel at x: J_N(x) × [∂_T B ratio for β̃^T], and Ω_x.
pub(crate) struct Spectral<'a> {
    instrument: &'a Instrument,
    x0: Option<f64>,
}

impl<'a> Spectral<'a> {
    pub(crate) fn new(instrument: &'a Instrument, model: KernelModel) -> Self {
        let x0 = (model == KernelModel::Refined)
            .then(|| crate::planck::planck_x0(instrument.nu0_ghz, instrument.t_cmb_k));
        Self { instrument, x0 }
    }

    fn weight(&self, x: f64) -> f64 {
        self.instrument.bandpass.density(x) * self.spectral_factor(x)
    }

    /// The weight without J_N: the Planck ratio for β̃^T, 1 for β̃.
    fn spectral_factor(&self, x: f64) -> f64 {
        self.x0
            .map_or(1.0, |x0| crate::planck::planck_derivative_ratio(x, x0))
    }

    fn omega(&self, x: f64) -> f64 {
        match self.x0 {
            Some(_) => self.instrument.beam.omega_at(x),
            None => self.instrument.beam.omega_sr,
        }
    }

    fn constant_omega(&self) -> bool {
        self.x0.is_none() || !self.instrument.beam.frequency_scaling
    }
}

/// Rows of a tabulated band (kinks of J), empty otherwise; support edges included.
fn kinks(bandpass: &Bandpass) -> Vec<f64> {
    match bandpass {
        Bandpass::Tabulated { x, .. } => x.clone(),
        Bandpass::TopHat { .. } => {
            let (lo, hi) = bandpass.support(0.0);
            vec![lo, hi]
        }
        Bandpass::Gaussian { .. } => Vec::new(),
    }
}

fn sorted_unique(mut edges: Vec<f64>) -> Vec<f64> {
    edges.sort_by(f64::total_cmp);
    edges.dedup_by(|a, b| (*a - *b).abs() <= 1e-14 * b.abs().max(1.0));
    edges
}

/// s-nodes on [0, s_max] of the pair grid; the row differences of a table are kinks in s.
fn s_nodes(band: &Bandpass, (lo, hi): (f64, f64), rows: &[f64]) -> Vec<(f64, f64)> {
    // J(x)J(x') ∝ e^{−s²/4σ²} for a Gaussian: nothing beyond s = 13.5σ.
    let s_max = band.sigma_x().map_or(hi - lo, |s| (13.5 * s).min(hi - lo));
    let mut s_edges = vec![0.0];
    s_edges.extend((0..=GEOMETRIC_LEVELS).map(|k| s_max * 2f64.powi(-k)));
    if rows.len() <= MAX_ROWS_FOR_KINKS {
        for (i, a) in rows.iter().enumerate() {
            s_edges.extend(rows[i + 1..].iter().map(|b| b - a).filter(|&d| d < s_max));
        }
    }
    composite(&sorted_unique(s_edges), NODES)
}

/// m-panel edges at separation `s`, broken at every kink x_k ± s/2; None where the
/// column is empty (s beyond the band's m-range).
fn m_edges(band: &Bandpass, (lo, hi): (f64, f64), rows: &[f64], s: f64) -> Option<Vec<f64>> {
    let (m_lo, m_hi) = match band.sigma_x() {
        // J(m + s/2) J(m − s/2) ∝ e^{−(m−1)²/σ²}: ±6σ in m is 10⁻¹⁶.
        Some(sigma) => (
            (lo + 0.5 * s).max(1.0 - 6.0 * sigma),
            (hi - 0.5 * s).min(1.0 + 6.0 * sigma),
        ),
        None => (lo + 0.5 * s, hi - 0.5 * s),
    };
    if m_hi <= m_lo {
        return None;
    }
    let mut edges = vec![m_lo, m_hi];
    edges.extend(
        rows.iter()
            .flat_map(|&k| [k - 0.5 * s, k + 0.5 * s])
            .filter(|&m| m > m_lo && m < m_hi),
    );
    let edges = sorted_unique(edges);
    // No kink inside: a smooth range, 4 equal panels.
    Some(if edges.len() == 2 {
        uniform_edges(m_lo, m_hi, 4)
    } else {
        edges
    })
}

/// Pair grid of one instrument and kernel model.
#[derive(Debug)]
pub(crate) struct PairGrid {
    /// s-nodes, ascending.
    s: Vec<f64>,
    /// Per s-node, the range of its m-nodes in `f`, `a`, `c`.
    start: Vec<usize>,
    /// 2 w_s w_m weight(x) weight(x') A: the pair's contribution at u0 = 0.
    f: Vec<f64>,
    a: Vec<f64>,
    c: Vec<f64>,
    /// With one Ω for every x (A = Ω/2, C = m), the m-sums per s-node.
    reduced: Option<(f64, Vec<f64>, Vec<f64>)>,
    a_min: f64,
}

impl PairGrid {
    pub(crate) fn new(instrument: &Instrument, model: KernelModel) -> Self {
        let spectral = Spectral::new(instrument, model);
        let band = &instrument.bandpass;
        let support = band.support(GAUSSIAN_CUT_INTEGRALS);
        let rows = kinks(band);
        let s_nodes = s_nodes(band, support, &rows);
        let rule = if rows.len() > 2 {
            gauss_legendre(NODES_BETWEEN_KINKS)
        } else {
            gauss_legendre(NODES_SMOOTH_M)
        };
        let mut grid = Self::with_capacity(s_nodes.len());
        let hermite = band
            .sigma_x()
            .filter(|sigma| 1.0 - 6.5 * sigma > 0.0)
            .map(|sigma| (sigma, gauss_hermite(NODES_HERMITE_M)));
        for &(s, ws) in &s_nodes {
            if let Some((sigma, hermite_rule)) = &hermite {
                grid.push_hermite_column(s, ws, *sigma, hermite_rule, &spectral);
            } else if let Some(edges) = m_edges(band, support, &rows, s) {
                grid.push_panel_column(s, ws, &edges, &rule, &spectral);
            }
        }
        grid.start.push(grid.f.len());
        if spectral.constant_omega() {
            grid.reduced = Some(grid.reduced_sums(0.5 * instrument.beam.omega_sr));
        }
        grid
    }

    fn with_capacity(columns: usize) -> Self {
        Self {
            s: Vec::with_capacity(columns),
            start: Vec::with_capacity(columns + 1),
            f: Vec::new(),
            a: Vec::new(),
            c: Vec::new(),
            reduced: None,
            a_min: f64::INFINITY,
        }
    }

    /// Opens the m-nodes of s-node `s`: every s-node owns one contiguous range.
    fn begin_column(&mut self, s: f64) {
        self.s.push(s);
        self.start.push(self.f.len());
    }

    /// A Gaussian band's column, in closed form: J(m + s/2)J(m − s/2) is a Gaussian in m.
    fn push_hermite_column(
        &mut self,
        s: f64,
        ws: f64,
        sigma: f64,
        rule: &[(f64, f64)],
        spectral: &Spectral,
    ) {
        let product = (-s * s / (4.0 * sigma * sigma)).exp() / (2.0 * PI * sigma * sigma);
        self.begin_column(s);
        for &(t, wt) in rule {
            let m = 1.0 + sigma * t;
            let (x, xp) = (m + 0.5 * s, m - 0.5 * s);
            let weight = product * spectral.spectral_factor(x) * spectral.spectral_factor(xp);
            self.push_pair(2.0 * ws * sigma * wt * weight, x, xp, spectral);
        }
    }

    /// A column of Gauss–Legendre panels in m between `edges`, J evaluated node by node.
    fn push_panel_column(
        &mut self,
        s: f64,
        ws: f64,
        edges: &[f64],
        rule: &[(f64, f64)],
        spectral: &Spectral,
    ) {
        self.begin_column(s);
        for panel in edges.windows(2) {
            let (mid, half) = (0.5 * (panel[0] + panel[1]), 0.5 * (panel[1] - panel[0]));
            for &(t, wt) in rule {
                let m = mid + half * t;
                let (x, xp) = (m + 0.5 * s, m - 0.5 * s);
                let weight = spectral.weight(x) * spectral.weight(xp);
                self.push_pair(2.0 * ws * half * wt * weight, x, xp, spectral);
            }
        }
    }

    /// With A = `a` for every pair, exp(−π A u0² s²) leaves the m-sums: precompute them.
    fn reduced_sums(&self, a: f64) -> (f64, Vec<f64>, Vec<f64>) {
        let sums = |values: &dyn Fn(usize) -> f64| -> Vec<f64> {
            self.start
                .windows(2)
                .map(|r| (r[0]..r[1]).map(values).sum())
                .collect()
        };
        let r0 = sums(&|j| self.f[j]);
        let r1 = sums(&|j| self.f[j] * self.c[j]);
        (a, r0, r1)
    }

    /// Records the pair (x, x') of quadrature weight × spectral weights `weight`.
    fn push_pair(&mut self, weight: f64, x: f64, xp: f64, spectral: &Spectral) {
        if weight == 0.0 || x <= 0.0 || xp <= 0.0 {
            return;
        }
        let (oa, ob) = (spectral.omega(x), spectral.omega(xp));
        let a = oa * ob / (oa + ob);
        self.f.push(weight * a);
        self.a.push(a);
        self.c.push((oa * x + ob * xp) / (oa + ob));
        self.a_min = self.a_min.min(a);
    }

    /// (∫|K|² d²w in sr², centroid of w·û0 in units of |u0|) at |u0|² = `u02`.
    pub(crate) fn sums(&self, u02: f64) -> (f64, f64) {
        let q0 = PI * u02;
        let (mut power, mut moment) = (0.0, 0.0);
        for (k, &s) in self.s.iter().enumerate() {
            let q = q0 * s * s;
            if q * self.a_min > CUTOFF {
                break;
            }
            if let Some((a, r0, r1)) = &self.reduced {
                let e = (-q * a).exp();
                power += r0[k] * e;
                moment += r1[k] * e;
            } else {
                for j in self.start[k]..self.start[k + 1] {
                    let e = self.f[j] * (-q * self.a[j]).exp();
                    power += e;
                    moment += e * self.c[j];
                }
            }
        }
        (power, moment / power)
    }
}

/// Nodes for K(u0, w = u0) = Σ weight(x) Ω_x exp(−πΩ_x u0² (x − 1)²): geometric panels
/// around x = 1 (the ridge narrows as 1/ℓ), breaking at every kink of the band.
#[derive(Debug)]
pub(crate) struct CentreNodes {
    x: Vec<f64>,
    /// Quadrature weight × spectral weight × Ω_x.
    w: Vec<f64>,
    omega: Vec<f64>,
}

impl CentreNodes {
    pub(crate) fn new(instrument: &Instrument, model: KernelModel) -> Self {
        let spectral = Spectral::new(instrument, model);
        let band = &instrument.bandpass;
        let (lo, hi) = band.support(GAUSSIAN_CUT_INTEGRALS);
        let reach = (1.0 - lo).max(hi - 1.0);
        let mut edges = vec![lo, hi];
        for k in 0..=GEOMETRIC_LEVELS {
            let d = reach * 2f64.powi(-k);
            edges.extend([1.0 - d, 1.0 + d].into_iter().filter(|&x| x > lo && x < hi));
        }
        if lo < 1.0 && 1.0 < hi {
            edges.push(1.0);
        }
        edges.extend(kinks(band).into_iter().filter(|&x| x > lo && x < hi));
        let nodes = composite(&sorted_unique(edges), NODES);
        let mut out = Self {
            x: Vec::with_capacity(nodes.len()),
            w: Vec::with_capacity(nodes.len()),
            omega: Vec::with_capacity(nodes.len()),
        };
        for (x, w) in nodes {
            let weight = spectral.weight(x);
            if weight > 0.0 {
                let omega = spectral.omega(x);
                out.x.push(x);
                out.w.push(w * weight * omega);
                out.omega.push(omega);
            }
        }
        out
    }

    /// K(u0, u0) in sr at |u0|² = `u02`.
    pub(crate) fn value(&self, u02: f64) -> f64 {
        self.x
            .iter()
            .zip(&self.w)
            .zip(&self.omega)
            .map(|((&x, &w), &omega)| w * (-PI * omega * u02 * (x - 1.0) * (x - 1.0)).exp())
            .sum()
    }
}
