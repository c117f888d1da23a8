//! Analytic layer of bbi: the closed-form and numerically integrated kernels of
//! "Bandwidth in bolometric interferometry" (Charlassier et al., A&A 514, A37, 2010).
//!
//! Conventions (see `docs/conventions.md` and `docs/physics.md`, §Conventions):
//! flat sky, directions in radians, baselines `u` in wavelengths at ν0, ℓ = 2π|u|;
//! the bandwidth `b = Δν/ν0` with the paper's Δν = ∫J dν / J(0); `x = ν/ν0`.
//! Every function is pure: no I/O, no printing. Tabulated bandpasses and phase laws
//! are parsed from text the caller has read.
//!
//! Public API (other crates code against it):
//! - [`Bandpass`], [`Beam`], [`PhaseLaw`], [`Instrument`], [`KernelModel`]
//! - [`EllRecord`] and [`ell_records`] (rows of `bbi eval` and `ell.parquet`), with the
//!   reusable per-instrument [`EllEvaluator`]
//! - [`KernelProfileRow`] and [`kernel_profiles`] (rows of `kernels.parquet`)
//! - kernels [`beta_gaussian`], [`beta_numerical`], [`beta_refined`], [`eta_closed_form`],
//!   [`eta_numerical`]
//! - scalar quantities [`kappa1`], [`smearing_penalty`], [`smearing_penalty_subband`]
//!   (and its Gaussian closed form [`smearing_penalty_subband_gaussian`],
//!   [`subband_inefficiency_gaussian`]), [`kappa2`], [`delta_cl_bi`], [`heterodyne_ratio`],
//!   [`imager_ratio`], [`optimal_bandwidth`], ...
//! - continuous design optima of the approximate kernel: [`BandwidthOptimum`] (b*(ℓ)) and
//!   [`subband_breakeven_ell`] (the ℓ beyond which n sub-bands pay)
//! - what a design costs in r: [`sigma_r`], [`r_spurious`] and the [`bin_widths`] of ℓ bins
//! - the power an off-axis bolometer keeps: [`bolometer_power_ratio`] (over baseline
//!   orientations) and [`bolometer_power_ratio_baseline`]
//! - [`PhysicsError`]
//!
//! ```
//! use bbi_physics::{Bandpass, Beam, Instrument, KernelModel, ell_records};
//!
//! let beam = Beam::from_fwhm_deg(15.0, false)?;
//! let instrument = Instrument::new(beam, Bandpass::gaussian(0.2)?, 90.0)?;
//! let rows = ell_records(&instrument, &[150.0], &[1, 2], KernelModel::Approximate)?;
//! assert!((rows[0].k_sp - 2.1474).abs() < 1e-4); // paper §4.1: "about 2"
//! assert!(rows[1].subband_inefficiency > 1.0);
//! # Ok::<(), bbi_physics::PhysicsError>(())
//! ```

mod bandpass;
mod beam;
mod chebyshev;
mod error;
mod expsum;
mod fisher;
mod focal;
mod kernels;
mod optimum;
mod phase;
mod planck;
mod quadrature;
mod quantities;
mod records;
mod window;

pub use bandpass::{Bandpass, BandwidthConvention, GAUSSIAN_CUT, convert_bandwidth};
pub use beam::Beam;
pub use error::PhysicsError;
pub use fisher::{bin_widths, r_spurious, sigma_r};
pub use focal::{bolometer_power_ratio, bolometer_power_ratio_baseline};
pub use kernels::{
    Uv, beta_gaussian, beta_numerical, beta_refined, eta_closed_form, eta_numerical,
    kappa1_squared_gaussian,
};
pub use optimum::{BandwidthOptimum, subband_breakeven_ell};
pub use phase::PhaseLaw;
pub use planck::{
    H_OVER_K_K_PER_GHZ, T_CMB_K, kappa2, planck_derivative_ratio, planck_local_index,
    planck_power_law_alpha, planck_x0,
};
pub use quantities::{
    SensitivityInputs, delta_cl_bi, heterodyne_ratio, imager_ratio, kappa1, kappa1_gaussian,
    kappa1_top_hat, mode_count, optimal_bandwidth, optimal_bandwidth_gaussian, smearing_penalty,
    smearing_penalty_subband, smearing_penalty_subband_gaussian, subband_domain_limit,
    subband_inefficiency_gaussian, tradeoff,
};
pub use records::{
    EllEvaluator, EllRecord, Instrument, KernelModel, KernelProfileRow, KernelSummary, ell_records,
    kernel_profiles,
};
