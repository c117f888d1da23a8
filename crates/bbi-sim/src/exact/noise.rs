//! What a reconstruction does to the noise: diag (AᵀA)⁻¹ of the design matrix against the
//! monochromatic matrix built from the same phase sequence and samples.

use crate::Reconstruction;
use crate::design::Layout;
use crate::estimate::class_noise_covariance;
use crate::pipeline::Pipeline;
use crate::solver::normal_inverse_diagonal;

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

pub(crate) fn penalties(pipeline: &Pipeline) -> Penalties {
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
    let n = pipeline.classes.len();
    let own = |components: &[usize]| {
        mean_variance(n, components, |c, e| {
            layout
                .broadband_columns(c, e)
                .into_iter()
                .map(|col| pipeline.solver.variance_of(&[(col, 1.0)]))
                .collect()
        })
    };
    let covariances: Vec<_> = (0..n)
        .map(|c| class_noise_covariance(layout, &pipeline.solver, c))
        .collect();
    let broadband =
        |components: &[usize]| mean_variance(n, components, |c, e| vec![covariances[c][e][e]]);
    let (mono_i, mono_pol) = monochromatic_variances(pipeline);
    Penalties {
        i: own(&I_COMPONENTS) / mono_i,
        pol: own(&POL_COMPONENTS) / mono_pol,
        i_broadband: broadband(&I_COMPONENTS) / mono_i,
        pol_broadband: broadband(&POL_COMPONENTS) / mono_pol,
    }
}

/// Mean over classes and components of the variances `of(class, component)` lists.
fn mean_variance(
    n_classes: usize,
    components: &[usize],
    of: impl Fn(usize, usize) -> Vec<f64>,
) -> f64 {
    let of = &of;
    let all: Vec<f64> = (0..n_classes)
        .flat_map(|c| components.iter().flat_map(move |&e| of(c, e)))
        .collect();
    all.iter().sum::<f64>() / all.len() as f64
}

/// Mean diag (AᵀA)⁻¹ over the I and over the Q, U unknowns of the monochromatic matrix with
/// the same samples, from a Cholesky factorization of its normal matrix (well conditioned:
/// cond(A) ≈ 20 for uniform phases); NaN, which the finite checks refuse, if it fails.
fn monochromatic_variances(pipeline: &Pipeline) -> (f64, f64) {
    let layout = Layout {
        kind: Reconstruction::Monochromatic,
        n_sub: 1,
        ..pipeline.layout
    };
    let a = layout.design_matrix(&pipeline.seq, pipeline.phi0, &[1.0]);
    let diagonal = normal_inverse_diagonal(&a).unwrap_or_else(|| vec![f64::NAN; a.ncols()]);
    let classes = pipeline.classes.len();
    let mean = |components: &[usize]| {
        mean_variance(classes, components, |c, e| {
            let col = layout.broadband_columns(c, e)[0];
            vec![diagonal[col]]
        })
    };
    (mean(&I_COMPONENTS), mean(&POL_COMPONENTS))
}
