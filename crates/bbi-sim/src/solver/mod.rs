//! Least-squares reconstruction of one design matrix, set up once per configuration and
//! reused for every map: the dense QR (the reference) or the structured,
//! block-preconditioned CGLS that scales to QUBIC-size arrays; both give the exact engine
//! its pseudo-inverse rows.

mod blocks;
mod dense;
mod lanczos;
mod operator;

use bbi_results::SolverChoice;
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use crate::SimError;
use crate::design::Layout;
use crate::phases::PhaseSequence;

pub use blocks::{BlockCgls, MAX_ITERATIONS, TOLERANCE};
pub use dense::DenseQr;
pub(crate) use dense::normal_inverse_diagonal;
pub(crate) use operator::WIDTH;

/// Unknowns above which [`SolverChoice::Auto`] solves iteratively: the crossing point of
/// the two solvers' Monte-Carlo times (docs/physics.md, §Structured solver).
pub const DENSE_MAX_UNKNOWNS: usize = 5000;

/// Whether `choice` solves a design matrix of `n_unknowns` columns iteratively.
pub fn is_iterative(choice: SolverChoice, n_unknowns: usize) -> bool {
    match choice {
        SolverChoice::Auto => n_unknowns > DENSE_MAX_UNKNOWNS,
        SolverChoice::Dense => false,
        SolverChoice::Iterative => true,
    }
}

/// How a solve ended: iterations of the slowest block of maps and its final relative
/// residual ‖Ãᵀr‖/‖Ãᵀb‖ (0 and 0 for the direct solver).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Convergence {
    /// Iterations.
    pub iterations: usize,
    /// Final relative residual of the normal equations.
    pub residual: f64,
}

impl Convergence {
    /// The worse of two.
    #[must_use]
    pub fn worst(self, other: Self) -> Self {
        Self {
            iterations: self.iterations.max(other.iterations),
            residual: self.residual.max(other.residual),
        }
    }
}

/// The solver of one configuration.
#[derive(Debug, Clone)]
pub enum Solver {
    /// Dense QR.
    Dense(DenseQr),
    /// Structured CGLS.
    Iterative(BlockCgls),
}

impl Solver {
    /// Sets up the solver `choice` picks for the design matrix of `layout` on `seq`.
    pub fn new(
        choice: SolverChoice,
        layout: Layout,
        seq: &PhaseSequence,
        phi0: f64,
        band_factor: &[f64],
        n_phases: usize,
    ) -> Result<Self, SimError> {
        if is_iterative(choice, layout.n_unknowns()) {
            BlockCgls::new(layout, seq, phi0, band_factor, n_phases).map(Self::Iterative)
        } else {
            DenseQr::new(&layout.design_matrix(seq, phi0, band_factor)).map(Self::Dense)
        }
    }

    /// Name of the method, for outputs.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Dense(_) => "dense-qr",
            Self::Iterative(_) => "block-cgls",
        }
    }

    /// σ_max/σ_min of the design matrix (of its diagonal blocks for the iterative solver).
    pub fn condition_number(&self) -> f64 {
        match self {
            Self::Dense(d) => d.condition_number(),
            Self::Iterative(i) => i.condition_number(),
        }
    }

    /// Least-squares solutions for every column of `samples` (N_d × n_maps).
    pub fn solve(&self, samples: &DMatrix<f64>) -> Result<(DMatrix<f64>, Convergence), SimError> {
        match self {
            Self::Dense(d) => Ok((d.solve(samples), Convergence::default())),
            Self::Iterative(i) => i.solve(samples),
        }
    }

    /// b_kᵀ(AᵀA)⁻¹b_l of up to [`WIDTH`] combinations of unknowns: their noise covariances
    /// per unit σ_s² (NaN, which the finite checks of every result refuse, if the
    /// iteration fails).
    pub fn covariance_of(&self, combinations: &[Vec<(usize, f64)>]) -> Vec<Vec<f64>> {
        match self {
            Self::Dense(d) => d.covariance_of(combinations),
            Self::Iterative(i) => i
                .covariance_of(combinations)
                .unwrap_or_else(|_| vec![vec![f64::NAN; combinations.len()]; combinations.len()]),
        }
    }

    /// cᵀ(AᵀA)⁻¹c of combinations alone (their variances per σ_s²): the diagonal of
    /// [`Self::covariance_of`], which the structured solver reaches in about half the
    /// iterations, by blocks of [`WIDTH`] combinations; error when one does not converge.
    pub fn variances_of(&self, combinations: &[Vec<(usize, f64)>]) -> Result<Vec<f64>, SimError> {
        match self {
            // One at a time: the k² cross terms of the Gram matrix are not needed.
            Self::Dense(d) => Ok((combinations.iter())
                .map(|c| d.covariance_of(std::slice::from_ref(c))[0][0])
                .collect()),
            Self::Iterative(i) => {
                let mut out = Vec::with_capacity(combinations.len());
                for block in combinations.chunks(WIDTH) {
                    out.extend(i.variances_of(block)?);
                }
                Ok(out)
            }
        }
    }

    /// C (AᵀA)⁻¹Aᵀ for the rows of combinations `c` (rows × N_d): from the QR's
    /// reflectors, or by blocks of [`WIDTH`] combinations of conjugate gradients (error
    /// when one does not converge).
    pub fn pinv_rows(&self, c: &[Vec<(usize, f64)>]) -> Result<DMatrix<f64>, SimError> {
        let iterative = match self {
            Self::Dense(d) => return Ok(d.pinv_rows(c)),
            Self::Iterative(i) => i,
        };
        let n_samples = iterative.n_samples();
        let mut out = DMatrix::zeros(c.len(), n_samples);
        for (block, combinations) in c.chunks(WIDTH).enumerate() {
            let rows = iterative.pinv_rows(combinations)?;
            for (k, row) in rows.iter().enumerate() {
                for (w, &value) in row.iter().take(combinations.len()).enumerate() {
                    out[(block * WIDTH + w, k)] = value;
                }
            }
        }
        Ok(out)
    }
}

/// The dot product of two vectors of one length.
fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}
