//! The configuration, result and error types of one Monte-Carlo run, and the
//! validation that rejects a bad configuration before any work is done.

use std::path::PathBuf;

use bbi_physics::{Bandpass, PhaseLaw, PhysicsError};
use bbi_results::{P, ParamSet, PhaseScheme};
use serde::{Deserialize, Serialize};
use thiserror::Error;

use bbi_results::SolverChoice;

/// Which design matrix reconstructs the visibilities.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Reconstruction {
    /// 8 N_≠ unknowns, monochromatic columns.
    Monochromatic,
    /// I in n_vsb sub-bands, Q, U, V monochromatic: (2 n_vsb + 6) N_≠ unknowns.
    Extended,
    /// Every Stokes parameter in n_vsb sub-bands: 8 n_vsb N_≠ unknowns.
    Full,
}

/// Number of bolometer samples N_d.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SampleCount {
    /// Exactly this many samples.
    Absolute(usize),
    /// This factor times the number of unknowns.
    Factor(f64),
}

/// One fully specified Monte-Carlo configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct McConfig {
    /// Number of horns N_h (a square number n²).
    pub n_horns: usize,
    /// Horn spacing in units of λ0.
    pub horn_spacing_lambda: f64,
    /// Beam FWHM in degrees (power pattern).
    pub fwhm_deg: f64,
    /// Beam scales as (ν0/ν)² when true.
    pub beam_frequency_scaling: bool,
    /// Central frequency in GHz.
    pub nu0_ghz: f64,
    /// Spectral response.
    pub bandpass: Bandpass,
    /// Phase-shifter law.
    pub phase_law: PhaseLaw,
    /// Phase range of delay lines, in turns.
    pub phase_range_turns: f64,
    /// Phase sequence scheme.
    pub phase_scheme: PhaseScheme,
    /// Number of discrete phase values N_φ (≥ 2).
    pub n_phases: usize,
    /// Number of virtual sub-bands n_vsb (≥ 1).
    pub n_subbands: usize,
    /// Design matrix; `None` = monochromatic for one sub-band, extended otherwise.
    pub reconstruction: Option<Reconstruction>,
    /// Number of bolometer samples.
    pub n_samples: SampleCount,
    /// Number of frequency points in the band integral.
    pub n_freq: usize,
    /// Number of CMB sky realizations.
    pub n_maps: usize,
    /// Photon-noise NET of the bolometer in μK√s; `None` = noise-free. Each sample gets
    /// Gaussian noise σ_s = √N_h · NET · Ω / √t_s (μK·sr), so that a coherent class's
    /// visibility has σ_V = √N_h NET Ω / (N_eq √(N_d t_s)), paper eq. sigmavbi.
    pub net_uk_sqrt_s: Option<f64>,
    /// Integration time per sample in s (with `net_uk_sqrt_s`).
    pub sample_time_s: f64,
    /// Seed of every random draw of this configuration.
    pub seed: u64,
    /// uv-grid spacing of the sky modes in units of 1/√Ω, in (0, 0.5] (default 0.25: the
    /// Riemann sum of the visibility covariance is then exact to ~1e−11, at 0.5 to ~2e−3).
    #[serde(default = "default_uv_step")]
    pub uv_step: f64,
    /// Simulate the auto terms (offset and same-horn ∥⊥ products) and fit them as 3
    /// extra unknowns; default: cross terms only, as the paper.
    #[serde(default)]
    pub auto_terms: bool,
    /// Least-squares solver: dense QR, the structured iterative one, or by size (auto).
    #[serde(default = "default_solver")]
    pub solver: SolverChoice,
    /// ℓ bins the exact engine evaluates, each with all its classes (0 = all), evenly
    /// spaced in the instrument's bin list, the first and the last included; the
    /// Monte-Carlo does not read it.
    #[serde(default)]
    pub exact_bins: usize,
    /// Direction θ = r/F (rad) of the simulated bolometer in the combiner's focal plane:
    /// its geometrical phases 2π x u·θ rotate each class's node visibilities; [0, 0] is
    /// the on-axis bolometer.
    #[serde(default)]
    pub bolometer_theta_rad: [f64; 2],
    /// CAMB `*_lensedCls.dat` / `*_scalCls.dat` file of the input spectra; `None` = the
    /// embedded WMAP-5-like default (lensed, r = 0.1).
    #[serde(default)]
    pub cl_file: Option<PathBuf>,
}

/// Fewest frequency nodes of the band integral. With n Gauss–Hermite nodes the smeared
/// visibility power E|V(u)|² of a 20% Gaussian band, 15° beam, is off by 10% (n = 2),
/// 13% (n = 3), 3% (n = 4), 0.1% (n = 8) and 3·10⁻⁵ (n = 12) at ℓ = 213 (κ1 = 2.14, the
/// longest baseline of the default array); 1 node drops the smearing altogether.
const MIN_N_FREQ: usize = 4;

fn default_solver() -> SolverChoice {
    SolverChoice::Auto
}

fn default_uv_step() -> f64 {
    ParamSet::defaults().f(P::UvStep)
}

impl Default for McConfig {
    /// The registry defaults (the paper's §5 instrument: 4×4 horns 8 λ0 apart, ℓ from 50
    /// to 213, 15° FWHM, 90 GHz, 20% Gaussian band, achromatic shifters with 15 phase
    /// values in one turn, the coherent scheme, N_d = 4× unknowns, 32 frequency nodes,
    /// 100 noise-free maps) with seed 1.
    fn default() -> Self {
        Self::from_params(&ParamSet::defaults(), 1).expect("the registry defaults are valid")
    }
}

impl McConfig {
    /// The design matrix used: the explicit choice, else monochromatic for one sub-band
    /// and extended otherwise. Achromatic (constant-law) shifters always get the
    /// monochromatic matrix: their sub-band columns are identical, so an extended matrix
    /// would be singular by construction, and nothing needs separating in frequency.
    pub fn reconstruction_kind(&self) -> Reconstruction {
        self.reconstruction.unwrap_or(
            if self.n_subbands <= 1 || self.phase_law == PhaseLaw::Constant {
                Reconstruction::Monochromatic
            } else {
                Reconstruction::Extended
            },
        )
    }

    /// Horns per side n (N_h = n²).
    pub fn side(&self) -> usize {
        self.n_horns.isqrt()
    }

    /// N_d for a design matrix of `n_unknowns` columns; errors below `n_unknowns`.
    pub fn resolve_samples(&self, n_unknowns: usize) -> Result<usize, SimError> {
        let n = match self.n_samples {
            SampleCount::Absolute(n) => n,
            SampleCount::Factor(f) if f.is_finite() && f > 0.0 => {
                (f * n_unknowns as f64).ceil() as usize
            }
            SampleCount::Factor(f) => {
                return Err(config_error(
                    "n_samples",
                    format!("factor {f}"),
                    "must be finite and > 0",
                ));
            }
        };
        if n < n_unknowns {
            return Err(config_error(
                "n_samples",
                n,
                format!("fewer samples than the {n_unknowns} unknowns of the design matrix"),
            ));
        }
        Ok(n)
    }

    /// Checks every parameter that can be checked without building the instrument.
    pub fn validate(&self) -> Result<(), SimError> {
        self.validate_parameters()?;
        self.validate_cost()
    }

    /// Every parameter and their combinations, before any cost is estimated.
    fn validate_parameters(&self) -> Result<(), SimError> {
        self.validate_array()?;
        self.validate_scalars()?;
        self.validate_responses()?;
        self.validate_phases()?;
        self.validate_subbands()?;
        self.validate_band_integral()?;
        if self.n_maps == 0 {
            return Err(config_error("n_maps", 0, "must be ≥ 1"));
        }
        Ok(())
    }

    /// [`Self::validate`] for an exact evaluation, whose cost does not depend on `n_maps`.
    pub fn validate_exact(&self) -> Result<(), SimError> {
        if self.bolometer_theta_rad != [0.0; 2] {
            return Err(config_error(
                if self.bolometer_theta_rad[0] == 0.0 {
                    "bolometer_y_mm"
                } else {
                    "bolometer_x_mm"
                },
                format!(
                    "a direction of ({}, {}) rad",
                    self.bolometer_theta_rad[0], self.bolometer_theta_rad[1]
                ),
                "the exact engine models the on-axis bolometer only; use bbi mc for an \
                 off-axis one",
            ));
        }
        Self {
            n_maps: 1,
            ..self.clone()
        }
        .validate_parameters()?;
        // The exact cost holds the Monte-Carlo setup's: one check names the whole need.
        self.validate_exact_cost()
    }

    fn validate_array(&self) -> Result<(), SimError> {
        let side = self.side();
        if side < 2 || side * side != self.n_horns {
            return Err(config_error(
                "n_horns",
                self.n_horns,
                "must be a square number n² with n ≥ 2 (square array)",
            ));
        }
        Ok(())
    }

    fn validate_scalars(&self) -> Result<(), SimError> {
        positive("horn_spacing_lambda", self.horn_spacing_lambda)?;
        positive("fwhm_deg", self.fwhm_deg)?;
        positive("nu0_ghz", self.nu0_ghz)?;
        positive("phase_range_turns", self.phase_range_turns)?;
        positive("sample_time_s", self.sample_time_s)?;
        positive("uv_step", self.uv_step)?;
        if self.uv_step > 0.5 {
            return Err(config_error(
                "uv_step",
                self.uv_step,
                "must be ≤ 0.5 (in 1/√Ω): coarser grids misestimate the visibility variance \
                 by more than 1e−3",
            ));
        }
        if let Some(net) = self.net_uk_sqrt_s {
            positive("net_uk_sqrt_s", net)?;
        }
        Ok(())
    }

    /// The band and phase-law tables, through their own constructors' checks.
    fn validate_responses(&self) -> Result<(), SimError> {
        match &self.bandpass {
            Bandpass::Gaussian { bandwidth } => drop(Bandpass::gaussian(*bandwidth)?),
            Bandpass::TopHat { bandwidth } => drop(Bandpass::top_hat(*bandwidth)?),
            Bandpass::Tabulated { x, weight } => {
                drop(Bandpass::tabulated(x.clone(), weight.clone())?);
            }
        }
        if let PhaseLaw::Tabulated { x, factor } = &self.phase_law {
            drop(PhaseLaw::tabulated(x.clone(), factor.clone())?);
        }
        Ok(())
    }

    fn validate_phases(&self) -> Result<(), SimError> {
        if self.n_phases < 2 {
            return Err(config_error(
                "n_phases",
                self.n_phases,
                "need at least 2 phase values",
            ));
        }
        // The registry's bound holds here too: the structured solver stores phase
        // differences in 16 bits.
        if let bbi_results::Allowed::Int { hi, .. } = P::NPhases.def().allowed
            && self.n_phases as i64 > hi
        {
            return Err(config_error(
                "n_phases",
                self.n_phases,
                format!("at most {hi} phase values"),
            ));
        }
        let side = self.side();
        if self.phase_scheme == PhaseScheme::Affine && self.n_phases < 2 * side - 1 {
            return Err(config_error(
                "n_phases",
                self.n_phases,
                format!(
                    "the affine scheme needs N_φ ≥ 2n − 1 = {} to separate the baseline classes",
                    2 * side - 1
                ),
            ));
        }
        Ok(())
    }

    fn validate_subbands(&self) -> Result<(), SimError> {
        if self.n_subbands == 0 {
            return Err(config_error("n_subbands", 0, "must be ≥ 1"));
        }
        if self.n_subbands > 1
            && self.reconstruction_kind() != Reconstruction::Monochromatic
            && self.phase_law == PhaseLaw::Constant
        {
            return Err(config_error(
                "n_subbands",
                self.n_subbands,
                "sub-band columns are identical for achromatic (constant-law) shifters: \
                 use the monochromatic reconstruction (the default for the constant law) \
                 or a frequency-dependent phase law",
            ));
        }
        Ok(())
    }

    fn validate_band_integral(&self) -> Result<(), SimError> {
        if self.n_freq < MIN_N_FREQ {
            return Err(config_error(
                "n_freq",
                self.n_freq,
                format!(
                    "the band integral needs at least {MIN_N_FREQ} nodes: fewer match only the \
                     band's lowest moments (1 node is a monochromatic instrument) and \
                     misestimate the bandwidth smearing by ~10% at ℓ ≈ 200 for a 20% band"
                ),
            ));
        }
        if self.n_freq < self.n_subbands {
            return Err(config_error(
                "n_freq",
                self.n_freq,
                format!(
                    "fewer frequency nodes than the {} sub-bands",
                    self.n_subbands
                ),
            ));
        }
        Ok(())
    }
}

fn config_error(
    parameter: &'static str,
    value: impl std::fmt::Display,
    reason: impl Into<String>,
) -> SimError {
    SimError::Config {
        parameter,
        value: value.to_string(),
        reason: reason.into(),
    }
}

fn positive(parameter: &'static str, value: f64) -> Result<(), SimError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(config_error(parameter, value, "must be finite and > 0"))
    }
}

/// Summary scalars of one Monte-Carlo run (`bbi mc` JSON, `points.parquet` columns).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct McSummary {
    /// I → polarization leakage on the unpolarized version of each sky (Q = U = V = 0):
    /// the spurious polarization fraction rms_{maps, classes} √(|V̂_Q|² + |V̂_U|²) /
    /// rms |V_I| of the band-integrated visibilities (the rms over the set {V̂_Q, V̂_U}
    /// is this value / √2).
    pub leakage: f64,
    /// Condition number of the design matrix (ratio of extreme singular values).
    pub condition_number: f64,
    /// Number of unknowns of the design matrix.
    pub n_unknowns: usize,
    /// Number of bolometer samples N_d.
    pub n_samples: usize,
    /// Mean |relative error| over ℓ bins, TT.
    pub rel_err_tt: f64,
    /// Mean |relative error| over ℓ bins, EE.
    pub rel_err_ee: f64,
    /// Mean |relative error| over ℓ bins, BB.
    pub rel_err_bb: f64,
    /// Expected scatter 1/√N_maps of one class's estimate (the scale the acceptance
    /// tests use). The per-bin rows of [`SpectrumRow`] are tighter,
    /// 1/√(N_maps · classes in bin), and `rel_err_*` average |error| over bins: compare
    /// `rel_err_*` with this value as an upper scale, not as a 1σ.
    pub rel_err_expected: f64,
    /// Wall time of the run in s.
    pub elapsed_s: f64,
    /// rms(V̂_I − V_I)/rms(V_I) of the band-integrated intensity visibilities on the CMB
    /// skies, noise-free part (reconstruction systematics only).
    #[serde(default)]
    pub vis_rel_err_i: f64,
    /// Same for the polarization visibilities (Q, U) against rms(V_Q, V_U).
    #[serde(default)]
    pub vis_rel_err_pol: f64,
    /// Polarization power bias on the CMB skies, Σ|V̂_Q|²+|V̂_U|² / Σ|V_Q|²+|V_U|²
    /// (noise-free part; 1 = unbiased).
    #[serde(default)]
    pub pol_power_bias: f64,
    /// Noise rms of one reconstructed visibility component, averaged over the ReV_I
    /// unknowns, in μK·sr (0 when noise-free).
    #[serde(default)]
    pub sigma_vis_uk_sr: f64,
    /// Least-squares solver used: `dense-qr` or `block-cgls`.
    #[serde(default)]
    pub solver: String,
    /// Iterations of the iterative solver (its slowest block of maps; 0 for dense QR).
    #[serde(default)]
    pub solver_iterations: usize,
    /// Its final relative residual ‖Ãᵀr‖/‖Ãᵀb‖ (0 for dense QR).
    #[serde(default)]
    pub solver_residual: f64,
}

/// One binned spectrum row (`mc_spectra.parquet`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpectrumRow {
    /// `monochromatic`, `extended` or `full`.
    pub reconstruction: String,
    /// `TT`, `EE` or `BB` (E/B visibilities rotated by 2φ at each class's angle). The
    /// finite kernel mixes E into B: the BB weight W_β is the full expected |V_B|²
    /// (E→B part included) over C_BB, so Ĉ_BB is unbiased but its scatter at low ℓ is
    /// mostly E power (about 60% of W_BB at ℓ = 50, 16% at ℓ = 213, 15° beam).
    pub spectrum: String,
    /// Bin centre ℓ.
    pub ell: f64,
    /// Input C_ℓ in μK².
    pub cl_in: f64,
    /// Reconstructed C_ℓ in μK².
    pub cl_rec: f64,
    /// cl_rec / cl_in − 1.
    pub rel_err: f64,
    /// Expected 1σ relative scatter of this bin: (1 + N/C)/√(N_maps · classes in bin).
    pub rel_err_expected: f64,
    /// Number of baseline classes in this bin.
    #[serde(default)]
    pub n_classes: usize,
}

/// Per-class MC estimates (C_ℓ in μK², weights W in sr²).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClassRow {
    /// Grid step of the class (dx, dy).
    pub step: [i32; 2],
    /// ℓ = 2π|u_β|.
    pub ell: f64,
    /// Number of equivalent baselines.
    pub n_eq: usize,
    /// Estimator weight W_β = E|V_I|²/C_TT(ℓ_β), in sr².
    pub weight_tt_sr2: f64,
    /// Input C_ℓ [TT, EE, BB].
    pub cl_in: [f64; 3],
    /// Reconstructed C_ℓ [TT, EE, BB] (noise bias subtracted).
    pub cl_rec: [f64; 3],
}

/// Output of [`run`](crate::run).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct McResult {
    /// Scalars.
    pub summary: McSummary,
    /// Binned spectra.
    pub spectra: Vec<SpectrumRow>,
    /// Per-class estimates.
    #[serde(default)]
    pub classes: Vec<ClassRow>,
}

/// A configuration that cannot be simulated.
#[derive(Debug, Error)]
pub enum SimError {
    /// A physics input is invalid.
    #[error(transparent)]
    Physics(#[from] PhysicsError),
    /// A configuration parameter is invalid.
    #[error("invalid {parameter} = {value}: {reason}")]
    Config {
        /// Parameter name.
        parameter: &'static str,
        /// Offending value, formatted.
        value: String,
        /// Why.
        reason: String,
    },
    /// The spectrum file cannot be read.
    #[error("cannot read {}: {source}", path.display())]
    Io {
        /// File path.
        path: PathBuf,
        /// Underlying error.
        source: std::io::Error,
    },
    /// The spectrum text is malformed.
    #[error("invalid spectrum {source_name}, line {line}: {reason}")]
    Spectrum {
        /// File path or description.
        source_name: String,
        /// 1-based line (0: the file as a whole).
        line: usize,
        /// What is wrong.
        reason: String,
    },
    /// A result is NaN or ±∞: the configuration lies outside what double precision
    /// resolves (e.g. a noise level of 1e200 μK√s).
    #[error("{quantity} = {value} is not a finite number; no result is reported for it")]
    NonFinite {
        /// The output field (a `points.parquet` or `mc_spectra.parquet` column).
        quantity: &'static str,
        /// Its value.
        value: f64,
    },
    /// The run would need more memory or CPU time than a run may take.
    #[error("this configuration {what}")]
    TooLarge {
        /// The parameter that drives the cost.
        parameter: &'static str,
        /// What it needs and what drives it.
        what: String,
    },
    /// The design matrix is singular or too ill-conditioned to invert.
    #[error(
        "singular design matrix ({n_unknowns} unknowns, condition number {condition_number:e})"
    )]
    Singular {
        /// Number of unknowns.
        n_unknowns: usize,
        /// Condition number found.
        condition_number: f64,
    },
    /// The iterative solver did not reach its tolerance.
    #[error(
        "the iterative least-squares solver did not converge: relative residual {residual:e} \
         after {iterations} iterations (tolerance {tolerance:e}); the design matrix's classes \
         are too strongly coupled for it (more samples, or the dense solver)"
    )]
    NotConverged {
        /// Iterations done.
        iterations: usize,
        /// Final relative residual.
        residual: f64,
        /// Tolerance asked for.
        tolerance: f64,
    },
}

impl SimError {
    /// The [`McConfig`] field at fault (`cl_file` for spectrum errors), if one is.
    pub fn parameter(&self) -> Option<&'static str> {
        match self {
            Self::Config { parameter, .. } | Self::TooLarge { parameter, .. } => Some(parameter),
            Self::Physics(PhysicsError::OutOfRange { parameter, .. }) => Some(match *parameter {
                "bandwidth" => "bandpass",
                other => other,
            }),
            Self::Physics(PhysicsError::Table { what, .. }) => Some(if *what == "phase law" {
                "phase_law"
            } else {
                "bandpass"
            }),
            Self::Io { .. } | Self::Spectrum { .. } => Some("cl_file"),
            Self::Physics(PhysicsError::NonFinite { .. })
            | Self::NonFinite { .. }
            | Self::Singular { .. } => None,
            Self::NotConverged { .. } => Some("solver"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_reconstruction_follows_the_phase_law_and_sub_bands() {
        let with = |n_subbands, phase_law| McConfig {
            phase_law,
            n_subbands,
            ..McConfig::default()
        };
        let kind = |n, law| with(n, law).reconstruction_kind();
        assert_eq!(kind(1, PhaseLaw::Linear), Reconstruction::Monochromatic);
        assert_eq!(kind(5, PhaseLaw::Linear), Reconstruction::Extended);
        // Achromatic shifters: sub-band columns would be identical.
        assert_eq!(kind(5, PhaseLaw::Constant), Reconstruction::Monochromatic);
        let explicit = McConfig {
            reconstruction: Some(Reconstruction::Full),
            ..with(5, PhaseLaw::Linear)
        };
        assert_eq!(explicit.reconstruction_kind(), Reconstruction::Full);
        assert!(with(5, PhaseLaw::Constant).validate().is_ok());
    }
}
