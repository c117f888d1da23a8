//! What a reconstruction does to the noise: diag (AᵀA)⁻¹ of the design matrix against the
//! monochromatic matrix built from the same phase sequence and samples.

use crate::design::Layout;
use crate::exact::operator::Operator;
use crate::exact::selection::Selection;
use crate::pipeline::Pipeline;
use crate::solver::{Solver, normal_inverse_diagonal};
use crate::{Reconstruction, SimError, SolverChoice};

/// Noise penalties (variance ratios) of one configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Penalties {
    /// Mean diag over the I unknowns (sub-band partial sums for the extended matrix).
    pub(crate) i: f64,
    /// Mean diag over the Q, U unknowns.
    pub(crate) pol: f64,
    /// Variance of the recombined broadband V̂_I (Re + Im).
    pub(crate) i_broadband: f64,
    /// Variance of the recombined broadband V̂_Q, V̂_U (Re + Im).
    pub(crate) pol_broadband: f64,
}

/// Component indices (Re, Im) of I and of Q, U in a class's broadband columns.
const I_COMPONENTS: [usize; 2] = [0, 1];
const POL_COMPONENTS: [usize; 4] = [2, 3, 4, 5];

/// The noise penalties of the evaluated classes, each weighted by the bins its bin stands
/// for; error when the structured solver does not converge.
pub(crate) fn penalties(
    pipeline: &Pipeline,
    operator: &Operator,
    selection: &Selection,
) -> Result<Penalties, SimError> {
    let layout = &pipeline.layout;
    if layout.kind == Reconstruction::Monochromatic {
        // The reference itself: every ratio is 1 by definition.
        return Ok(Penalties {
            i: 1.0,
            pol: 1.0,
            i_broadband: 1.0,
            pol_broadband: 1.0,
        });
    }
    let classes = selection.classes();
    // Per class, diag (AᵀA)⁻¹ of every broadband column in one batch (a class's columns
    // fill whole blocks of the structured solver), split by component.
    let diagonals = (classes.iter())
        .map(|&c| {
            let columns: Vec<Vec<usize>> = (0..6).map(|e| layout.broadband_columns(c, e)).collect();
            let mut all = column_variances(&pipeline.solver, &columns.concat())?.into_iter();
            Ok((columns.iter())
                .map(|cols| all.by_ref().take(cols.len()).collect())
                .collect())
        })
        .collect::<Result<Vec<Vec<Vec<f64>>>, SimError>>()?;
    let diagonals = &diagonals;
    let own = |components: &[usize]| {
        mean_variance(selection, |i| {
            (components.iter()).flat_map(move |&e| diagonals[i][e].iter().copied())
        })
    };
    // The broadband rows' variances: Re + Im of I, and of E and B, whose sum is that of Q
    // and U (a rotation), so per component half of one, a quarter of the other.
    let broadband = |x: &[usize], components: &[usize]| {
        let per_component = 1.0 / components.len() as f64;
        mean_variance(selection, |i| {
            let sum: f64 = x.iter().map(|&x| operator.noise_variance(x, i)).sum();
            std::iter::once(sum * per_component)
        })
    };
    let (mono_i, mono_pol) = monochromatic_variances(pipeline, selection)?;
    Ok(Penalties {
        i: own(&I_COMPONENTS) / mono_i,
        pol: own(&POL_COMPONENTS) / mono_pol,
        i_broadband: broadband(&[0], &I_COMPONENTS) / mono_i,
        pol_broadband: broadband(&[1, 2], &POL_COMPONENTS) / mono_pol,
    })
}

/// diag (AᵀA)⁻¹ at `columns` (a block of iterations per [`crate::solver::WIDTH`] of
/// them for the structured solver).
fn column_variances(solver: &Solver, columns: &[usize]) -> Result<Vec<f64>, SimError> {
    let singles: Vec<Vec<(usize, f64)>> = columns.iter().map(|&c| vec![(c, 1.0)]).collect();
    solver.variances_of(&singles)
}

/// Mean of the variances `of(i)` yields for the `i`-th evaluated class, every class
/// weighted by the bins its bin stands for.
fn mean_variance<V: IntoIterator<Item = f64>>(
    selection: &Selection,
    of: impl Fn(usize) -> V,
) -> f64 {
    let (mut total, mut weight) = (0.0, 0.0);
    for (i, w) in selection.weighted() {
        for v in of(i) {
            total += w * v;
            weight += w;
        }
    }
    total / weight
}

/// Mean diag (AᵀA)⁻¹ over the I and over the Q, U unknowns of the evaluated classes for
/// the monochromatic matrix with the same samples. Beside the dense QR, from a Cholesky
/// factorization of its normal matrix (well conditioned: cond(A) ≈ 20 for uniform
/// phases; NaN, which the finite checks refuse, if it fails); beside the structured
/// solver, from the same solver on the monochromatic layout, one block of iterations per
/// class (error when it does not converge).
fn monochromatic_variances(
    pipeline: &Pipeline,
    selection: &Selection,
) -> Result<(f64, f64), SimError> {
    let layout = Layout {
        kind: Reconstruction::Monochromatic,
        n_sub: 1,
        ..pipeline.layout
    };
    let column = |c: usize, e: usize| layout.broadband_columns(c, e)[0];
    let diagonal = if matches!(pipeline.solver, Solver::Dense(_)) {
        let a = layout.design_matrix(&pipeline.seq, pipeline.phi0, &[1.0]);
        normal_inverse_diagonal(&a).unwrap_or_else(|| vec![f64::NAN; a.ncols()])
    } else {
        let solver = Solver::new(
            SolverChoice::Iterative,
            layout,
            &pipeline.seq,
            pipeline.phi0,
            &[1.0],
            pipeline.config.n_phases,
        )?;
        let mut diagonal = vec![f64::NAN; layout.n_unknowns()];
        for &c in selection.classes() {
            let columns: Vec<usize> = (0..6).map(|e| column(c, e)).collect();
            for (&col, v) in columns.iter().zip(column_variances(&solver, &columns)?) {
                diagonal[col] = v;
            }
        }
        diagonal
    };
    let (classes, diagonal, column) = (selection.classes(), &diagonal, &column);
    let mean = |components: &[usize]| {
        mean_variance(selection, |i| {
            (components.iter()).map(move |&e| diagonal[column(classes[i], e)])
        })
    };
    Ok((mean(&I_COMPONENTS), mean(&POL_COMPONENTS)))
}
