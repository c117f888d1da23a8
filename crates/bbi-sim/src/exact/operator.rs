//! The reconstruction as one linear operator from the visibilities at the band nodes to
//! the band-integrated reconstructed visibilities of every class.
//!
//! Samples are linear in the band integrals Re Y_{p,s}(δ) = Re Σ_f w_f e^{iφ0 δ f(x_f)}
//! V_{p,s}(x_f) (`Sampler::for_each_coefficient`), the unknowns are X̂ = (AᵀA)⁻¹AᵀS, and a
//! broadband visibility is a sum of unknowns. Composing the three gives, for every output
//! row r (class c, component Re/Im of I, Q, U), complex weights H[r; p, f, s] with
//! row r = Re Σ_{p,f,s} H[r; p, f, s] V_{p,s}(x_f).

use nalgebra::{DMatrix, DMatrixView};
use num_complex::Complex64;

use crate::pipeline::Pipeline;

/// Output rows per class: Re, Im of V̂_I, V̂_Q, V̂_U.
pub(crate) const ROWS_PER_CLASS: usize = 6;

/// H, stored target-major as interleaved (re, im) reals: the weights of target
/// t = p·n_freq + f and Stokes s on all rows are `[(t·3 + s)·n_rows..][..n_rows]`
/// complex numbers, contiguous so that one point's targets are a matrix.
#[derive(Debug, Clone)]
pub(crate) struct Operator {
    pub(crate) n_rows: usize,
    weights: Vec<f64>,
    /// Orthonormal basis (n_freq × k) of the frequency dependence of every weight.
    pub(crate) node_basis: DMatrix<f64>,
}

impl Operator {
    pub(crate) fn new(pipeline: &Pipeline) -> Self {
        let broadband = broadband_pinv(pipeline);
        let on_integrals = on_band_integrals(pipeline, &broadband);
        Self {
            n_rows: broadband.nrows(),
            weights: on_nodes(pipeline, &on_integrals),
            node_basis: node_basis(pipeline),
        }
    }

    /// The weights of `count` consecutive targets from `first` as a (6 n_rows) × count
    /// column-major matrix.
    pub(crate) fn targets(&self, first: usize, count: usize) -> DMatrixView<'_, f64> {
        let len = 6 * self.n_rows;
        DMatrixView::from_slice(
            &self.weights[first * len..(first + count) * len],
            len,
            count,
        )
    }
}

/// Rows of (AᵀA)⁻¹Aᵀ summed into the broadband components: row 6c + e is component e of
/// class c (n_rows × N_d).
fn broadband_pinv(pipeline: &Pipeline) -> DMatrix<f64> {
    let pinv = pipeline.solver.pinv();
    let n_classes = pipeline.classes.len();
    let mut out = DMatrix::zeros(ROWS_PER_CLASS * n_classes, pinv.ncols());
    for c in 0..n_classes {
        for e in 0..ROWS_PER_CLASS {
            for col in pipeline.layout.broadband_columns(c, e) {
                let mut row = out.row_mut(ROWS_PER_CLASS * c + e);
                row += pinv.row(col);
            }
        }
    }
    out
}

/// G = P_b M: the rows on the band integrals Re Y_{p,s}(δ), column (p·3 + s)·n_δ + δ + D.
fn on_band_integrals(pipeline: &Pipeline, broadband: &DMatrix<f64>) -> DMatrix<f64> {
    let sampler = &pipeline.sampler;
    let max_delta = sampler.max_delta();
    let n_delta = 2 * max_delta as usize + 1;
    let mut g = DMatrix::zeros(broadband.nrows(), sampler.n_points() * 3 * n_delta);
    for k in 0..pipeline.seq.n_samples() {
        let column = broadband.column(k);
        sampler.for_each_coefficient(&pipeline.seq, k, |p, s, d, coeff| {
            let z = (p * 3 + s) * n_delta + (d + max_delta) as usize;
            g.column_mut(z).axpy(coeff, &column, 1.0);
        });
    }
    g
}

/// Every weight H[r; p, ·, s] is, as a function of the node f, a combination of the rows
/// of the phasor table (Re and Im of w_f e^{iφ0 δ f(x_f)} for every δ), so it lies in
/// their span: an orthonormal basis of it, from the table's singular vectors above
/// rounding (n_freq · ε of the largest). Its size is 1 for achromatic shifters (every
/// row ∝ w_f) and about 13 of 32 for delay lines on a 20% band, which is what makes the
/// per-mode sums cheap.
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

/// H[r; p, f, s] = Σ_δ G[r; p, s, δ] w_f e^{iφ0 δ f(x_f)}, as interleaved (re, im)
/// reals in the [`Operator`] layout: per (point, Stokes) two matrix products of G's
/// n_δ columns with the real and imaginary parts of the phasor table.
fn on_nodes(pipeline: &Pipeline, g: &DMatrix<f64>) -> Vec<f64> {
    let sampler = &pipeline.sampler;
    let (n_rows, n_freq) = (g.nrows(), pipeline.nodes.len());
    let max_delta = sampler.max_delta();
    let n_delta = 2 * max_delta as usize + 1;
    let phasor = |part: fn(Complex64) -> f64| {
        DMatrix::from_fn(n_delta, n_freq, |d, f| {
            part(sampler.phasor(d as i32 - max_delta, f))
        })
    };
    let (re, im) = (phasor(|z| z.re), phasor(|z| z.im));
    let mut weights = vec![0.0; 2 * sampler.n_points() * n_freq * 3 * n_rows];
    for p in 0..sampler.n_points() {
        for s in 0..3 {
            let block = g.columns((p * 3 + s) * n_delta, n_delta);
            let (h_re, h_im) = (block * &re, block * &im);
            for f in 0..n_freq {
                let start = 2 * ((p * n_freq + f) * 3 + s) * n_rows;
                let out = &mut weights[start..start + 2 * n_rows];
                for (r, pair) in out.chunks_exact_mut(2).enumerate() {
                    pair[0] = h_re[(r, f)];
                    pair[1] = h_im[(r, f)];
                }
            }
        }
    }
    weights
}
