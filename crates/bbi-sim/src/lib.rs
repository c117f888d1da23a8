//! Monte-Carlo broadband bolometric interferometer (paper §2, §3, §5; docs/physics.md,
//! §Monte-Carlo instrument):
//! horn array → CMB skies drawn in the uv plane → visibilities over the band →
//! phase sequences → bolometer samples → design matrix (monochromatic, extended, full) →
//! least-squares reconstruction → C_ℓ estimates, leakage and reconstruction errors.
//!
//! Units: sky and C_ℓ in μK (μK²), visibilities in μK·sr (the paper's J(0)Δν prefactor
//! dropped), baselines in wavelengths at ν0, ℓ = 2π|u|.
//!
//! Entry point: [`run`] on an [`McConfig`] (a serde struct; [`McConfig::default`] is the
//! paper's configuration) returns an [`McResult`]: [`McSummary`] scalars plus binned
//! [`SpectrumRow`]s and per-class [`ClassRow`]s. [`Pipeline`] exposes the stages (sky,
//! visibilities, samples, solve) for benchmarks and tests. Everything is deterministic
//! given `McConfig::seed` and the number of threads, but [`host_factor`], which times a
//! run to scale the cost model to the host. A run alone uses every core rayon offers (its
//! design matrix, maps and dense factorization, and the exact engine's weights and sums
//! over sky modes in parallel); a run inside a rayon pool, as a sweep's point, one thread. The two agree to
//! rounding (about 1e-11 relative).

mod array;
mod calibration;
mod config;
mod cost;
mod design;
mod estimate;
mod exact;
mod focal;
mod params;
mod phases;
mod pipeline;
mod samples;
mod sky;
mod solver;
mod spectrum;
mod threads;

pub use array::{BaselineClass, HornArray};
pub use bbi_results::PhaseScheme;
pub use bbi_results::SolverChoice;
pub use calibration::host_factor;
pub use config::{
    ClassRow, McConfig, McResult, McSummary, Reconstruction, SampleCount, SimError, SpectrumRow,
};
pub use cost::{
    Cost, MAX_RUN_BYTES, MAX_RUN_CORE_SECONDS, MAX_SWEEP_BYTES, human_bytes, human_seconds,
};
pub use design::MAX_CONDITION_NUMBER;
pub use exact::{ExactBin, ExactResult, ExactSummary, Sensitivity, exact};
pub use focal::{BolometerResult, FocalPlane, FocalPlaneResult, focal_plane, geometric_phase};
pub use params::{bandpass, bolometer_theta_rad, instrument, kernel_model};
pub use pipeline::{Pipeline, run};
pub use samples::MapSamples;
pub use sky::{Sky, Visibilities};
pub use solver::{Convergence, DENSE_MAX_UNKNOWNS, MAX_ITERATIONS, TOLERANCE};
pub use spectrum::{CambLayout, Cl, Spectrum};
