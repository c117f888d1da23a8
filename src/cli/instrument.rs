//! The instrument flags shared by `bbi mc` and `bbi exact`: one configuration's
//! registry parameters, checked against the registry's limits, and the mapping to the
//! simulation's configuration that every sweep point uses.

use std::path::PathBuf;

use bbi_physics::{Bandpass, BandwidthConvention, PhaseLaw};
use bbi_results::{
    BandShape, Choice as _, P, ParamSet, PhaseScheme, ReconstructionChoice, ShifterLaw,
    SolverChoice, Value as Param,
};
use bbi_sim::{McConfig, Reconstruction, SampleCount, SimError};
use serde_json::Value;

use super::args::{BeamScaling, changed_flags, choice, flag};
use super::eval::bandpass_arg;
use super::usage;

/// The instrument of one configuration (defaults: the paper's §5 instrument).
#[derive(Debug, clap::Args)]
pub struct InstrumentArgs {
    /// Number of horns N_h, a square n² (n ≥ 2).
    #[arg(long, value_name = "N", allow_hyphen_values = true, default_value_t = McConfig::default().n_horns)]
    pub(super) n_horns: usize,
    /// Horn spacing in wavelengths at ν0 (> 0; 8 gives ℓ from 50 to 213 for 4×4).
    #[arg(long, value_name = "LAMBDA", allow_hyphen_values = true,
          default_value_t = McConfig::default().horn_spacing_lambda)]
    pub(super) horn_spacing_lambda: f64,
    /// FWHM of the horns' power pattern at ν0, in degrees (> 0).
    #[arg(long, value_name = "DEG", allow_hyphen_values = true,
          default_value_t = McConfig::default().fwhm_deg)]
    pub(super) fwhm_deg: f64,
    /// Beam size versus frequency: none (Ω fixed, the paper's MC) or diffraction
    /// (Ω_ν = Ω(ν0/ν)², diffraction-limited horns).
    #[arg(long, value_enum,
          default_value_t = BeamScaling::of(McConfig::default().beam_frequency_scaling))]
    pub(super) beam_scaling: BeamScaling,
    /// Central frequency ν0 in GHz (finite, > 0).
    #[arg(long, value_name = "GHZ", allow_hyphen_values = true,
          default_value_t = McConfig::default().nu0_ghz)]
    nu0_ghz: f64,
    #[arg(long, value_name = "B", allow_hyphen_values = true, help = format!(
        "Paper bandwidth b = Δν/ν0 (Δν = ∫J dν / J(ν0)) of a gaussian or tophat band, in \
         (0, 2); not allowed with a tabulated band [default: {}]",
        McConfig::default().bandpass.bandwidth()
    ))]
    pub(super) bandwidth: Option<f64>,
    /// Band shape: `gaussian`, `tophat`, or the path of a two-column text table
    /// (frequency in GHz, weight; `#` comments).
    #[arg(long, value_name = "SHAPE|PATH",
          default_value_t = bandpass_name(&McConfig::default().bandpass).to_owned())]
    pub(super) bandpass: String,
    /// Phase-shifter law ΔΦ(ν) = ΔΦ·f(ν/ν0): `constant` (f = 1), `linear` (delay lines,
    /// f = ν/ν0, unwrapped) or the path of a two-column table (frequency in GHz, f;
    /// `#` comments; linear between rows, constant beyond).
    #[arg(long, value_name = "LAW|PATH",
          default_value_t = phase_law_name(&McConfig::default().phase_law).to_owned())]
    pub(super) phase_law: String,
    /// Number of virtual sub-bands n_vsb (≥ 1).
    #[arg(long, value_name = "N", allow_hyphen_values = true, default_value_t = McConfig::default().n_subbands)]
    pub(super) n_subbands: usize,
    /// Design matrix: auto (monochromatic for one sub-band or the constant law, whose
    /// sub-band columns are identical; extended otherwise), monochromatic, extended or
    /// full.
    #[arg(long, value_name = "MATRIX", value_parser = choice::<ReconstructionChoice>(),
          default_value_t = ReconstructionChoice::Auto)]
    pub(super) reconstruction: ReconstructionChoice,
    /// Least-squares solver: auto (the dense QR up to 5000 unknowns, the structured
    /// iterative solver above: 144 horns with the full matrix, 400 horns), dense or
    /// iterative; both give the same results to 1e-11. `bbi exact` takes its pseudo-inverse
    /// rows from it (to 1e-9 by conjugate gradients; `bbi exact --exact-bins`).
    #[arg(long, value_name = "SOLVER", value_parser = choice::<SolverChoice>(),
          default_value_t = SolverChoice::Auto)]
    pub(super) solver: SolverChoice,
    /// Phase sequences: coherent (idealized per-class differences), affine (physical
    /// per-channel, needs N_φ ≥ 2n − 1) or random (per channel).
    #[arg(long, value_name = "SCHEME", value_parser = choice::<PhaseScheme>(),
          default_value_t = McConfig::default().phase_scheme)]
    pub(super) phase_scheme: PhaseScheme,
    /// Number of discrete phase values N_φ (≥ 2).
    #[arg(long, value_name = "N", allow_hyphen_values = true, default_value_t = McConfig::default().n_phases)]
    pub(super) n_phases: usize,
    /// Range of the N_φ phase values in turns: Φ_m = 2π·range·m/N_φ (> 0).
    #[arg(long, value_name = "TURNS", allow_hyphen_values = true,
          default_value_t = McConfig::default().phase_range_turns)]
    pub(super) phase_range_turns: f64,
    /// Number of bolometer samples N_d (≥ the number of unknowns).
    #[arg(
        long,
        value_name = "N",
        allow_hyphen_values = true,
        conflicts_with = "n_samples_factor"
    )]
    pub(super) n_samples: Option<usize>,
    #[arg(long, value_name = "F", allow_hyphen_values = true, help = format!(
        "N_d as a factor of the number of unknowns [default: {}]",
        samples_text(McConfig::default().n_samples)
    ))]
    pub(super) n_samples_factor: Option<f64>,
    /// Number of frequency nodes of the band integral (≥ 4).
    #[arg(long, value_name = "N", allow_hyphen_values = true, default_value_t = McConfig::default().n_freq)]
    pub(super) n_freq: usize,
    /// Photon noise: NET per bolometer sample in μK√s (> 0) [default: noise-free].
    #[arg(long, value_name = "UK_SQRT_S", allow_hyphen_values = true)]
    pub(super) net_uk_sqrt_s: Option<f64>,
    #[arg(long, value_name = "S", allow_hyphen_values = true, help = format!(
        "Integration time of one sample in s (> 0); only with --net-uk-sqrt-s [default: {}]",
        McConfig::default().sample_time_s
    ))]
    pub(super) sample_time_s: Option<f64>,
    /// Simulate and fit the auto terms (offset, same-horn ∥⊥) as 3 extra unknowns.
    #[arg(long)]
    pub(super) auto_terms: bool,
    /// Focal-plane position of the simulated bolometer in mm, x and y (0, 0: on the
    /// combiner's axis). Its direction r/F sets the geometrical phases 2π (ν/ν0) u·r/F
    /// that rotate each baseline's visibilities; `bbi exact` models the on-axis
    /// bolometer only.
    #[arg(long, value_name = "MM", allow_hyphen_values = true,
          default_value_t = ParamSet::defaults().f(P::BolometerXMm))]
    pub(super) bolometer_x_mm: f64,
    /// See --bolometer-x-mm.
    #[arg(long, value_name = "MM", allow_hyphen_values = true,
          default_value_t = ParamSet::defaults().f(P::BolometerYMm))]
    pub(super) bolometer_y_mm: f64,
    /// Focal length F of the beam combiner in mm (> 0; QUBIC: 300).
    #[arg(long, value_name = "MM", allow_hyphen_values = true,
          default_value_t = ParamSet::defaults().f(P::FocalLengthMm))]
    pub(super) focal_length_mm: f64,
    /// CAMB `*_lensedCls.dat` / `*_scalCls.dat` input spectra [default: embedded WMAP-5].
    #[arg(long, value_name = "PATH")]
    pub(super) cl_file: Option<PathBuf>,
    /// uv-grid spacing of the sky modes in units of 1/√Ω, in (0, 0.5].
    #[arg(long, value_name = "STEP", allow_hyphen_values = true,
          default_value_t = McConfig::default().uv_step)]
    pub(super) uv_step: f64,

    /// Seed of every random draw.
    #[arg(long, value_name = "SEED", allow_hyphen_values = true,
          default_value_t = McConfig::default().seed)]
    pub(super) seed: u64,
}

pub(super) fn bandpass_name(bandpass: &Bandpass) -> &'static str {
    match bandpass {
        Bandpass::Gaussian { .. } => "gaussian",
        Bandpass::TopHat { .. } => "tophat",
        Bandpass::Tabulated { .. } => "tabulated",
    }
}

pub(super) fn phase_law_name(law: &PhaseLaw) -> &'static str {
    match law {
        PhaseLaw::Constant => "constant",
        PhaseLaw::Linear => "linear",
        PhaseLaw::Tabulated { .. } => "tabulated",
    }
}

pub(super) fn samples_text(count: SampleCount) -> String {
    match count {
        SampleCount::Factor(f) => format!("{f}"),
        SampleCount::Absolute(n) => format!("none, {n} samples"),
    }
}

/// The registry parameters the flags set, checked against the registry's limits.
pub(super) fn params(args: &InstrumentArgs, extra: Vec<(P, Param)>) -> anyhow::Result<ParamSet> {
    let mut p = ParamSet::defaults();
    let count = |n: usize| Param::Int(i64::try_from(n).unwrap_or(i64::MAX));
    let mut values = vec![
        (P::NHorns, count(args.n_horns)),
        (P::HornSpacingLambda, Param::Float(args.horn_spacing_lambda)),
        (P::FwhmDeg, Param::Float(args.fwhm_deg)),
        (
            P::BeamFrequencyScaling,
            Param::Bool(args.beam_scaling.scales()),
        ),
        (P::Nu0Ghz, Param::Float(args.nu0_ghz)),
        (P::NSubbands, count(args.n_subbands)),
        (
            P::Reconstruction,
            Param::Str(args.reconstruction.name().to_owned()),
        ),
        (P::Solver, Param::Str(args.solver.name().to_owned())),
        (
            P::PhaseScheme,
            Param::Str(args.phase_scheme.name().to_owned()),
        ),
        (P::NPhases, count(args.n_phases)),
        (P::PhaseRangeTurns, Param::Float(args.phase_range_turns)),
        (P::NFreq, count(args.n_freq)),
        (P::UvStep, Param::Float(args.uv_step)),
        (P::AutoTerms, Param::Bool(args.auto_terms)),
        (P::BolometerXMm, Param::Float(args.bolometer_x_mm)),
        (P::BolometerYMm, Param::Float(args.bolometer_y_mm)),
        (P::FocalLengthMm, Param::Float(args.focal_length_mm)),
    ];
    if let Some(shape) = BandShape::from_name(&args.bandpass) {
        values.push((P::Bandpass, Param::Str(shape.name().to_owned())));
        if let Some(b) = args.bandwidth {
            values.push((P::Bandwidth, Param::Float(b)));
        }
    }
    if let Some(law) = ShifterLaw::from_name(&args.phase_law) {
        values.push((P::PhaseLaw, Param::Str(law.name().to_owned())));
    }
    if let Some(f) = args.n_samples_factor {
        values.push((P::NSamplesFactor, Param::Float(f)));
    }
    if let Some(net) = args.net_uk_sqrt_s {
        values.push((P::NetUkSqrtS, Param::Float(net)));
    }
    if let Some(t) = args.sample_time_s {
        values.push((P::SampleTimeS, Param::Float(t)));
    }
    values.extend(extra);
    for (param, value) in values {
        p.set(param, value).map_err(|e| usage(&flag(param), e))?;
    }
    Ok(p)
}

/// The configuration from the arguments: the registry parameters through the one
/// mapping every sweep point uses, then what only the command line can give (table
/// files, an absolute sample count, the seed, a CAMB file).
pub(super) fn config(args: &InstrumentArgs, params: &ParamSet) -> anyhow::Result<McConfig> {
    if args.sample_time_s.is_some() && args.net_uk_sqrt_s.is_none() {
        return Err(usage(
            "--sample-time-s",
            "only applies with --net-uk-sqrt-s (photon noise); without it the run is noise-free",
        ));
    }
    if args.net_uk_sqrt_s == Some(0.0) {
        return Err(usage(
            "--net-uk-sqrt-s",
            "must be > 0 (leave it out for a noise-free run)",
        ));
    }
    let mut config =
        McConfig::from_params(params, args.seed).map_err(|e| usage("--bandwidth", e))?;
    let nu0_ghz = config.nu0_ghz;
    if BandShape::from_name(&args.bandpass).is_none() {
        config.bandpass = bandpass_arg(
            &args.bandpass,
            args.bandwidth,
            BandwidthConvention::Paper,
            nu0_ghz,
        )?;
    }
    if ShifterLaw::from_name(&args.phase_law).is_none() {
        let path = &args.phase_law;
        let text = std::fs::read_to_string(path)
            .map_err(|e| usage("--phase-law", format!("cannot read {path}: {e}")))?;
        config.phase_law = PhaseLaw::from_table(&text, nu0_ghz)
            .map_err(|e| usage("--phase-law", format!("{path}: {e}")))?;
    }
    if let Some(n) = args.n_samples {
        config.n_samples = SampleCount::Absolute(n);
    }
    config.cl_file.clone_from(&args.cl_file);
    Ok(config)
}

/// True when the design matrix has sub-band columns.
fn sub_banded(config: &McConfig) -> bool {
    config.n_subbands > 1 && config.reconstruction_kind() != Reconstruction::Monochromatic
}

/// The usage error of a rejected configuration: the command-line flag at fault and the
/// reason, with a hint at the likely cause of a singular design matrix.
pub(super) fn rejection(
    err: &SimError,
    args: &InstrumentArgs,
    params: &ParamSet,
    config: &McConfig,
) -> anyhow::Error {
    if let SimError::NonFinite { .. } = err {
        return usage(&changed_flags(params, &[]), err);
    }
    let flag = match err.parameter() {
        Some("n_samples") if args.n_samples.is_none() => "--n-samples-factor".to_owned(),
        Some("bandpass") if bandpass_name(&config.bandpass) == "tabulated" => {
            "--bandpass".to_owned()
        }
        Some("bandpass") => "--bandwidth".to_owned(),
        Some(parameter) => format!("--{}", parameter.replace('_', "-")),
        None if sub_banded(config) => {
            let b = config.bandpass.bandwidth();
            let n = config.n_subbands;
            return usage(
                "--n-subbands/--bandwidth",
                format!(
                    "{err}: {n} sub-bands of the b = {b} band (~b/n_vsb = {:.3} ν0 each) are \
                     narrower than the phase range (--phase-range-turns {}) can separate; use \
                     fewer --n-subbands, a wider --bandwidth or a larger --phase-range-turns",
                    b / n as f64,
                    config.phase_range_turns
                ),
            );
        }
        None => "--n-phases/--n-samples/--phase-range-turns".to_owned(),
    };
    usage(&flag, err)
}

pub(super) fn reconstruction_name(config: &McConfig) -> &'static str {
    match config.reconstruction_kind() {
        Reconstruction::Monochromatic => "monochromatic",
        Reconstruction::Extended => "extended",
        Reconstruction::Full => "full",
    }
}

/// The echoed configuration: (field, value) in output order.
pub(super) type Echo = Vec<(&'static str, Value)>;

/// The configuration that ran, in output order (band and law as given: name or path).
pub(super) fn config_echo(config: &McConfig, args: &InstrumentArgs) -> Echo {
    let noise = config.net_uk_sqrt_s.is_some();
    vec![
        ("seed", config.seed.into()),
        ("n_horns", config.n_horns.into()),
        ("horn_spacing_lambda", config.horn_spacing_lambda.into()),
        ("fwhm_deg", config.fwhm_deg.into()),
        (
            "beam_scaling",
            if config.beam_frequency_scaling {
                "diffraction"
            } else {
                "none"
            }
            .into(),
        ),
        ("nu0_ghz", config.nu0_ghz.into()),
        ("bandwidth", config.bandpass.bandwidth().into()),
        ("bandpass", args.bandpass.clone().into()),
        ("phase_law", args.phase_law.clone().into()),
        ("phase_range_turns", config.phase_range_turns.into()),
        ("phase_scheme", config.phase_scheme.name().into()),
        ("n_subbands", config.n_subbands.into()),
        ("reconstruction", reconstruction_name(config).into()),
        ("n_phases", config.n_phases.into()),
        ("n_freq", config.n_freq.into()),
        ("net_uk_sqrt_s", config.net_uk_sqrt_s.into()),
        (
            "sample_time_s",
            noise.then_some(config.sample_time_s).into(),
        ),
        ("auto_terms", config.auto_terms.into()),
        ("uv_step", config.uv_step.into()),
        (
            "cl_file",
            config
                .cl_file
                .as_ref()
                .map(|p| p.display().to_string())
                .into(),
        ),
    ]
}
