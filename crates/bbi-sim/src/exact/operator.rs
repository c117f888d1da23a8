//! The reconstruction as one linear operator from the visibilities at the band nodes to
//! the band-integrated reconstructed visibilities of every class.
//!
//! Samples are linear in the band integrals Re Y_{p,s}(δ) = Re Σ_f w_f e^{iφ0 δ f(x_f)}
//! V_{p,s}(x_f) (`Sampler::for_each_coefficient`), the unknowns are X̂ = (AᵀA)⁻¹AᵀS, and a
//! broadband visibility is a sum of unknowns. Composing the three gives, for every output
//! row r, complex weights H[r; p, f, s] with row r = Re Σ_{p,f,s} H[r; p, f, s] V_{p,s}(x_f).
//!
//! Output rows are class-rotated: row (x·2 + part)·n + i is part (Re, Im) of component x
//! (I, E, B on the class's own angle) of the i-th of the n evaluated classes
//! ([`Selection`]), so that a statistic over classes reads contiguous memory.

use nalgebra::DMatrix;

use crate::SimError;
use crate::exact::selection::Selection;
use crate::pipeline::Pipeline;
use crate::threads;

/// Output rows per class: Re, Im of V̂_I, V̂_E, V̂_B.
pub(crate) const ROWS_PER_CLASS: usize = 6;

/// The weights of every baseline point in the node basis, ready for the per-mode sums.
///
/// Each weight H[r; p, ·, s], as a function of the node f, lies in the span of the
/// phasor table's rows (Re and Im of w_f e^{iφ0 δ f(x_f)} for every δ); with V an
/// orthonormal basis of that span (n_freq × k), H_p = A_p Vᵀ up to rounding, so a mode's
/// functional is Σ_p A_p (Vᵀ K_p): k products per point instead of n_freq. k is 1 for
/// achromatic shifters (every row ∝ w_f) and about 13 of 32 for delay lines on a 20%
/// band.
#[derive(Debug, Clone)]
pub(crate) struct Operator {
    /// Output rows, [`ROWS_PER_CLASS`] per class.
    pub(crate) n_rows: usize,
    /// A of the virtual point 2p + m (m = 1: the point's mirrored targets, which see
    /// S̃* and so take H̄): (6 n_rows × k), row ((s·2 + ri)·n_rows + r) holding part ri
    /// (Re, Im) of the weight of output row r on the mode's Stokes s (I, Q, U).
    pub(crate) points: Vec<DMatrix<f64>>,
    /// V row-major: node f's k coefficients at `[f·k..(f + 1)·k]`.
    pub(crate) basis: Vec<f64>,
    /// Size k of the node basis.
    pub(crate) k: usize,
    /// Per output row, its noise variance per σ_s²: the squared norm of its pseudo-inverse
    /// row, since (AᵀA)⁻¹ = (AᵀA)⁻¹Aᵀ·A(AᵀA)⁻¹.
    noise: Vec<f64>,
}

impl Operator {
    pub(crate) fn new(pipeline: &Pipeline, selection: &Selection) -> Result<Self, SimError> {
        let broadband = broadband_pinv(pipeline, selection)?;
        let noise = broadband.row_iter().map(|row| row.norm_squared()).collect();
        let on_integrals = on_band_integrals(pipeline, &broadband);
        let basis = node_basis(pipeline);
        let k = basis.ncols();
        Ok(Self {
            n_rows: broadband.nrows(),
            points: point_weights(pipeline, &on_integrals, &basis),
            basis: (0..basis.nrows())
                .flat_map(|f| (0..k).map(move |q| (f, q)))
                .map(|fq| basis[fq])
                .collect(),
            k,
            noise,
        })
    }

    /// Noise variance per σ_s² of Re + Im of component `x` (I, E, B on the class's angle)
    /// of the `i`-th evaluated class.
    pub(crate) fn noise_variance(&self, x: usize, i: usize) -> f64 {
        let n = self.n_rows / ROWS_PER_CLASS;
        self.noise[2 * x * n + i] + self.noise[(2 * x + 1) * n + i]
    }
}

/// Rows of (AᵀA)⁻¹Aᵀ summed into the broadband components and rotated to I, E, B on each
/// class's angle (E = cos2φ_c Q + sin2φ_c U, B = cos2φ_c U − sin2φ_c Q), in the output
/// row order of [`Operator`] (n_rows × N_d), from the pipeline's solver.
fn broadband_pinv(pipeline: &Pipeline, selection: &Selection) -> Result<DMatrix<f64>, SimError> {
    let n = selection.len();
    let mut combinations = vec![Vec::new(); ROWS_PER_CLASS * n];
    let row = |x: usize, part: usize, i: usize| (x * 2 + part) * n + i;
    for (i, &c) in selection.classes().iter().enumerate() {
        let (sin, cos) = (2.0 * pipeline.classes[c].angle()).sin_cos();
        for part in 0..2 {
            // (output component, Stokes of the unknowns, weight)
            let terms = [
                (0, 0, 1.0),
                (1, 1, cos),
                (1, 2, sin),
                (2, 2, cos),
                (2, 1, -sin),
            ];
            for (x, stokes, weight) in terms {
                for col in pipeline.layout.broadband_columns(c, 2 * stokes + part) {
                    combinations[row(x, part, i)].push((col, weight));
                }
            }
        }
    }
    pipeline.solver.pinv_rows(&combinations)
}

/// Samples whose sampler terms are held at once by [`on_band_integrals`].
pub(crate) const SAMPLE_CHUNK: usize = 1024;

/// G = P_b M: the rows on the band integrals Re Y_{p,s}(δ), column (p·3 + s)·n_δ + δ + D.
/// The points are shared out in contiguous groups, one per thread of the run, each
/// filling its own columns of G; every entry sums its terms in sample order, so G does
/// not depend on the threads. Each group walks every sample's terms and keeps those of
/// its points: a term costs one callback there against n_rows products here.
fn on_band_integrals(pipeline: &Pipeline, broadband: &DMatrix<f64>) -> DMatrix<f64> {
    let n_points = pipeline.sampler.n_points();
    let n_delta = 2 * pipeline.sampler.max_delta() as usize + 1;
    let n_rows = broadband.nrows();
    let mut g = DMatrix::zeros(n_rows, n_points * 3 * n_delta);
    let per_group = n_points.div_ceil(threads::run_threads().min(n_points));
    let group_len = per_group * n_rows * 3 * n_delta;
    let groups = g.as_mut_slice().chunks_mut(group_len).enumerate();
    let groups = groups.map(|(i, out)| (i * per_group, out)).collect();
    threads::map_all(groups, |(first, out)| {
        points_on_band_integrals(pipeline, broadband, first, out);
    });
    g
}

/// The columns of G of the points from `first` on that `out` holds. The sampler's terms
/// are taken [`SAMPLE_CHUNK`] samples at a time (all of them would be 7 GB at 400
/// horns), point by point within a chunk, in sample order within a point: the point's
/// block of G stays in cache while each pinv column is read once per point and chunk and
/// used for all of the sample's terms on it (G and the pinv are larger than L2 from 64
/// horns on).
fn points_on_band_integrals(
    pipeline: &Pipeline,
    broadband: &DMatrix<f64>,
    first: usize,
    out: &mut [f64],
) {
    let sampler = &pipeline.sampler;
    let max_delta = sampler.max_delta();
    let n_delta = 2 * max_delta as usize + 1;
    let n_rows = broadband.nrows();
    let n_points = out.len() / (n_rows * 3 * n_delta);
    let points = first..first + n_points;
    let pinv = broadband.as_slice();
    let mut terms = Vec::new();
    for start in (0..pipeline.seq.n_samples()).step_by(SAMPLE_CHUNK) {
        terms.clear();
        for k in start..(start + SAMPLE_CHUNK).min(pipeline.seq.n_samples()) {
            sampler.for_each_coefficient(&pipeline.seq, k, |p, s, d, coeff| {
                if points.contains(&p) {
                    let z = ((p - first) * 3 + s) * n_delta + (d + max_delta) as usize;
                    terms.push((z as u32, k as u32, coeff));
                }
            });
        }
        let sorted = counting_sort(&terms, n_points, |z| z as usize / (3 * n_delta));
        // Compiled for the CPU's widest vectors (the default target has SSE2 only).
        pulp::Arch::new().dispatch(|| {
            for &(z, k, coeff) in &sorted {
                let (z, k) = (z as usize, k as usize);
                let column = &pinv[k * n_rows..(k + 1) * n_rows];
                for (g, b) in out[z * n_rows..(z + 1) * n_rows].iter_mut().zip(column) {
                    *g += coeff * b;
                }
            }
        });
    }
}

/// `terms` ordered by `key` of their first field (`key` < `n`), stably.
fn counting_sort(
    terms: &[(u32, u32, f64)],
    n: usize,
    key: impl Fn(u32) -> usize,
) -> Vec<(u32, u32, f64)> {
    let mut starts = vec![0usize; n + 1];
    for &(z, _, _) in terms {
        starts[key(z) + 1] += 1;
    }
    for i in 0..n {
        starts[i + 1] += starts[i];
    }
    let mut sorted = vec![(0, 0, 0.0); terms.len()];
    for &term in terms {
        let slot = &mut starts[key(term.0)];
        sorted[*slot] = term;
        *slot += 1;
    }
    sorted
}

/// An orthonormal basis (n_freq × k) of the span of the phasor table's rows, from its
/// singular vectors above rounding (n_freq · ε of the largest).
fn node_basis(pipeline: &Pipeline) -> DMatrix<f64> {
    let sampler = &pipeline.sampler;
    let n_freq = pipeline.nodes.len();
    let max_delta = sampler.max_delta();
    let n_delta = 2 * max_delta as usize + 1;
    let table = DMatrix::from_fn(2 * n_delta, n_freq, |row, f| {
        let z = sampler.phasor((row % n_delta) as i32 - max_delta, f);
        if row < n_delta { z.re } else { z.im }
    });
    let svd = table.svd(false, true);
    let v_t = svd.v_t.expect("requested");
    let largest = svd.singular_values.max();
    let kept: Vec<usize> = (0..svd.singular_values.len())
        .filter(|&i| svd.singular_values[i] > largest * n_freq as f64 * f64::EPSILON)
        .collect();
    DMatrix::from_fn(n_freq, kept.len(), |f, k| v_t[(kept[k], f)])
}

/// A_p = H_p V with H[r; p, f, s] = Σ_δ G[r; p, s, δ] w_f e^{iφ0 δ f(x_f)}: per (point,
/// Stokes) the product of G's n_δ columns with Ψ = Φ V (Φ the phasor table), so H itself
/// is never formed. The mirrored copy negates the imaginary rows (V is real).
fn point_weights(pipeline: &Pipeline, g: &DMatrix<f64>, basis: &DMatrix<f64>) -> Vec<DMatrix<f64>> {
    let sampler = &pipeline.sampler;
    let (n_rows, n_freq, k) = (g.nrows(), pipeline.nodes.len(), basis.ncols());
    let max_delta = sampler.max_delta();
    let n_delta = 2 * max_delta as usize + 1;
    let phasor = |im: bool| {
        DMatrix::from_fn(n_delta, n_freq, |d, f| {
            let z = sampler.phasor(d as i32 - max_delta, f);
            if im { z.im } else { z.re }
        })
    };
    let psi = [phasor(false) * basis, phasor(true) * basis];
    let mut out = Vec::with_capacity(2 * sampler.n_points());
    for p in 0..sampler.n_points() {
        let mut direct = DMatrix::zeros(6 * n_rows, k);
        for s in 0..3 {
            let block = g.columns((p * 3 + s) * n_delta, n_delta);
            for (ri, psi) in psi.iter().enumerate() {
                let start = (s * 2 + ri) * n_rows;
                direct.rows_mut(start, n_rows).copy_from(&(block * psi));
            }
        }
        let mut mirrored = direct.clone();
        for s in 0..3 {
            mirrored.rows_mut((s * 2 + 1) * n_rows, n_rows).neg_mut();
        }
        out.push(direct);
        out.push(mirrored);
    }
    out
}
