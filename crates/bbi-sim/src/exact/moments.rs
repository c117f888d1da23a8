//! Exact second moments of the band-integrated visibilities, true and reconstructed,
//! summed mode by mode over the discretized Gaussian sky.
//!
//! Every output is a real functional y = Re Σ_j χ_j·m_j of the sky modes m_j = (T̃, Q̃, Ũ)δ
//! (a target seeing a mirrored mode contributes conj of its weight, since Re z̄ = Re z).
//! For circular complex Gaussian modes E[y y'] = ½ Re Σ_j χ_jᵀ C_j χ̄'_j, and with
//! Q̃ = Ẽ cos2φ − B̃ sin2φ, Ũ = Ẽ sin2φ + B̃ cos2φ the mode covariance C_j splits into
//! its TT, EE, BB and TE parts, kept apart so that an unpolarized or an E-only sky is a
//! sum of the same terms.

use nalgebra::DMatrix;
use num_complex::Complex64;

use crate::exact::operator::{Operator, ROWS_PER_CLASS};
use crate::pipeline::Pipeline;
use crate::sky::{ModeEntry, ModeMoments};
use crate::spectrum::Spectrum;

/// Contributions of the TT, EE, BB and TE parts of the sky spectrum to one moment.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct Parts(pub(crate) [f64; 4]);

impl Parts {
    pub(crate) fn total(&self) -> f64 {
        self.0.iter().sum()
    }

    pub(crate) fn tt(&self) -> f64 {
        self.0[0]
    }

    pub(crate) fn ee(&self) -> f64 {
        self.0[1]
    }
}

/// Exact moments of one class's band-integrated visibilities (μK² sr²), components
/// [I, E, B] with E/B rotated on the class's own angle.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct ClassMoments {
    /// E|V̂_X|².
    pub(crate) rec: [Parts; 3],
    /// E|V_X|².
    pub(crate) truth: [Parts; 3],
    /// E|V̂_X − V_X|².
    pub(crate) err: [Parts; 3],
    /// E Re(V̂_I V̂_E*).
    pub(crate) rec_te: Parts,
    /// E Re(V_I V_E*).
    pub(crate) truth_te: Parts,
    /// E|V_B|² for a sky holding only the r = 1 tensor BB.
    pub(crate) tensor_bb: f64,
    /// E|V_B|² for a sky holding only the lensing BB.
    pub(crate) lensing_bb: f64,
}

/// A functional's projections on the mode's T, E and B parts: (χ_I, ε·χ, β·χ).
type Projection = [Complex64; 3];

/// The B-mode templates seen by every mode (C_ℓ δ² of each).
pub(crate) struct Templates<'a> {
    pub(crate) tensor: &'a Spectrum,
    pub(crate) lensing: &'a Spectrum,
}

/// Per-class exact moments of the pipeline's configuration.
pub(crate) fn class_moments(
    pipeline: &Pipeline,
    operator: &Operator,
    templates: &Templates<'_>,
) -> Vec<ClassMoments> {
    let n_classes = pipeline.classes.len();
    let n_freq = pipeline.nodes.len();
    let weights: Vec<f64> = pipeline.nodes.iter().map(|n| n.w).collect();
    let angles: Vec<(f64, f64)> = pipeline
        .classes
        .iter()
        .map(|c| (2.0 * c.angle()).sin_cos())
        .collect();
    let (starts, entries) = pipeline.engine.entries_by_mode();
    let step2 = pipeline.uv_step * pipeline.uv_step;
    let mut out = vec![ClassMoments::default(); n_classes];
    let point_weights = PointWeights::new(pipeline, operator);
    let mut chi = vec![0.0; 6 * operator.n_rows];
    let mut truth = vec![(0.0, 0.0); n_classes];
    for (j, mode) in pipeline.engine.mode_moments().iter().enumerate() {
        let here = &entries[starts[j]..starts[j + 1]];
        mode_chi(here, n_freq, &point_weights, &mut chi);
        let chi = &chi[..];
        let touched = truth_kernels(here, n_freq, n_classes, &weights, &mut truth);
        let tensor = templates.tensor.cl(mode.ell).bb * step2;
        let lensing = templates.lensing.cl(mode.ell).bb * step2;
        for (c, moments) in out.iter_mut().enumerate() {
            let rows = class_rows(chi, operator.n_rows, c, angles[c], mode);
            if truth[c] == (0.0, 0.0) {
                add_reconstructed(moments, &rows, mode);
            } else {
                let true_rows = true_rows(truth[c], angles[c], mode);
                add_class(moments, &rows, &true_rows, mode, (tensor, lensing));
            }
        }
        for c in touched {
            truth[c] = (0.0, 0.0);
        }
    }
    out
}

/// The weights of each baseline point in the node basis V: A_p = H_p V (6 n_rows × k,
/// H_p the point's n_freq targets), direct and conjugated. H_p = A_p Vᵀ up to rounding,
/// so a mode's χ is Σ_p A_p (Vᵀ K_p,j): k products per point instead of n_freq.
struct PointWeights {
    direct: Vec<DMatrix<f64>>,
    mirrored: Vec<DMatrix<f64>>,
    /// The basis V row-major (node f's k coefficients at `[f·k..]`).
    basis: Vec<f64>,
    k: usize,
}

impl PointWeights {
    fn new(pipeline: &Pipeline, operator: &Operator) -> Self {
        let n_freq = pipeline.nodes.len();
        let direct: Vec<DMatrix<f64>> = (0..pipeline.sampler.n_points())
            .map(|p| operator.targets(p * n_freq, n_freq) * &operator.node_basis)
            .collect();
        // V is real, so H̄_p V is A_p with its imaginary parts (odd rows) negated.
        let mirrored = direct
            .iter()
            .map(|a| {
                DMatrix::from_fn(a.nrows(), a.ncols(), |r, q| {
                    if r % 2 == 1 { -a[(r, q)] } else { a[(r, q)] }
                })
            })
            .collect();
        let v = &operator.node_basis;
        Self {
            direct,
            mirrored,
            basis: (0..v.nrows())
                .flat_map(|f| (0..v.ncols()).map(move |q| v[(f, q)]))
                .collect(),
            k: v.ncols(),
        }
    }
}

/// χ of every row for one mode (interleaved re, im): Σ over its kernel samples of K·H
/// (H̄ when mirrored), taken point by point through the node basis. The mode's samples
/// come in target order, so each point's are consecutive.
fn mode_chi(here: &[ModeEntry], n_freq: usize, weights: &PointWeights, chi: &mut [f64]) {
    chi.fill(0.0);
    let k = weights.k;
    let width = chi.len();
    let mut reduced = vec![0.0; 2 * k];
    for run in here.chunk_by(|a, b| a.target as usize / n_freq == b.target as usize / n_freq) {
        let p = run[0].target as usize / n_freq;
        reduced.fill(0.0);
        for e in run {
            let (f, half) = (e.target as usize % n_freq, usize::from(e.mirrored) * k);
            let basis = &weights.basis[f * k..(f + 1) * k];
            for (r, v) in reduced[half..half + k].iter_mut().zip(basis) {
                *r += v * e.kernel;
            }
        }
        for (q, &r) in reduced.iter().enumerate().filter(|(_, r)| **r != 0.0) {
            let a = if q < k {
                &weights.direct[p]
            } else {
                &weights.mirrored[p]
            };
            let column = &a.as_slice()[(q % k) * width..(q % k + 1) * width];
            for (x, w) in chi.iter_mut().zip(column) {
                *x += r * w;
            }
        }
    }
}

/// Band-weighted kernels (Σ w_f K direct, Σ w_f K mirrored) of the true broadband
/// visibility of each class touching the mode; returns the classes touched.
fn truth_kernels(
    here: &[ModeEntry],
    n_freq: usize,
    n_classes: usize,
    weights: &[f64],
    truth: &mut [(f64, f64)],
) -> Vec<usize> {
    let mut touched = Vec::new();
    for e in here {
        let (point, node) = (e.target as usize / n_freq, e.target as usize % n_freq);
        if point >= n_classes {
            continue; // the zero baseline of the auto terms is no class
        }
        let slot = &mut truth[point];
        if *slot == (0.0, 0.0) {
            touched.push(point);
        }
        if e.mirrored {
            slot.1 += weights[node] * e.kernel;
        } else {
            slot.0 += weights[node] * e.kernel;
        }
    }
    touched
}

/// Projections of class c's reconstructed [I, E, B] × [Re, Im] rows.
fn class_rows(
    chi: &[f64],
    n_rows: usize,
    c: usize,
    (s2c, c2c): (f64, f64),
    mode: &ModeMoments,
) -> [[Projection; 2]; 3] {
    let project = |row: usize| -> Projection {
        let at = |i: usize| Complex64::new(chi[2 * i], chi[2 * i + 1]);
        let v = [at(row), at(n_rows + row), at(2 * n_rows + row)];
        stokes_projection(v, mode)
    };
    let base = ROWS_PER_CLASS * c;
    [0, 1]
        .map(|part| {
            let (i, q, u) = (
                project(base + part),
                project(base + 2 + part),
                project(base + 4 + part),
            );
            [i, rotate(q, u, c2c, s2c), rotate(u, q, c2c, -s2c)]
        })
        .transpose3()
}

/// (χ_I, cos2φ χ_Q + sin2φ χ_U, −sin2φ χ_Q + cos2φ χ_U) on the mode's angle.
fn stokes_projection(v: [Complex64; 3], mode: &ModeMoments) -> Projection {
    [
        v[0],
        mode.cos2 * v[1] + mode.sin2 * v[2],
        -mode.sin2 * v[1] + mode.cos2 * v[2],
    ]
}

/// a cos + b sin, element-wise: E = c2 Q + s2 U and B = c2 U − s2 Q on the class angle.
fn rotate(a: Projection, b: Projection, cos: f64, sin: f64) -> Projection {
    [0, 1, 2].map(|k| cos * a[k] + sin * b[k])
}

/// Projections of the true [I, E, B] × [Re, Im] rows from the band kernels (τ_d, τ_m):
/// Re V_s has χ = (τ_d + τ_m) on Stokes s, Im V_s has χ = i(τ_m − τ_d).
fn true_rows(
    (direct, mirrored): (f64, f64),
    (s2c, c2c): (f64, f64),
    mode: &ModeMoments,
) -> [[Projection; 2]; 3] {
    let parts = [
        Complex64::new(direct + mirrored, 0.0),
        Complex64::new(0.0, mirrored - direct),
    ];
    [0, 1]
        .map(|part| {
            let tau = parts[part];
            let zero = Complex64::default();
            let q = stokes_projection([zero, tau, zero], mode);
            let u = stokes_projection([zero, zero, tau], mode);
            let i = stokes_projection([tau, zero, zero], mode);
            [i, rotate(q, u, c2c, s2c), rotate(u, q, c2c, -s2c)]
        })
        .transpose3()
}

/// [part][component] → [component][part].
trait Transpose3 {
    fn transpose3(self) -> [[Projection; 2]; 3];
}

impl Transpose3 for [[Projection; 3]; 2] {
    fn transpose3(self) -> [[Projection; 2]; 3] {
        [0, 1, 2].map(|x| [self[0][x], self[1][x]])
    }
}

/// ½ Re(a C b̄) split into the TT, EE, BB, TE parts of the mode covariance.
fn cross(a: &Projection, b: &Projection, mode: &ModeMoments) -> Parts {
    let re = |x: Complex64, y: Complex64| (x * y.conj()).re;
    Parts([
        0.5 * re(a[0], b[0]) * mode.tt,
        0.5 * re(a[1], b[1]) * mode.ee,
        0.5 * re(a[2], b[2]) * mode.bb,
        0.5 * (re(a[0], b[1]) + re(a[1], b[0])) * mode.te,
    ])
}

/// Σ over the Re and Im rows of [`cross`].
fn moment(rows: &[Projection; 2], other: &[Projection; 2], mode: &ModeMoments) -> Parts {
    let (a, b) = (
        cross(&rows[0], &other[0], mode),
        cross(&rows[1], &other[1], mode),
    );
    Parts([0, 1, 2, 3].map(|k| a.0[k] + b.0[k]))
}

impl std::ops::AddAssign for Parts {
    fn add_assign(&mut self, other: Self) {
        for (x, y) in self.0.iter_mut().zip(other.0) {
            *x += y;
        }
    }
}

/// [`add_class`] for a mode that the class's true visibility does not see (truth = 0,
/// so the error is the reconstruction itself).
fn add_reconstructed(moments: &mut ClassMoments, rec: &[[Projection; 2]; 3], mode: &ModeMoments) {
    for (x, rows) in rec.iter().enumerate() {
        let m = moment(rows, rows, mode);
        moments.rec[x] += m;
        moments.err[x] += m;
    }
    moments.rec_te += moment(&rec[0], &rec[1], mode);
}

fn add_class(
    moments: &mut ClassMoments,
    rec: &[[Projection; 2]; 3],
    truth: &[[Projection; 2]; 3],
    mode: &ModeMoments,
    (tensor, lensing): (f64, f64),
) {
    for (x, (rows, true_rows)) in rec.iter().zip(truth).enumerate() {
        moments.rec[x] += moment(rows, rows, mode);
        moments.truth[x] += moment(true_rows, true_rows, mode);
        let err = [0, 1].map(|part| [0, 1, 2].map(|k| rows[part][k] - true_rows[part][k]));
        moments.err[x] += moment(&err, &err, mode);
    }
    moments.rec_te += moment(&rec[0], &rec[1], mode);
    moments.truth_te += moment(&truth[0], &truth[1], mode);
    for row in &truth[2] {
        let b = row[2].norm_sqr();
        moments.tensor_bb += 0.5 * b * tensor;
        moments.lensing_bb += 0.5 * b * lensing;
    }
}
