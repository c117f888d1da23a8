//! One point: its instrument and MC configuration, and the stages run on it.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::time::Instant;

use bbi_physics::{
    KernelModel, PhysicsError, bolometer_power_ratio, ell_records, kernel_profiles,
    subband_breakeven_ell,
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

/// Runs every stage of `spec` on one point; errors are recorded, not returned.
pub(crate) fn evaluate(spec: &Spec, point: Point) -> PointOutcome {
    let start = Instant::now();
    let want = wants(spec, &point);
    let mut errors = Vec::new();
    let mut ell = Vec::new();
    let mut power_kept = Vec::new();
    let mut kernels = Vec::new();
    let mut ell_subband_breakeven = None;
    if spec.runs_analytic() {
        let n = point.count(P::NSubbands) as u32;
        match guarded(|| {
            let inst = instrument(&point)?;
            let model = kernel_model(&point);
            let rows = ell_records(&inst, &spec.ell, &[n], model)?;
            let [tx, ty] = bolometer_theta_rad(&point);
            let kept: Vec<f64> = (spec.ell.iter())
                .map(|&l| bolometer_power_ratio(&inst, l, tx.hypot(ty)))
                .collect();
            // Defined for the approximate kernel, whose closed forms it follows.
            let breakeven = match model {
                KernelModel::Approximate => subband_breakeven_ell(&inst, n)?,
                KernelModel::Refined => None,
            };
            let k = match (&spec.kernels, want.kernels) {
                (Some(k), true) => kernel_profiles(&inst, &k.ell0, k.n_points)?,
                _ => Vec::new(),
            };
            Ok::<_, PhysicsError>((rows, kept, breakeven, k))
        }) {
            Ok((rows, kept, breakeven, k)) => {
                ell = rows;
                power_kept = kept;
                ell_subband_breakeven = breakeven;
                kernels = k;
            }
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
        ell,
        bolometer_power_ratio: power_kept,
        ell_subband_breakeven,
        kernels,
        mc,
        exact,
        singular_condition_number,
    }
}
