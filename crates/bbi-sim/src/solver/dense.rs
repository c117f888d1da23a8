//! The dense solver: the design matrix factored once and reused for every map,
//! X̂ = R⁻¹QᵀS, Cov(X̂) = σ_s² (AᵀA)⁻¹ = σ_s² R⁻¹R⁻ᵀ.
//!
//! The factorization is faer's blocked Householder QR, on every core for a run alone and
//! on one thread for a sweep's point (whose pool runs points in parallel), always on fresh
//! threads of its own ([`isolated`]). Q is never formed: a solve applies its reflectors to
//! the samples, which costs less than forming Q and the pseudo-inverse once the maps are
//! a few (and always for 64 horns and more). The rest of the pipeline keeps nalgebra
//! matrices, copied in and out at the boundary.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::householder::{
    apply_block_householder_sequence_on_the_left_in_place_scratch,
    apply_block_householder_sequence_on_the_left_in_place_with_conj,
};
use faer::linalg::matmul::matmul;
use faer::linalg::matmul::triangular::{self, BlockStructure};
use faer::linalg::solvers::{Qr, SolveLstsq};
use faer::linalg::triangular_solve::{
    solve_lower_triangular_in_place, solve_upper_triangular_in_place,
};
use faer::{Accum, Conj, Mat, MatRef, Par, Side};
use nalgebra::DMatrix;

use super::dot;
use super::lanczos::largest_eigenvalue;
use crate::SimError;
use crate::design::MAX_CONDITION_NUMBER;
use crate::threads::isolated;

/// The factored design matrix: its QR factors, R⁻¹ and condition number.
#[derive(Debug, Clone)]
pub struct DenseQr {
    qr: Qr<f64>,
    r_inv: DMatrix<f64>,
    condition_number: f64,
}

impl DenseQr {
    /// Factors `a` (N_d × n, N_d ≥ n). Error when it is singular or its condition number
    /// (σ_max/σ_min of R, by Lanczos) exceeds [`MAX_CONDITION_NUMBER`].
    pub fn new(a: &DMatrix<f64>) -> Result<Self, SimError> {
        let (m, n) = a.shape();
        // faer's QR factors its own copy: no second one here.
        let (qr, condition_number, r_inv) = isolated(|par| {
            let qr = MatRef::from_column_major_slice(a.as_slice(), m, n).qr();
            let mut r_inv = Mat::<f64>::identity(n, n);
            solve_upper_triangular_in_place(qr.thin_R(), r_inv.as_mut(), par);
            let condition_number = condition_number(qr.thin_R(), r_inv.as_ref(), par);
            (qr, condition_number, to_nalgebra(r_inv.as_ref()))
        });
        if condition_number.is_nan() || condition_number > MAX_CONDITION_NUMBER {
            return Err(SimError::Singular {
                n_unknowns: n,
                condition_number,
            });
        }
        debug_assert!(m >= n);
        Ok(Self {
            qr,
            r_inv,
            condition_number,
        })
    }

    /// σ_max/σ_min of the design matrix.
    pub fn condition_number(&self) -> f64 {
        self.condition_number
    }

    /// Least-squares solutions for every column of `samples` (N_d × n_maps).
    pub fn solve(&self, samples: &DMatrix<f64>) -> DMatrix<f64> {
        isolated(|_| {
            let mut rhs = to_faer(samples);
            self.qr.solve_lstsq_in_place(rhs.as_mut());
            to_nalgebra(rhs.as_ref().subrows(0, self.r_inv.nrows()))
        })
    }

    /// C (AᵀA)⁻¹Aᵀ = C R⁻¹Qᵀ for the rows of combinations `c` (each a few (unknown,
    /// coefficient) pairs): what the linear combinations c·X̂ of the unknowns take from
    /// each sample (rows × N_d), as Q applied to the padded (C R⁻¹)ᵀ.
    pub fn pinv_rows(&self, c: &[Vec<(usize, f64)>]) -> DMatrix<f64> {
        let (m, n, rows) = (self.qr.Q_basis().nrows(), self.r_inv.nrows(), c.len());
        // Row i of C R⁻¹, a sum of a few rows of R⁻¹, as column i.
        let top = DMatrix::from_fn(n, rows, |j, i| {
            c[i].iter().map(|&(row, w)| w * self.r_inv[(row, j)]).sum()
        });
        isolated(|par| {
            let mut out = Mat::<f64>::zeros(m, rows);
            out.as_mut().subrows_mut(0, n).copy_from(to_faer(&top));
            let block = self.qr.Q_coeff().nrows();
            let mut buf = MemBuffer::new(
                apply_block_householder_sequence_on_the_left_in_place_scratch::<f64>(
                    m, block, rows,
                ),
            );
            apply_block_householder_sequence_on_the_left_in_place_with_conj(
                self.qr.Q_basis(),
                self.qr.Q_coeff(),
                Conj::No,
                out.as_mut(),
                par,
                MemStack::new(&mut buf),
            );
            DMatrix::from_fn(rows, m, |i, j| out[(j, i)])
        })
    }

    /// The Gram matrix b_kᵀ(AᵀA)⁻¹b_l = (R⁻ᵀb_k)·(R⁻ᵀb_l) of linear combinations b_k of
    /// unknowns given as (index, coefficient) pairs: their noise covariances per unit σ_s².
    pub fn covariance_of(&self, combinations: &[Vec<(usize, f64)>]) -> Vec<Vec<f64>> {
        let n = self.r_inv.ncols();
        let projected: Vec<Vec<f64>> = combinations
            .iter()
            .map(|c| {
                (0..n)
                    .map(|col| c.iter().map(|&(row, w)| w * self.r_inv[(row, col)]).sum())
                    .collect()
            })
            .collect();
        (projected.iter())
            .map(|a| projected.iter().map(|b| dot(a, b)).collect())
            .collect()
    }
}

/// diag (AᵀA)⁻¹ of a well-conditioned `a` (N_d × n) from the Cholesky factor L of its
/// normal matrix: the squared column norms of L⁻¹. None when AᵀA is not positive
/// definite. Squaring the condition number costs nothing in precision for the
/// monochromatic matrix (cond ≈ 20), and the lower triangle of AᵀA (m n² flops) costs
/// half the flops of a QR.
pub(crate) fn normal_inverse_diagonal(a: &DMatrix<f64>) -> Option<Vec<f64>> {
    let (m, n) = a.shape();
    isolated(|par| {
        let a = MatRef::from_column_major_slice(a.as_slice(), m, n);
        // Its lower triangle only, which is all the Cholesky factorization reads.
        let mut normal = Mat::<f64>::zeros(n, n);
        triangular::matmul(
            normal.as_mut(),
            BlockStructure::TriangularLower,
            Accum::Replace,
            a.transpose(),
            BlockStructure::Rectangular,
            a,
            BlockStructure::Rectangular,
            1.0,
            par,
        );
        let llt = normal.llt(Side::Lower).ok()?;
        let mut l_inv = Mat::<f64>::identity(n, n);
        solve_lower_triangular_in_place(llt.L(), l_inv.as_mut(), par);
        Some((0..n).map(|j| l_inv.col(j).squared_norm_l2()).collect())
    })
}

/// σ_max/σ_min of the triangular factor R (that of A), σ_max(R)·σ_max(R⁻¹) =
/// √(λ_max(RᵀR)·λ_max(R⁻ᵀR⁻¹)) by Lanczos on each (four products with an n × n
/// triangle a step, where an SVD of R costs O(n³)), each at least the largest column
/// norm (an exact lower bound, should the start vector miss the top singular vector).
/// ∞ when R has a zero pivot or R⁻¹ overflows; NaN when R is not finite.
fn condition_number(r: MatRef<'_, f64>, r_inv: MatRef<'_, f64>, par: Par) -> f64 {
    let n = r.nrows();
    let finite = |m: MatRef<'_, f64>| (0..n).all(|j| m.col(j).iter().all(|x| x.is_finite()));
    if !finite(r) {
        return f64::NAN;
    }
    if (0..n).any(|i| r[(i, i)] == 0.0) || !finite(r_inv) {
        return f64::INFINITY;
    }
    let largest_singular_value = |m: MatRef<'_, f64>| {
        let widest = (0..n).map(|j| m.col(j).norm_l2()).fold(0.0, f64::max);
        let (mut y, mut z) = (Mat::<f64>::zeros(n, 1), Mat::<f64>::zeros(n, 1));
        let (lambda, _) = largest_eigenvalue(n, |x| {
            let x = MatRef::from_column_major_slice(x, n, 1);
            matmul(y.as_mut(), Accum::Replace, m, x, 1.0, par);
            matmul(
                z.as_mut(),
                Accum::Replace,
                m.transpose(),
                y.as_ref(),
                1.0,
                par,
            );
            z.col(0).iter().copied().collect()
        });
        lambda.sqrt().max(widest)
    };
    largest_singular_value(r) * largest_singular_value(r_inv)
}

fn to_faer(m: &DMatrix<f64>) -> Mat<f64> {
    MatRef::from_column_major_slice(m.as_slice(), m.nrows(), m.ncols()).to_owned()
}

fn to_nalgebra(m: MatRef<'_, f64>) -> DMatrix<f64> {
    DMatrix::from_fn(m.nrows(), m.ncols(), |i, j| m[(i, j)])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A tall pseudo-random matrix whose last column is the first plus `eps` times noise
    /// (eps = 1e-5: cond ~1e5, like the extended design matrix's sub-band columns).
    fn tall(m: usize, n: usize, eps: f64) -> DMatrix<f64> {
        let noise = |i: usize, j: usize| ((i * 7919 + j * 104_729) % 1009) as f64 / 1009.0 - 0.5;
        DMatrix::from_fn(m, n, |i, j| {
            if j + 1 == n {
                noise(i, 0) + eps * noise(i, n)
            } else {
                noise(i, j)
            }
        })
    }

    /// The nonzero entries of each row of `c`.
    fn sparse_rows(c: &DMatrix<f64>) -> Vec<Vec<(usize, f64)>> {
        c.row_iter()
            .map(|row| {
                let entries = row.iter().enumerate();
                entries
                    .filter(|e| *e.1 != 0.0)
                    .map(|(j, &w)| (j, w))
                    .collect()
            })
            .collect()
    }

    #[test]
    fn pseudo_inverse_matches_nalgebra_svd_and_solves_the_normal_equations() {
        let a = tall(300, 40, 1e-5);
        let solver = DenseQr::new(&a).unwrap();
        let pinv = solver.pinv_rows(&sparse_rows(&DMatrix::identity(40, 40)));
        // Independent reference: nalgebra's SVD pseudo-inverse.
        let reference = a.clone().pseudo_inverse(1e-300).unwrap();
        let diff = (&pinv - &reference).norm() / reference.norm();
        let cond = solver.condition_number();
        assert!(
            cond > 1e4,
            "the test needs an ill-conditioned matrix: {cond}"
        );
        assert!(
            diff < cond * 1e-14,
            "relative difference {diff} at cond {cond:.2e}"
        );
        // (AᵀA) pinv = Aᵀ, to the rounding the condition number allows.
        let residual = (a.transpose() * &a * &pinv - a.transpose()).norm();
        assert!(residual / a.norm().powi(2) < cond * 1e-14, "{residual}");
        // A solve is the pseudo-inverse applied to the samples; a combination's rows are
        // the combination of its rows.
        let samples = DMatrix::from_fn(300, 3, |i, j| ((i * 31 + j * 17) % 23) as f64);
        let solved = solver.solve(&samples);
        assert!((&solved - &pinv * &samples).norm() < cond * 1e-13 * solved.norm());
        let c = DMatrix::from_fn(2, 40, |i, j| if j % 3 == i { 1.0 } else { 0.0 });
        let rows = solver.pinv_rows(&sparse_rows(&c));
        assert!((rows - &c * &pinv).norm() < cond * 1e-14 * pinv.norm());
        let sv = a.singular_values();
        let expected = sv.max() / sv.min();
        assert!((cond / expected - 1.0).abs() < 1e-8, "{cond} vs {expected}");
    }

    /// Lanczos against nalgebra's SVD of A on an ill-conditioned 600 × 200 matrix (both
    /// carry an error of about cond·ε = 2e-11 in σ_min).
    #[test]
    fn condition_number_is_that_of_the_svd() {
        use rand::rngs::StdRng;
        use rand::{RngExt, SeedableRng};
        // `tall`'s modular noise has rank below 200; random entries have not.
        let mut rng = StdRng::seed_from_u64(7);
        let mut a = DMatrix::from_fn(600, 200, |_, _| rng.random_range(-0.5..0.5));
        let nearly_first = a.column(0) + a.column(199) * 1e-5;
        a.set_column(199, &nearly_first);
        let sv = a.singular_values();
        let expected = sv.max() / sv.min();
        let cond = DenseQr::new(&a).unwrap().condition_number();
        assert!(expected > 1e4, "{expected}");
        assert!(
            (cond / expected - 1.0).abs() < 1e-10,
            "{cond} vs {expected}"
        );
    }

    #[test]
    fn variance_is_the_diagonal_of_the_inverse_normal_matrix() {
        let a = tall(200, 12, 1.0);
        let solver = DenseQr::new(&a).unwrap();
        let inverse = (a.transpose() * &a).try_inverse().unwrap();
        for i in 0..12 {
            let v = solver.covariance_of(&[vec![(i, 1.0)]])[0][0];
            assert!((v / inverse[(i, i)] - 1.0).abs() < 1e-8, "{i}: {v}");
        }
        let c = solver.covariance_of(&[vec![(0, 1.0), (3, -2.0)], vec![(5, 1.0)]]);
        let expected = inverse[(0, 0)] + 4.0 * inverse[(3, 3)] - 4.0 * inverse[(0, 3)];
        assert!(
            (c[0][0] / expected - 1.0).abs() < 1e-8,
            "{} vs {expected}",
            c[0][0]
        );
        let cross = inverse[(0, 5)] - 2.0 * inverse[(3, 5)];
        assert!(
            (c[0][1] - cross).abs() < 1e-8 * expected,
            "{} vs {cross}",
            c[0][1]
        );
        assert_eq!(c[0][1], c[1][0]);
    }

    #[test]
    fn normal_inverse_diagonal_is_that_of_the_inverse_normal_matrix() {
        let a = tall(200, 12, 1.0);
        let inverse = (a.transpose() * &a).try_inverse().unwrap();
        let diagonal = normal_inverse_diagonal(&a).unwrap();
        for (i, d) in diagonal.iter().enumerate() {
            assert!((d / inverse[(i, i)] - 1.0).abs() < 1e-10, "{i}: {d}");
        }
        let mut singular = a.clone();
        singular.set_column(3, &a.column(0));
        assert!(normal_inverse_diagonal(&singular).is_none());
    }

    #[test]
    fn rank_deficient_matrix_is_rejected() {
        let mut a = DMatrix::from_fn(10, 3, |i, j| ((i * 7 + j * 3) % 5) as f64);
        a.set_column(2, &(a.column(0) * 2.0));
        let err = DenseQr::new(&a).unwrap_err();
        assert!(
            matches!(err, SimError::Singular { n_unknowns: 3, .. }),
            "{err}"
        );
    }
}
