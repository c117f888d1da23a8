//! What a reconstruction does to the noise: diag (AᵀA)⁻¹ of the design matrix against the
//! monochromatic matrix built from the same phase sequence and samples.

use crate::design::Layout;
use crate::exact::operator::Operator;
use crate::exact::selection::Selection;
use crate::pipeline::Pipeline;
use crate::solver::{Solver, WIDTH, normal_inverse_diagonal};
use crate::{Reconstruction, SolverChoice};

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

pub(crate) fn penalties(
    pipeline: &Pipeline,
    operator: &Operator,
    selection: &Selection,
) -> Penalties {
    let layout = &pipeline.layout;
    if layout.kind == Reconstruction::Monochromatic {
        // The reference itself: every ratio is 1 by definition.
        return Penalties {
            i: 1.0,
            pol: 1.0,
            i_broadband: 1.0,
            pol_broadband: 1.0,
        };
    }
    let classes = selection.classes();
    let place = |c: usize| selection.local(c).expect("an evaluated class");
    // Per class, diag (AᵀA)⁻¹ of every broadband column in one batch, split by component.
    let diagonals: Vec<Vec<Vec<f64>>> = (classes.iter())
        .map(|&c| {
            let columns: Vec<Vec<usize>> = (0..6).map(|e| layout.broadband_columns(c, e)).collect();
            let mut all = column_variances(&pipeline.solver, &columns.concat()).into_iter();
            (columns.iter())
                .map(|cols| all.by_ref().take(cols.len()).collect())
                .collect()
        })
        .collect();
    let own = |components: &[usize]| {
        mean_variance(classes, components, |c, e| diagonals[place(c)][e].clone())
    };
    // The broadband rows' variances per component: Re + Im of I, and of E and B, whose
    // sum is that of Q and U (a rotation), so per component the means of 2 and of 4.
    let n = classes.len() as f64;
    let broadband = |x: &[usize]| {
        let total: f64 = (0..classes.len())
            .flat_map(|i| x.iter().map(move |&x| operator.noise_variance(x, i)))
            .sum();
        total / (2.0 * x.len() as f64 * n)
    };
    let (mono_i, mono_pol) = monochromatic_variances(pipeline, classes);
    Penalties {
        i: own(&I_COMPONENTS) / mono_i,
        pol: own(&POL_COMPONENTS) / mono_pol,
        i_broadband: broadband(&[0]) / mono_i,
        pol_broadband: broadband(&[1, 2]) / mono_pol,
    }
}

/// diag (AᵀA)⁻¹ at `columns`, [`WIDTH`] columns a solve (one block of iterations for
/// the structured solver).
fn column_variances(solver: &Solver, columns: &[usize]) -> Vec<f64> {
    columns
        .chunks(WIDTH)
        .flat_map(|chunk| {
            let singles: Vec<Vec<(usize, f64)>> = chunk.iter().map(|&c| vec![(c, 1.0)]).collect();
            solver.variances_of(&singles)
        })
        .collect()
}

/// Mean over `classes` and components of the variances `of(class, component)` lists.
fn mean_variance(
    classes: &[usize],
    components: &[usize],
    of: impl Fn(usize, usize) -> Vec<f64>,
) -> f64 {
    let of = &of;
    let all: Vec<f64> = (classes.iter())
        .flat_map(|&c| components.iter().flat_map(move |&e| of(c, e)))
        .collect();
    all.iter().sum::<f64>() / all.len() as f64
}

/// Mean diag (AᵀA)⁻¹ over the I and over the Q, U unknowns of `classes` for the
/// monochromatic matrix with the same samples; NaN, which the finite checks refuse, if
/// it fails. Beside the dense QR, from a Cholesky factorization of its normal matrix (well
/// conditioned: cond(A) ≈ 20 for uniform phases); beside the structured solver, from the
/// same solver on the monochromatic layout, one block of iterations per class.
fn monochromatic_variances(pipeline: &Pipeline, classes: &[usize]) -> (f64, f64) {
    let layout = Layout {
        kind: Reconstruction::Monochromatic,
        n_sub: 1,
        ..pipeline.layout
    };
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
        );
        let mut diagonal = vec![f64::NAN; layout.n_unknowns()];
        if let Ok(solver) = solver {
            for &c in classes {
                let columns: Vec<usize> =
                    (0..6).map(|e| layout.broadband_columns(c, e)[0]).collect();
                for (&col, v) in columns.iter().zip(column_variances(&solver, &columns)) {
                    diagonal[col] = v;
                }
            }
        }
        diagonal
    };
    let mean = |components: &[usize]| {
        mean_variance(classes, components, |c, e| {
            vec![diagonal[layout.broadband_columns(c, e)[0]]]
        })
    };
    (mean(&I_COMPONENTS), mean(&POL_COMPONENTS))
}
