//! The largest eigenvalue of a symmetric positive semi-definite operator by Lanczos: the
//! condition number of a triangular factor R as √(λ_max(RᵀR) λ_max(R⁻ᵀR⁻¹)) from
//! matrix-vector products, where an SVD of R costs O(n³) and was the slowest step of the
//! dense solver's set-up at 64 horns.

use nalgebra::{DMatrix, SymmetricEigen};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

use super::dot;

/// Residual bound, relative to the Ritz value θ, at which θ is accepted: θ then lies
/// within this fraction of θ of an eigenvalue of the operator (Parlett, The Symmetric
/// Eigenvalue Problem, §11.5).
const RELATIVE_TOLERANCE: f64 = 1e-10;

/// Steps taken before the test is made on every step; beyond them it is made once the
/// steps have grown by an eighth, so that the k × k eigenproblems of a slow convergence
/// cost O(n³) in all, not O(n⁴).
const EVERY_STEP_UP_TO: usize = 16;

/// λ_max of the n × n symmetric positive semi-definite operator `apply` (x ↦ Mx), by
/// Lanczos with full reorthogonalization from a fixed start vector (so the result is
/// deterministic). Stops when the top Ritz value θ has residual bound β_k|s_k| ≤
/// [`RELATIVE_TOLERANCE`]·θ, on an invariant subspace (β_k = 0), or after n steps
/// (exact). Returns θ (NaN when `apply` returns a non-finite vector) and the steps taken
/// (a diagnostic, read by the tests).
///
/// θ is a Rayleigh quotient, so θ ≤ λ_max up to rounding, and the bound places it within
/// 10⁻¹⁰θ of *an* eigenvalue: of λ_max unless the start vector is nearly orthogonal to
/// its eigenvector. Within a cluster of top eigenvalues narrower than that it may be any
/// of them.
pub(super) fn largest_eigenvalue(
    n: usize,
    mut apply: impl FnMut(&[f64]) -> Vec<f64>,
) -> (f64, usize) {
    let mut basis: Vec<Vec<f64>> = Vec::new();
    let (mut alpha, mut beta) = (Vec::new(), Vec::new());
    let mut v = start_vector(n);
    let mut next_test = 1;
    loop {
        let mut w = apply(&v);
        debug_assert_eq!(w.len(), n);
        alpha.push(dot(&w, &v));
        basis.push(v);
        // Twice is enough to keep the basis orthogonal to rounding (Parlett's "twice is
        // enough"): without it, copies of converged Ritz values appear.
        for _ in 0..2 {
            for b in &basis {
                let c = dot(&w, b);
                w.iter_mut().zip(b).for_each(|(wi, bi)| *wi -= c * bi);
            }
        }
        let norm = dot(&w, &w).sqrt();
        let steps = basis.len();
        // A non-finite w makes its reorthogonalized norm NaN.
        if !norm.is_finite() {
            return (f64::NAN, steps);
        }
        let last_step = norm == 0.0 || steps == n;
        if last_step || steps >= next_test {
            let (theta, last) = top_ritz_pair(&alpha, &beta);
            if last_step || norm * last.abs() <= RELATIVE_TOLERANCE * theta {
                return (theta, steps);
            }
            next_test = if steps < EVERY_STEP_UP_TO {
                steps + 1
            } else {
                steps + steps / 8
            };
        }
        beta.push(norm);
        v = w.into_iter().map(|x| x / norm).collect();
    }
}

/// The largest eigenvalue of the Lanczos tridiagonal (diagonal `alpha`, off-diagonal
/// `beta`) and the last component of its unit eigenvector.
fn top_ritz_pair(alpha: &[f64], beta: &[f64]) -> (f64, f64) {
    let k = alpha.len();
    let t = DMatrix::from_fn(k, k, |i, j| match i.abs_diff(j) {
        0 => alpha[i],
        1 => beta[i.min(j)],
        _ => 0.0,
    });
    let eigen = SymmetricEigen::new(t);
    let top = eigen.eigenvalues.imax();
    (eigen.eigenvalues[top], eigen.eigenvectors[(k - 1, top)])
}

/// A unit vector of zero-mean pseudo-random entries from a fixed seed, so that it has a
/// component along every eigenvector of the design matrices' factors.
fn start_vector(n: usize) -> Vec<f64> {
    let mut rng = StdRng::seed_from_u64(1);
    let raw: Vec<f64> = (0..n).map(|_| rng.random_range(-0.5..0.5)).collect();
    let norm = dot(&raw, &raw).sqrt();
    raw.into_iter().map(|x| x / norm).collect()
}

#[cfg(test)]
mod tests {
    use nalgebra::DVector;

    use super::*;

    /// M = Q diag(λ) Qᵀ with a random-like orthogonal Q (from a QR), so that Lanczos
    /// sees no axis-aligned structure.
    fn symmetric(eigenvalues: &[f64]) -> DMatrix<f64> {
        let n = eigenvalues.len();
        let g = DMatrix::from_fn(n, n, |i, j| {
            ((i * 7919 + j * 104_729) % 1009) as f64 - 504.0
        });
        let q = g.qr().q();
        &q * DMatrix::from_diagonal(&DVector::from_column_slice(eigenvalues)) * q.transpose()
    }

    fn lanczos_of(m: &DMatrix<f64>) -> (f64, usize) {
        largest_eigenvalue(m.nrows(), |x| {
            (m * DVector::from_column_slice(x)).as_slice().to_vec()
        })
    }

    /// Against the dense eigendecomposition, to the tolerance relative to λ_max: a
    /// spread spectrum (the design matrices' factors) and a top gap of 10⁻³ stop well
    /// before n steps; a top cluster 10⁻⁸ wide, wider than the tolerance, must still
    /// give its top member.
    #[test]
    fn largest_eigenvalue_matches_the_dense_eigendecomposition() {
        let n = 300;
        let spread: Vec<f64> = (0..n).map(|i| 1.0 / (1.0 + i as f64).powi(2)).collect();
        let small_gap: Vec<f64> = (0..n)
            .map(|i| match i {
                0 => 1.0,
                1 => 0.999,
                _ => 0.9 * (i as f64 / n as f64),
            })
            .collect();
        let cluster: Vec<f64> = (0..n)
            .map(|i| {
                if i < 4 {
                    1.0 - 2.5e-9 * i as f64
                } else {
                    0.9 * (i as f64 / n as f64)
                }
            })
            .collect();
        for (spectrum, early) in [(spread, true), (small_gap, true), (cluster, false)] {
            let m = symmetric(&spectrum);
            let expected = SymmetricEigen::new(m.clone()).eigenvalues.max();
            let (lambda, steps) = lanczos_of(&m);
            assert!(
                (lambda - expected).abs() <= RELATIVE_TOLERANCE * expected,
                "{lambda} vs {expected} after {steps} steps"
            );
            if early {
                assert!(
                    steps < n / 2,
                    "{steps} steps: the tolerance, not n, stopped it"
                );
            }
        }
    }

    /// Rank deficiency, one dimension, the identity (an invariant subspace at once) and
    /// the zero operator.
    #[test]
    fn degenerate_operators() {
        let deficient: Vec<f64> = (0..200).map(|i| (i % 2 * i) as f64).collect();
        let (lambda, _) = lanczos_of(&symmetric(&deficient));
        assert!((lambda / 199.0 - 1.0).abs() < 1e-12, "{lambda}");
        assert_eq!(lanczos_of(&DMatrix::from_element(1, 1, 3.0)), (3.0, 1));
        let (one, steps) = lanczos_of(&DMatrix::identity(50, 50));
        assert!(
            (one - 1.0).abs() < 1e-14 && steps == 1,
            "{one} after {steps}"
        );
        assert_eq!(lanczos_of(&DMatrix::zeros(20, 20)), (0.0, 1));
    }

    #[test]
    fn a_non_finite_operator_gives_nan() {
        let (lambda, _) = largest_eigenvalue(4, |x| x.iter().map(|v| v * f64::INFINITY).collect());
        assert!(lambda.is_nan());
    }
}
