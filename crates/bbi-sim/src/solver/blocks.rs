//! The structured solver: least squares by CGLS on the implicit design matrix, right-
//! preconditioned by the exact inverse of each baseline class's own block
//! (docs/physics.md, §Structured solver).
//!
//! Each class's columns A_c (N_d × per-class unknowns) are factored A_c = Q_c R_c, and the
//! iteration runs on à = A·M with M = diag(R_c⁻¹): within a class à has orthonormal
//! columns, so the sub-band columns' ill-conditioning (cond ~1e6 for the extended matrix)
//! is removed exactly, and what is left are the couplings between classes, which the
//! independent phase draws of different classes keep weak (singular values of Ã within
//! about 1 ± √(unknowns / N_d)). Normal equations are never formed, so nothing is squared.

use faer::MatRef;
use faer::linalg::triangular_solve::solve_upper_triangular_in_place;
use faer::{Mat, Par};
use nalgebra::DMatrix;

use super::Convergence;
use super::operator::{DesignOperator, WIDTH};
use crate::SimError;
use crate::design::{Layout, MAX_CONDITION_NUMBER};
use crate::phases::PhaseSequence;
use crate::threads::isolated;

/// Relative residual ‖Ãᵀr‖/‖Ãᵀb‖ at which the first pass stops: it bounds the relative
/// error of the whitened solution by about 1e-10 × cond(Ã)² (measured: the broadband
/// visibilities agree with the dense QR to 1e-11 after the refinement pass).
pub const TOLERANCE: f64 = 1e-10;

/// Relative residual at which the conjugate gradients of a variance alone stop
/// ([`BlockCgls::variances_of`]).
const VARIANCE_TOLERANCE: f64 = 1e-6;

/// Largest relative residual accepted when rounding stops an iteration short of
/// [`TOLERANCE`]; above it the solve is an error.
pub const ACCEPTABLE: f64 = 1e-9;

/// Iterations without a new best residual after which an iteration stops.
const STALL: usize = 8;

/// Growth of the residual over its best at which an iteration stops.
const DIVERGED: f64 = 100.0;

/// Targets of one CGLS pass.
#[derive(Debug, Clone, Copy)]
struct Pass {
    /// Relative residual at which it stops.
    tolerance: f64,
    /// Largest relative residual it may end with.
    accept: f64,
}

/// Relative residual of the refinement pass (its error is this fraction of a
/// correction that is itself ~1e-7 of the solution).
const REFINEMENT_TOLERANCE: f64 = 1e-3;

/// Iterations after which a solve that has not reached [`TOLERANCE`] is an error.
pub const MAX_ITERATIONS: usize = 500;

/// One diagonal block of the preconditioner: its columns of A and R⁻¹ of their QR.
#[derive(Debug, Clone)]
struct Block {
    columns: Vec<usize>,
    r_inv: DMatrix<f64>,
}

/// The factored preconditioner and the operator.
#[derive(Debug, Clone)]
pub struct BlockCgls {
    operator: DesignOperator,
    blocks: Vec<Block>,
    /// Unit vector m̂ along M^T m (m = Aᵀ1/N_d, the column means) and the factor β of the
    /// rank-one correction S = I − β m̂m̂ᵀ.
    mean_direction: Vec<f64>,
    beta: f64,
    /// With auto terms: the offset column and every column's mean (0 for the offset), for
    /// the shear T that folds the means into the offset instead of S.
    shear: Option<(usize, Vec<f64>)>,
    condition_number: f64,
}

impl BlockCgls {
    /// Factors every class's block of the design matrix of `layout` on `seq` (and the
    /// auto-term block). Error when a block is singular or the blocks' condition number
    /// exceeds [`MAX_CONDITION_NUMBER`].
    pub fn new(
        layout: Layout,
        seq: &PhaseSequence,
        phi0: f64,
        band_factor: &[f64],
        n_phases: usize,
    ) -> Result<Self, SimError> {
        let operator = DesignOperator::new(layout, seq, phi0, band_factor, n_phases);
        let (blocks, sv_max, sv_min) = isolated(|_| factor_blocks(&operator));
        let condition_number = if sv_min > 0.0 {
            sv_max / sv_min
        } else {
            f64::INFINITY
        };
        if condition_number.is_nan() || condition_number > MAX_CONDITION_NUMBER {
            return Err(SimError::Singular {
                n_unknowns: operator.n_unknowns(),
                condition_number,
            });
        }
        let mut solver = Self {
            operator,
            blocks,
            mean_direction: Vec::new(),
            beta: 0.0,
            shear: None,
            condition_number,
        };
        solver.set_mean_correction();
        Ok(solver)
    }

    /// With centred blocks, MᵀAᵀAM = (I + weak couplings) + N_d m̃m̃ᵀ for m̃ = Mᵀm: the
    /// column means add one rank-one term, whose eigenvalue N_d|m̃|² reaches 1e11 for
    /// chromatic sub-band columns and would stall the iteration at that rounding level.
    /// S = I − β m̂m̂ᵀ with (1 − β)² = 1/(1 + N_d|m̃|²) maps it back to about 1, so the
    /// iteration runs on A·M·S.
    fn set_mean_correction(&mut self) {
        let n_d = self.operator.n_samples();
        let mut means = vec![[0.0; 1]; self.operator.n_unknowns()];
        self.operator
            .apply_transpose(&vec![[1.0 / n_d as f64]; n_d], &mut means);
        if self.operator.layout().auto_terms {
            // The offset column is the constant itself: A·T with T = I − e_o mᵀ has
            // centred columns beside it, exactly, and S is not needed.
            let offset = self.operator.layout().auto_column();
            let mut m: Vec<f64> = means.iter().map(|v| v[0]).collect();
            m[offset] = 0.0;
            self.shear = Some((offset, m));
            return;
        }
        let m = self.map_blocks(&means, true);
        let norm2: f64 = m.iter().map(|v| v[0] * v[0]).sum();
        if norm2 > 0.0 {
            let norm = norm2.sqrt();
            self.mean_direction = m.iter().map(|v| v[0] / norm).collect();
            self.beta = 1.0 - 1.0 / (1.0 + n_d as f64 * norm2).sqrt();
        }
    }

    /// T x (the offset takes −mᵀx) or Tᵀ x (every unknown takes −m_i x_offset).
    fn shear<const W: usize>(&self, mut x: Vec<[f64; W]>, transpose: bool) -> Vec<[f64; W]> {
        let Some((offset, m)) = &self.shear else {
            return x;
        };
        if transpose {
            let o = x[*offset];
            for (xi, &mi) in x.iter_mut().zip(m) {
                for w in 0..W {
                    xi[w] -= mi * o[w];
                }
            }
        } else {
            let mut along = [0.0; W];
            for (xi, &mi) in x.iter().zip(m) {
                for w in 0..W {
                    along[w] += mi * xi[w];
                }
            }
            for w in 0..W {
                x[*offset][w] -= along[w];
            }
        }
        x
    }

    /// S x, column by column.
    fn correct<const W: usize>(&self, mut x: Vec<[f64; W]>) -> Vec<[f64; W]> {
        if self.beta == 0.0 {
            return x;
        }
        let mut along = [0.0; W];
        for (xi, &m) in x.iter().zip(&self.mean_direction) {
            for w in 0..W {
                along[w] += m * xi[w];
            }
        }
        for (xi, &m) in x.iter_mut().zip(&self.mean_direction) {
            for w in 0..W {
                xi[w] -= self.beta * m * along[w];
            }
        }
        x
    }

    /// Bolometer samples N_d.
    pub fn n_samples(&self) -> usize {
        self.operator.n_samples()
    }

    /// σ_max/σ_min over the singular values of all the diagonal blocks R_c: within a
    /// factor cond(Ã) (a few) of the design matrix's own condition number, since
    /// A = Ã·diag(R_c).
    pub fn condition_number(&self) -> f64 {
        self.condition_number
    }

    /// Least-squares solutions for every column of `samples` (N_d × n_maps), in blocks of
    /// [`WIDTH`] maps; error when a block does not converge.
    pub fn solve(&self, samples: &DMatrix<f64>) -> Result<(DMatrix<f64>, Convergence), SimError> {
        let n = self.operator.n_unknowns();
        let mut out = DMatrix::zeros(n, samples.ncols());
        let mut convergence = Convergence::default();
        for first in (0..samples.ncols()).step_by(WIDTH) {
            let width = WIDTH.min(samples.ncols() - first);
            let rhs: Vec<[f64; WIDTH]> = (0..samples.nrows())
                .map(|k| {
                    std::array::from_fn(|w| {
                        if w < width {
                            samples[(k, first + w)]
                        } else {
                            0.0
                        }
                    })
                })
                .collect();
            let (x, block) = self.refined(&rhs)?;
            for (i, row) in x.iter().enumerate() {
                for w in 0..width {
                    out[(i, first + w)] = row[w];
                }
            }
            convergence = convergence.worst(block);
        }
        Ok((out, convergence))
    }

    /// The Gram matrix b_kᵀ(AᵀA)⁻¹b_l of up to [`WIDTH`] combinations b_k of unknowns
    /// (their noise covariances per σ_s²), as g_kᵀ(ÃᵀÃ)⁻¹g_l with g = S Mᵀ Tᵀ b: conjugate
    /// gradients on every combination at once, one column each, so a class's six broadband
    /// components cost one block of iterations; error when one does not converge.
    pub fn covariance_of(
        &self,
        combinations: &[Vec<(usize, f64)>],
    ) -> Result<Vec<Vec<f64>>, SimError> {
        let (g, z) = self.normal_solve(combinations, TOLERANCE)?;
        let n = combinations.len();
        let entry = |k: usize, l: usize| g.iter().zip(&z).map(|(gi, zi)| gi[k] * zi[l]).sum();
        Ok((0..n)
            .map(|k| (0..n).map(|l| entry(k, l)).collect())
            .collect())
    }

    /// Rows b_kᵀ(AᵀA)⁻¹Aᵀ of up to [`WIDTH`] combinations b_k (what b_k·X̂ takes from each
    /// sample), as N_d rows of [`WIDTH`] columns (unused columns 0): A (AᵀA)⁻¹ b =
    /// Ã (ÃᵀÃ)⁻¹ g, the block of conjugate gradients of [`Self::covariance_of`] mapped
    /// through the well-conditioned Ã, so the rows carry its relative error (≤ 1e-9).
    pub fn pinv_rows(
        &self,
        combinations: &[Vec<(usize, f64)>],
    ) -> Result<Vec<[f64; WIDTH]>, SimError> {
        let (_, z) = self.normal_solve(combinations, TOLERANCE)?;
        let mut rows = vec![[0.0; WIDTH]; self.operator.n_samples()];
        self.operator.apply(&self.precondition(&z), &mut rows);
        Ok(rows)
    }

    /// The variances b_kᵀ(AᵀA)⁻¹b_k alone of up to [`WIDTH`] combinations, to
    /// [`VARIANCE_TOLERANCE`]: conjugate gradients minimize the error's energy norm, and a
    /// quadratic form's error is that norm squared, g_kᵀ(z* − z) = ‖z* − z‖²_{ÃᵀÃ}
    /// ≤ cond(ÃᵀÃ)·(‖r‖/‖g‖)² gᵀz, so half the iterations give it to 1e-11.
    pub fn variances_of(&self, combinations: &[Vec<(usize, f64)>]) -> Result<Vec<f64>, SimError> {
        let (g, z) = self.normal_solve(combinations, VARIANCE_TOLERANCE)?;
        Ok((0..combinations.len())
            .map(|k| g.iter().zip(&z).map(|(gi, zi)| gi[k] * zi[k]).sum())
            .collect())
    }

    /// g = S Mᵀ Tᵀ b for up to [`WIDTH`] combinations b and z = (ÃᵀÃ)⁻¹ g, by conjugate
    /// gradients on every column at once (each its own iteration) to a relative residual
    /// `tolerance`; error when one does not converge.
    #[allow(clippy::type_complexity, reason = "the two block vectors of one solve")]
    fn normal_solve(
        &self,
        combinations: &[Vec<(usize, f64)>],
        tolerance: f64,
    ) -> Result<(Vec<[f64; WIDTH]>, Vec<[f64; WIDTH]>), SimError> {
        assert!(combinations.len() <= WIDTH, "at most {WIDTH} combinations");
        let mut c = vec![[0.0; WIDTH]; self.operator.n_unknowns()];
        for (k, combination) in combinations.iter().enumerate() {
            for &(i, v) in combination {
                c[i][k] += v;
            }
        }
        let g = self.precondition_transpose(&c);
        let mut z = vec![[0.0; WIDTH]; g.len()];
        let mut r = g.clone();
        let mut p = r.clone();
        let rr0 = dot(&r);
        let mut rr = rr0;
        // A zero column (a padded slot) is converged from the start.
        let active = |rr: &[f64; WIDTH], w: usize| rr[w] > tolerance * tolerance * rr0[w];
        let mut iterations = 0;
        while (0..WIDTH).any(|w| active(&rr, w)) {
            if iterations == MAX_ITERATIONS {
                let worst = (0..WIDTH).filter(|&w| active(&rr, w));
                let residual = worst.map(|w| (rr[w] / rr0[w]).sqrt()).fold(0.0, f64::max);
                return Err(not_converged(iterations, residual));
            }
            iterations += 1;
            let q = self.normal(&p);
            let pq = dot_pair(&p, &q);
            let alpha: [f64; WIDTH] = std::array::from_fn(|w| {
                if active(&rr, w) && pq[w] > 0.0 {
                    rr[w] / pq[w]
                } else {
                    0.0
                }
            });
            axpy(&mut z, alpha, &p);
            axpy(&mut r, alpha.map(|a| -a), &q);
            let next = dot(&r);
            // A column that stopped keeps p = r, which no longer changes.
            let beta: [f64; WIDTH] = std::array::from_fn(|w| {
                if alpha[w] == 0.0 {
                    0.0
                } else {
                    next[w] / rr[w]
                }
            });
            rr = next;
            for (pi, ri) in p.iter_mut().zip(&r) {
                for w in 0..WIDTH {
                    pi[w] = ri[w] + beta[w] * pi[w];
                }
            }
        }
        Ok((g, z))
    }

    /// CGLS, then one more on the residual b − A x₀ it leaves: y's rounding error, small
    /// as it is, comes back amplified by M in the ill-conditioned directions of a block
    /// (1e-7 of the unknowns for the full matrix), and the second pass, on a right-hand side
    /// that small, removes it.
    fn refined<const W: usize>(
        &self,
        b: &[[f64; W]],
    ) -> Result<(Vec<[f64; W]>, Convergence), SimError> {
        let (mut x, first) = self.cgls(
            b,
            Pass {
                tolerance: TOLERANCE,
                accept: ACCEPTABLE,
            },
        )?;
        let mut r = vec![[0.0; W]; b.len()];
        self.operator.apply(&x, &mut r);
        for (ri, bi) in r.iter_mut().zip(b) {
            for w in 0..W {
                ri[w] = bi[w] - ri[w];
            }
        }
        let (dx, second) = self.cgls(
            &r,
            Pass {
                tolerance: REFINEMENT_TOLERANCE,
                accept: f64::INFINITY,
            },
        )?;
        axpy(&mut x, [1.0; W], &dx);
        Ok((
            x,
            Convergence {
                iterations: first.iterations + second.iterations,
                residual: first.residual,
            },
        ))
    }

    /// CGLS on Ã y = b for one block of maps; x = M S y. It stops at `pass.tolerance`, or
    /// when rounding has stopped its progress (no new best residual in [`STALL`]
    /// iterations, or a residual [`DIVERGED`] times the best), and returns its best
    /// iterate; error when that one is above `pass.accept`.
    fn cgls<const W: usize>(
        &self,
        b: &[[f64; W]],
        pass: Pass,
    ) -> Result<(Vec<[f64; W]>, Convergence), SimError> {
        let mut y = vec![[0.0; W]; self.operator.n_unknowns()];
        let mut r = b.to_vec();
        let mut s = self.gradient(&r);
        let mut p = s.clone();
        let gamma0 = dot(&s);
        let mut gamma = gamma0;
        let mut q = vec![[0.0; W]; self.operator.n_samples()];
        let residual = |gamma: &[f64; W]| {
            (0..W)
                .filter(|&w| gamma0[w] > 0.0)
                .map(|w| (gamma[w] / gamma0[w]).sqrt())
                .fold(0.0, f64::max)
        };
        let mut best = (residual(&gamma), 0, y.clone());
        let mut done = 0;
        for iterations in 1..=MAX_ITERATIONS {
            let now = residual(&gamma);
            if now <= pass.tolerance || iterations > best.1 + STALL || now > DIVERGED * best.0 {
                break;
            }
            done = iterations;
            self.operator.apply(&self.precondition(&p), &mut q);
            let qq = dot(&q);
            let alpha = std::array::from_fn(|w| if qq[w] > 0.0 { gamma[w] / qq[w] } else { 0.0 });
            axpy(&mut y, alpha, &p);
            axpy(&mut r, alpha.map(|a| -a), &q);
            s = self.gradient(&r);
            let next = dot(&s);
            let beta: [f64; W] = std::array::from_fn(|w| {
                if gamma[w] > 0.0 {
                    next[w] / gamma[w]
                } else {
                    0.0
                }
            });
            gamma = next;
            for (pi, si) in p.iter_mut().zip(&s) {
                for w in 0..W {
                    pi[w] = si[w] + beta[w] * pi[w];
                }
            }
            if residual(&gamma) < best.0 {
                best = (residual(&gamma), iterations, y.clone());
            }
        }
        let (residual, _, y) = best;
        if residual > pass.accept {
            return Err(not_converged(done, residual));
        }
        Ok((
            self.precondition(&y),
            Convergence {
                iterations: done,
                residual,
            },
        ))
    }

    /// Ãᵀr = Mᵀ Aᵀ r.
    fn gradient<const W: usize>(&self, r: &[[f64; W]]) -> Vec<[f64; W]> {
        let mut g = vec![[0.0; W]; self.operator.n_unknowns()];
        self.operator.apply_transpose(r, &mut g);
        self.precondition_transpose(&g)
    }

    /// ÃᵀÃ p.
    fn normal<const W: usize>(&self, p: &[[f64; W]]) -> Vec<[f64; W]> {
        let mut q = vec![[0.0; W]; self.operator.n_samples()];
        self.operator.apply(&self.precondition(p), &mut q);
        self.gradient(&q)
    }

    /// T M S x: the rank-one correction, R_c⁻¹ applied to each block's unknowns, then the
    /// shear of the auto terms' offset.
    fn precondition<const W: usize>(&self, x: &[[f64; W]]) -> Vec<[f64; W]> {
        self.shear(self.map_blocks(&self.correct(x.to_vec()), false), false)
    }

    /// S Mᵀ Tᵀ x.
    fn precondition_transpose<const W: usize>(&self, x: &[[f64; W]]) -> Vec<[f64; W]> {
        self.correct(self.map_blocks(&self.shear(x.to_vec(), true), true))
    }

    fn map_blocks<const W: usize>(&self, x: &[[f64; W]], transpose: bool) -> Vec<[f64; W]> {
        let mut out = vec![[0.0; W]; x.len()];
        for block in &self.blocks {
            for (i, &row) in block.columns.iter().enumerate() {
                let o = &mut out[row];
                for (j, &col) in block.columns.iter().enumerate() {
                    let m = if transpose {
                        block.r_inv[(j, i)]
                    } else {
                        block.r_inv[(i, j)]
                    };
                    if m != 0.0 {
                        for w in 0..W {
                            o[w] += m * x[col][w];
                        }
                    }
                }
            }
        }
        out
    }
}

/// QR of every class block (and the auto block): the blocks with R⁻¹, and the largest
/// and smallest singular value over all R.
fn factor_blocks(operator: &DesignOperator) -> (Vec<Block>, f64, f64) {
    let layout = *operator.layout();
    let mut blocks = Vec::with_capacity(layout.n_classes + 1);
    let (mut sv_max, mut sv_min) = (0.0_f64, f64::INFINITY);
    let mut add = |a: &DMatrix<f64>, columns: Vec<usize>| {
        let (m, n) = a.shape();
        let qr = MatRef::from_column_major_slice(a.as_slice(), m, n).qr();
        let r = qr.thin_R();
        // A failed SVD counts as singular (sv_min = 0: refused by the caller).
        let sv = r.singular_values().unwrap_or_default();
        sv_max = sv.iter().copied().fold(sv_max, f64::max);
        sv_min = sv.iter().copied().fold(sv_min, f64::min);
        if sv.is_empty() {
            sv_min = 0.0;
        }
        let mut r_inv = Mat::<f64>::identity(n, n);
        solve_upper_triangular_in_place(r, r_inv.as_mut(), Par::Seq);
        blocks.push(Block {
            columns,
            r_inv: DMatrix::from_fn(n, n, |i, j| r_inv[(i, j)]),
        });
    };
    for c in 0..layout.n_classes {
        let mut a = operator.class_columns(c);
        // Centred columns: their means (nonzero for chromatic sub-band phases) are common
        // to all classes, and left in they would couple every pair of blocks; taken out
        // they leave one rank-one term (one outlier eigenvalue) for the iteration.
        for mut col in a.column_iter_mut() {
            let mean = col.mean();
            col.add_scalar_mut(-mean);
        }
        let columns = (0..layout.per_class())
            .map(|j| layout.class_column(c, j))
            .collect();
        add(&a, columns);
    }
    if let Some(mut a) = operator.auto_columns() {
        // The offset stays the constant; the other two are centred like the classes'.
        for j in 1..3 {
            let mean = a.column(j).mean();
            a.column_mut(j).add_scalar_mut(-mean);
        }
        let col = layout.auto_column();
        add(&a, (col..col + 3).collect());
    }
    (blocks, sv_max, sv_min)
}

fn not_converged(iterations: usize, residual: f64) -> SimError {
    SimError::NotConverged {
        iterations,
        residual,
        tolerance: ACCEPTABLE,
    }
}

/// Column-wise squared norms of a block.
fn dot<const W: usize>(x: &[[f64; W]]) -> [f64; W] {
    dot_pair(x, x)
}

fn dot_pair<const W: usize>(x: &[[f64; W]], y: &[[f64; W]]) -> [f64; W] {
    x.iter().zip(y).fold([0.0; W], |mut acc, (a, b)| {
        for w in 0..W {
            acc[w] += a[w] * b[w];
        }
        acc
    })
}

/// y += a ∘ x, column-wise factors a.
fn axpy<const W: usize>(y: &mut [[f64; W]], a: [f64; W], x: &[[f64; W]]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        for w in 0..W {
            yi[w] += a[w] * xi[w];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::array::HornArray;
    use crate::{PhaseScheme, Reconstruction};
    use rand::SeedableRng;
    use rand::rngs::StdRng;

    /// A 3×3-horn extended layout with auto terms, its sequence and factors.
    fn setup(kind: Reconstruction, auto_terms: bool) -> (Layout, PhaseSequence, f64, Vec<f64>) {
        let array = HornArray {
            side: 3,
            spacing_lambda: 1.0,
        };
        let classes = array.classes();
        let layout = Layout {
            kind,
            n_classes: classes.len(),
            n_sub: 3,
            auto_terms,
        };
        let mut rng = StdRng::seed_from_u64(3);
        let seq = PhaseSequence::draw(
            PhaseScheme::Coherent,
            &array,
            &classes,
            9,
            4 * layout.n_unknowns(),
            &mut rng,
        );
        (
            layout,
            seq,
            2.0 * std::f64::consts::PI / 9.0,
            vec![0.9, 1.0, 1.1],
        )
    }

    fn pseudo(i: usize, w: usize) -> f64 {
        ((i * 7919 + w * 104_729) % 1009) as f64 / 1009.0 - 0.5
    }

    #[test]
    fn operator_and_preconditioner_match_the_dense_matrix() {
        for kind in [
            Reconstruction::Monochromatic,
            Reconstruction::Extended,
            Reconstruction::Full,
        ] {
            let (layout, seq, phi0, factor) = setup(kind, true);
            let a = layout.design_matrix(&seq, phi0, &factor);
            let solver = BlockCgls::new(layout, &seq, phi0, &factor, 9).unwrap();
            let op = &solver.operator;
            let (m, n) = a.shape();
            let x: Vec<[f64; 2]> = (0..n).map(|i| [pseudo(i, 0), pseudo(i, 1)]).collect();
            let y: Vec<[f64; 2]> = (0..m).map(|k| [pseudo(k, 2), pseudo(k, 3)]).collect();
            let mut ax = vec![[0.0; 2]; m];
            op.apply(&x, &mut ax);
            let mut aty = vec![[0.0; 2]; n];
            op.apply_transpose(&y, &mut aty);
            let dense = |v: &[[f64; 2]], w: usize| {
                DMatrix::from_iterator(v.len(), 1, v.iter().map(|r| r[w]))
            };
            for w in 0..2 {
                let expect = &a * dense(&x, w);
                assert!(
                    (dense(&ax, w) - &expect).norm() < 1e-12 * expect.norm(),
                    "{kind:?} A x"
                );
                let expect = a.transpose() * dense(&y, w);
                assert!(
                    (dense(&aty, w) - &expect).norm() < 1e-12 * expect.norm(),
                    "{kind:?} Aᵀ y"
                );
            }
            // Ã = A M S and its transpose are one matrix's two sides.
            let mut q = vec![[0.0; 2]; m];
            op.apply(&solver.precondition(&x), &mut q);
            let g = solver.gradient(&y);
            let lhs: f64 = q.iter().zip(&y).map(|(a, b)| a[0] * b[0]).sum();
            let rhs: f64 = g.iter().zip(&x).map(|(a, b)| a[0] * b[0]).sum();
            assert!(
                (lhs - rhs).abs() < 1e-10 * lhs.abs().max(rhs.abs()),
                "{kind:?}: {lhs} vs {rhs}"
            );
        }
    }

    #[test]
    fn noise_covariance_is_that_of_the_dense_inverse_normal_matrix() {
        let (layout, seq, phi0, factor) = setup(Reconstruction::Extended, true);
        let a = layout.design_matrix(&seq, phi0, &factor);
        let inverse = (a.transpose() * &a).try_inverse().unwrap();
        let solver = BlockCgls::new(layout, &seq, phi0, &factor, 9).unwrap();
        // Six combinations of a few unknowns each (overlapping), as a class's components.
        let combinations: Vec<Vec<(usize, f64)>> = (0..6)
            .map(|k| vec![(k, 1.0), (k + 7, -0.5), (3 * k + 1, pseudo(k, 1))])
            .collect();
        let got = solver.covariance_of(&combinations).unwrap();
        // Each column runs its own conjugate gradients: alone, it gives the same variance.
        let alone = solver.covariance_of(&combinations[2..3]).unwrap();
        assert_eq!(alone[0][0], got[2][2]);
        for (k, ck) in combinations.iter().enumerate() {
            for (l, cl) in combinations.iter().enumerate() {
                let inverse = &inverse;
                let want: f64 = ck
                    .iter()
                    .flat_map(|&(i, u)| cl.iter().map(move |&(j, v)| u * v * inverse[(i, j)]))
                    .sum();
                let scale = (got[k][k] * got[l][l]).sqrt();
                assert!(
                    (got[k][l] - want).abs() < 1e-8 * scale,
                    "({k}, {l}): {} vs {want}",
                    got[k][l]
                );
            }
        }
    }
}
