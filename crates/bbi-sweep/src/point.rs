//! One point: its instrument and MC configuration, and the stages run on it.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::time::Instant;

use bbi_physics::{
    EllRecord, KernelModel, KernelProfileRow, PhysicsError, bolometer_power_ratio, ell_records,
    kernel_profiles, subband_breakeven_ell,
};
use bbi_results::{P, ParamSet, Spec};
use bbi_sim::{McConfig, Sensitivity, bolometer_theta_rad, instrument, kernel_model};

use crate::grid::{Point, matches};
use crate::store::PointOutcome;

/// The stages a point gets beyond the analytic one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Wants {
    /// Kernel profiles.
    pub(crate) kernels: bool,
    /// The Monte-Carlo stage.
    pub(crate) mc: bool,
    /// The exact stage.
    pub(crate) exact: bool,
}

/// Whether a point gets kernel profiles / the MC stage / the exact stage under `spec`.
pub(crate) fn wants(spec: &Spec, p: &ParamSet) -> Wants {
    let kernels = spec.runs_analytic()
        && spec
            .kernels
            .as_ref()
            .is_some_and(|k| !k.ell0.is_empty() && matches(p, &k.filter));
    let on = |filters: &[bbi_results::Filter]| {
        filters.is_empty() || filters.iter().any(|f| matches(p, f))
    };
    Wants {
        kernels,
        mc: spec.runs_mc() && on(&spec.mc_where),
        exact: spec.runs_exact() && on(&spec.exact_where),
    }
}

/// Runs a closure, turning a panic into an error message (a bug in one point must not
/// take the sweep down).
fn guarded<T, E: std::fmt::Display>(f: impl FnOnce() -> Result<T, E>) -> Result<T, String> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(v)) => Ok(v),
        Ok(Err(e)) => Err(e.to_string()),
        Err(panic) => Err(format!(
            "panic: {}",
            panic
                .downcast_ref::<&str>()
                .map(|s| (*s).to_owned())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown".to_owned())
        )),
    }
}

/// What the analytic stage computes for one point.
#[derive(Default)]
struct Analytic {
    ell: Vec<EllRecord>,
    /// Per row of `ell`, the power the bolometer keeps.
    power_kept: Vec<f64>,
    breakeven: Option<f64>,
    kernels: Vec<KernelProfileRow>,
}

/// The ℓ rows, the power kept, the sub-band break-even and (if `kernels`) the kernel
/// profiles of one point.
fn analytic_stage(spec: &Spec, point: &Point, kernels: bool) -> Result<Analytic, PhysicsError> {
    let n = point.count(P::NSubbands) as u32;
    let inst = instrument(point)?;
    let model = kernel_model(point);
    let ell = ell_records(&inst, &spec.ell, &[n], model)?;
    let [tx, ty] = bolometer_theta_rad(point);
    let power_kept = (ell.iter())
        .map(|r| bolometer_power_ratio(&inst, r.ell, tx.hypot(ty)))
        .collect();
    // Defined for the approximate kernel, whose closed forms it follows.
    let breakeven = match model {
        KernelModel::Approximate => subband_breakeven_ell(&inst, n)?,
        KernelModel::Refined => None,
    };
    let kernels = match (&spec.kernels, kernels) {
        (Some(k), true) => kernel_profiles(&inst, &k.ell0, k.n_points)?,
        _ => Vec::new(),
    };
    Ok(Analytic {
        ell,
        power_kept,
        breakeven,
        kernels,
    })
}

/// Runs every stage of `spec` on one point; errors are recorded, not returned.
pub(crate) fn evaluate(spec: &Spec, point: Point) -> PointOutcome {
    let start = Instant::now();
    let want = wants(spec, &point);
    let mut errors = Vec::new();
    let mut analytic = Analytic::default();
    if spec.runs_analytic() {
        match guarded(|| analytic_stage(spec, &point, want.kernels)) {
            Ok(a) => analytic = a,
            Err(e) => errors.push(format!("analytic: {e}")),
        }
    }
    let mut exact = None;
    if want.exact {
        match guarded(|| {
            let config =
                McConfig::from_params(&point, point.seed).map_err(bbi_sim::SimError::from)?;
            bbi_sim::exact(&config, &Sensitivity::from_params(&point))
        }) {
            Ok(r) => exact = Some(r),
            Err(e) => errors.push(format!("exact: {e}")),
        }
    }
    let mut mc = None;
    let mut singular_condition_number = None;
    if want.mc {
        match guarded(|| {
            let config =
                McConfig::from_params(&point, point.seed).map_err(bbi_sim::SimError::from)?;
            bbi_sim::run(&config).inspect_err(|e| {
                if let bbi_sim::SimError::Singular {
                    condition_number, ..
                } = e
                {
                    singular_condition_number = Some(*condition_number);
                }
            })
        }) {
            Ok(r) => mc = Some(r),
            Err(e) => errors.push(format!("mc: {e}")),
        }
    }
    PointOutcome {
        point,
        mc_run: want.mc,
        exact_run: want.exact,
        error: (!errors.is_empty()).then(|| errors.join("; ")),
        elapsed_s: start.elapsed().as_secs_f64(),
        ell: analytic.ell,
        bolometer_power_ratio: analytic.power_kept,
        ell_subband_breakeven: analytic.breakeven,
        kernels: analytic.kernels,
        mc,
        exact,
        singular_condition_number,
    }
}
