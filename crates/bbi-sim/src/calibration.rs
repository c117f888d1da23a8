//! How fast this host runs now against the cost model, measured on one fixed run.
//!
//! The model's coefficients were fitted on one host; hosts of the same machine type differ
//! by 2–3.4×, and one host's wall times drift by up to 2× between sittings, so no fixed
//! coefficients are right within a factor 2 everywhere. `--dry-run` therefore times a
//! small run of its own and scales its estimates by that run's measured/estimated ratio.

use bbi_physics::PhaseLaw;

use crate::threads::on_fresh_threads;
use crate::{McConfig, SimError};

/// The timed run: the paper's 16 horns with delay lines, the extended matrix with 5
/// sub-bands and 41 maps. Small runs take longer than the model says, relative to large
/// ones, so its ratio sits near the top of those of larger runs on the same host, and
/// the scaled estimates tend to the long side (docs/physics.md, §Cost model).
fn calibration_config() -> McConfig {
    McConfig {
        n_horns: 16,
        phase_law: PhaseLaw::Linear,
        n_subbands: 5,
        n_maps: 41,
        ..McConfig::default()
    }
}

/// Timed runs; their median keeps one hiccup of the host from setting the factor.
const RUNS: usize = 3;

/// The measured over the estimated time of a small Monte-Carlo run on one thread
/// (16 horns, delay lines, 5 sub-bands, 41 maps), the median of three: how many times
/// longer than [`McConfig::cost`] says work takes here and now.
pub fn host_factor() -> Result<f64, SimError> {
    let config = calibration_config();
    // On one thread, as a sweep's point runs: the model estimates core-seconds.
    let mut seconds = on_fresh_threads(1, || {
        (0..RUNS)
            .map(|_| crate::run(&config).map(|r| r.summary.elapsed_s))
            .collect::<Result<Vec<_>, _>>()
    })?;
    seconds.sort_by(f64::total_cmp);
    Ok(seconds[RUNS / 2] / config.cost().core_seconds)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The timed run stays short (a dry run must not wait for its three), and on any host
    /// the factor is a positive finite ratio.
    #[test]
    fn the_calibration_run_is_short_and_its_factor_finite() {
        let estimate = calibration_config().cost().core_seconds;
        assert!((0.02..0.5).contains(&estimate), "{estimate}");
        let factor = host_factor().unwrap();
        assert!(factor.is_finite() && factor > 0.0, "{factor}");
    }
}
