//! `bbi mc`: Monte-Carlo run of one configuration.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context as _;
use bbi_physics::{Bandpass, BandwidthConvention, PhaseLaw};
use bbi_sim::{McConfig, McResult, PhaseScheme, Reconstruction, SampleCount, SimError};
use serde_json::{Map, Value};

use super::eval::bandpass_arg;
use super::usage;

/// Shown by `bbi mc --help`: what the output fields mean and the conventions.
const FIELDS_AND_CONVENTIONS: &str = "\
Output (table: a `#` header echoing the configuration, then one field per line; json: one
object with the fields at the top level, `reconstruction` and a `config` object echoing
seed, n_horns, horn_spacing_lambda, fwhm_deg, beam_scaling, nu0_ghz, bandwidth, bandpass,
phase_law, phase_range_turns, phase_scheme, n_subbands, reconstruction (the one used),
n_phases, n_maps, n_freq, net_uk_sqrt_s, sample_time_s, auto_terms, uv_step, cl_file):
  leakage           I → polarization leakage on the unpolarized version of each sky
                    (Q = U = V = 0): rms over maps and classes of √(|V̂_Q|² + |V̂_U|²)
                    over rms |V_I|, band-integrated (0 for an exact reconstruction; the
                    rms over the set {V̂_Q, V̂_U} is leakage/√2)
  condition_number  ratio of the extreme singular values of the design matrix
  n_unknowns        columns of the design matrix: 8 N_≠ (monochromatic),
                    (2 n_vsb + 6) N_≠ (extended), 8 n_vsb N_≠ (full), +3 with auto terms
  n_samples         bolometer samples N_d
  rel_err_tt/ee/bb  mean |Ĉ_ℓ/C_ℓ − 1| over the ℓ bins (0 for a spectrum with no input)
  rel_err_expected  1/√N_maps, the sample-variance scale of one class's estimate (bins
                    average several classes, so rel_err_* sit below it when unbiased)
  pol_power_bias    Σ|V̂_Q|² + |V̂_U|² / Σ|V_Q|² + |V_U|² on the CMB skies (1 = unbiased)
  vis_rel_err_i     rms(V̂_I − V_I)/rms(V_I) on the CMB skies, noise-free part
  vis_rel_err_pol   the same for (V_Q, V_U)
  sigma_vis_uk_sr   noise rms of one reconstructed visibility component (mean over the
                    ReV_I unknowns), in μK·sr; 0 when noise-free
  elapsed_s         wall time in s
With --spectra also the binned spectra rows (the mc_spectra.parquet columns; C_ℓ in μK²).

Conventions (docs/conventions.md):
  bandwidth  paper b = Δν/ν0 with Δν = ∫J dν / J(ν0); a Gaussian of b = 0.2 has
             σ_ν/ν0 = 0.0798
  beam       FWHM of the power pattern, Ω = 2πσ² (15° ⇒ 0.077661 sr)
  spacing    horn spacing in wavelengths λ0 at ν0; ℓ = 2π|u|, u in λ0
  phases     in turns: the N_φ values are Φ_m = 2π·range·m/N_φ at ν0, scaled by the
             shifter law f(ν/ν0)
Defaults (the [default: …] values above) are the paper's §5 instrument.

Example:
  bbi mc --n-horns 16 --fwhm-deg 15 --nu0-ghz 90 --bandwidth 0.2 --phase-law linear \\
         --n-subbands 5 --n-phases 15 --n-maps 100 --seed 1 --format json";

/// Monte-Carlo simulation of one configuration (paper §5): CMB skies → visibilities over
/// the band → phase-modulated bolometer samples → least-squares reconstruction → C_ℓ
/// (see [`FIELDS_AND_CONVENTIONS`]).
#[derive(Debug, clap::Args)]
#[command(after_long_help = FIELDS_AND_CONVENTIONS)]
pub struct Args {
    /// Number of horns N_h, a square n² (n ≥ 2).
    #[arg(long, value_name = "N", default_value_t = McConfig::default().n_horns)]
    n_horns: usize,
    /// Horn spacing in wavelengths at ν0 (> 0; 8 gives ℓ from 50 to 213 for 4×4).
    #[arg(long, value_name = "LAMBDA", allow_hyphen_values = true,
          default_value_t = McConfig::default().horn_spacing_lambda)]
    horn_spacing_lambda: f64,
    /// FWHM of the horns' power pattern at ν0, in degrees (> 0).
    #[arg(long, value_name = "DEG", allow_hyphen_values = true,
          default_value_t = McConfig::default().fwhm_deg)]
    fwhm_deg: f64,
    /// Beam size versus frequency: none (Ω fixed, the paper's MC) or diffraction
    /// (Ω_ν = Ω(ν0/ν)², diffraction-limited horns).
    #[arg(long, value_enum,
          default_value_t = BeamScaling::of(McConfig::default().beam_frequency_scaling))]
    beam_scaling: BeamScaling,
    /// Central frequency ν0 in GHz (finite, > 0).
    #[arg(long, value_name = "GHZ", allow_hyphen_values = true,
          default_value_t = McConfig::default().nu0_ghz)]
    nu0_ghz: f64,
    #[arg(long, value_name = "B", allow_hyphen_values = true, help = format!(
        "Paper bandwidth b = Δν/ν0 (Δν = ∫J dν / J(ν0)) of a gaussian or tophat band, in \
         (0, 2); not allowed with a tabulated band [default: {}]",
        McConfig::default().bandpass.bandwidth()
    ))]
    bandwidth: Option<f64>,
    /// Band shape: `gaussian`, `tophat`, or the path of a two-column text table
    /// (frequency in GHz, weight; `#` comments).
    #[arg(long, value_name = "SHAPE|PATH",
          default_value_t = bandpass_name(&McConfig::default().bandpass).to_owned())]
    bandpass: String,
    /// Phase-shifter law ΔΦ(ν) = ΔΦ·f(ν/ν0): `constant` (f = 1), `linear` (delay lines,
    /// f = ν/ν0, unwrapped) or the path of a two-column table (frequency in GHz, f;
    /// `#` comments; linear between rows, constant beyond).
    #[arg(long, value_name = "LAW|PATH",
          default_value_t = phase_law_name(&McConfig::default().phase_law).to_owned())]
    phase_law: String,
    /// Number of virtual sub-bands n_vsb (≥ 1).
    #[arg(long, value_name = "N", default_value_t = McConfig::default().n_subbands)]
    n_subbands: usize,
    /// Design matrix [default: monochromatic for one sub-band or the constant law (its
    /// sub-band columns are identical), extended otherwise].
    #[arg(long, value_enum)]
    reconstruction: Option<ReconstructionArg>,
    /// Phase sequences: coherent (idealized per-class differences), affine (physical
    /// per-channel, needs N_φ ≥ 2n − 1) or random (per channel).
    #[arg(long, value_enum,
          default_value_t = SchemeArg::of(McConfig::default().phase_scheme))]
    phase_scheme: SchemeArg,
    /// Number of discrete phase values N_φ (≥ 2).
    #[arg(long, value_name = "N", default_value_t = McConfig::default().n_phases)]
    n_phases: usize,
    /// Range of the N_φ phase values in turns: Φ_m = 2π·range·m/N_φ (> 0).
    #[arg(long, value_name = "TURNS", allow_hyphen_values = true,
          default_value_t = McConfig::default().phase_range_turns)]
    phase_range_turns: f64,
    /// Number of CMB realizations (≥ 1).
    #[arg(long, value_name = "N", default_value_t = McConfig::default().n_maps)]
    n_maps: usize,
    /// Seed of every random draw.
    #[arg(long, value_name = "SEED", default_value_t = McConfig::default().seed)]
    seed: u64,
    /// Number of bolometer samples N_d (≥ the number of unknowns).
    #[arg(long, value_name = "N", conflicts_with = "n_samples_factor")]
    n_samples: Option<usize>,
    #[arg(long, value_name = "F", allow_hyphen_values = true, help = format!(
        "N_d as a factor of the number of unknowns [default: {}]",
        samples_text(McConfig::default().n_samples)
    ))]
    n_samples_factor: Option<f64>,
    /// Number of frequency nodes of the band integral (≥ 4).
    #[arg(long, value_name = "N", default_value_t = McConfig::default().n_freq)]
    n_freq: usize,
    /// Photon noise: NET per bolometer sample in μK√s (> 0) [default: noise-free].
    #[arg(long, value_name = "UK_SQRT_S", allow_hyphen_values = true)]
    net_uk_sqrt_s: Option<f64>,
    #[arg(long, value_name = "S", allow_hyphen_values = true, help = format!(
        "Integration time of one sample in s (> 0); only with --net-uk-sqrt-s [default: {}]",
        McConfig::default().sample_time_s
    ))]
    sample_time_s: Option<f64>,
    /// Simulate and fit the auto terms (offset, same-horn ∥⊥) as 3 extra unknowns.
    #[arg(long)]
    auto_terms: bool,
    /// CAMB `*_lensedCls.dat` / `*_scalCls.dat` input spectra [default: embedded WMAP-5].
    #[arg(long, value_name = "PATH")]
    cl_file: Option<PathBuf>,
    /// uv-grid spacing of the sky modes in units of 1/√Ω, in (0, 0.5].
    #[arg(long, value_name = "STEP", allow_hyphen_values = true,
          default_value_t = McConfig::default().uv_step)]
    uv_step: f64,
    /// Output format: table (human) or json (one object).
    #[arg(long, value_enum, default_value = "table")]
    format: Format,
    /// Also print the binned spectra rows.
    #[arg(long)]
    spectra: bool,
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
enum Format {
    Table,
    Json,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum BeamScaling {
    None,
    Diffraction,
}

impl BeamScaling {
    fn of(frequency_scaling: bool) -> Self {
        if frequency_scaling {
            Self::Diffraction
        } else {
            Self::None
        }
    }
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
enum ReconstructionArg {
    Monochromatic,
    Extended,
    Full,
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
enum SchemeArg {
    Coherent,
    Affine,
    Random,
}

impl SchemeArg {
    fn of(scheme: PhaseScheme) -> Self {
        match scheme {
            PhaseScheme::Coherent => Self::Coherent,
            PhaseScheme::Affine => Self::Affine,
            PhaseScheme::Random => Self::Random,
        }
    }
}

fn bandpass_name(bandpass: &Bandpass) -> &'static str {
    match bandpass {
        Bandpass::Gaussian { .. } => "gaussian",
        Bandpass::TopHat { .. } => "tophat",
        Bandpass::Tabulated { .. } => "tabulated",
    }
}

fn phase_law_name(law: &PhaseLaw) -> &'static str {
    match law {
        PhaseLaw::Constant => "constant",
        PhaseLaw::Linear => "linear",
        PhaseLaw::Tabulated { .. } => "tabulated",
    }
}

fn samples_text(count: SampleCount) -> String {
    match count {
        SampleCount::Factor(f) => format!("{f}"),
        SampleCount::Absolute(n) => format!("none, {n} samples"),
    }
}

fn scheme_name(scheme: PhaseScheme) -> &'static str {
    match scheme {
        PhaseScheme::Coherent => "coherent",
        PhaseScheme::Affine => "affine",
        PhaseScheme::Random => "random",
    }
}

/// The configuration from the arguments, starting from the paper's defaults.
fn config(args: &Args) -> anyhow::Result<McConfig> {
    let d = McConfig::default();
    let nu0_ghz = args.nu0_ghz;
    if !(nu0_ghz.is_finite() && nu0_ghz > 0.0) {
        return Err(usage(
            "--nu0-ghz",
            format!("invalid nu0_ghz = {nu0_ghz}: must be finite and > 0"),
        ));
    }
    if args.sample_time_s.is_some() && args.net_uk_sqrt_s.is_none() {
        return Err(usage(
            "--sample-time-s",
            "only applies with --net-uk-sqrt-s (photon noise); without it the run is noise-free",
        ));
    }
    let analytic = matches!(args.bandpass.as_str(), "gaussian" | "tophat" | "top-hat");
    let bandwidth = args.bandwidth.or(analytic.then(|| d.bandpass.bandwidth()));
    let bandpass = bandpass_arg(
        &args.bandpass,
        bandwidth,
        BandwidthConvention::Paper,
        nu0_ghz,
    )?;
    let phase_law = match args.phase_law.as_str() {
        "constant" => PhaseLaw::Constant,
        "linear" => PhaseLaw::Linear,
        path => {
            let text = std::fs::read_to_string(path)
                .map_err(|e| usage("--phase-law", format!("cannot read {path}: {e}")))?;
            PhaseLaw::from_table(&text, nu0_ghz)
                .map_err(|e| usage("--phase-law", format!("{path}: {e}")))?
        }
    };
    let n_samples = match (args.n_samples, args.n_samples_factor) {
        (Some(n), _) => SampleCount::Absolute(n),
        (None, Some(f)) => SampleCount::Factor(f),
        (None, None) => d.n_samples,
    };
    Ok(McConfig {
        n_horns: args.n_horns,
        horn_spacing_lambda: args.horn_spacing_lambda,
        fwhm_deg: args.fwhm_deg,
        beam_frequency_scaling: args.beam_scaling == BeamScaling::Diffraction,
        nu0_ghz,
        bandpass,
        phase_law,
        phase_range_turns: args.phase_range_turns,
        phase_scheme: match args.phase_scheme {
            SchemeArg::Coherent => PhaseScheme::Coherent,
            SchemeArg::Affine => PhaseScheme::Affine,
            SchemeArg::Random => PhaseScheme::Random,
        },
        n_phases: args.n_phases,
        n_subbands: args.n_subbands,
        reconstruction: args.reconstruction.map(|r| match r {
            ReconstructionArg::Monochromatic => Reconstruction::Monochromatic,
            ReconstructionArg::Extended => Reconstruction::Extended,
            ReconstructionArg::Full => Reconstruction::Full,
        }),
        n_samples,
        n_freq: args.n_freq,
        n_maps: args.n_maps,
        net_uk_sqrt_s: args.net_uk_sqrt_s,
        sample_time_s: args.sample_time_s.unwrap_or(d.sample_time_s),
        seed: args.seed,
        uv_step: args.uv_step,
        auto_terms: args.auto_terms,
        cl_file: args.cl_file.clone(),
    })
}

/// True when the design matrix has sub-band columns.
fn sub_banded(config: &McConfig) -> bool {
    config.n_subbands > 1 && config.reconstruction_kind() != Reconstruction::Monochromatic
}

/// The usage error of a rejected configuration: the command-line flag at fault and the
/// reason, with a hint at the likely cause of a singular design matrix.
fn rejection(err: &SimError, args: &Args, config: &McConfig) -> anyhow::Error {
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

pub fn run(args: &Args) -> anyhow::Result<ExitCode> {
    let config = config(args)?;
    let result = bbi_sim::run(&config).map_err(|e| rejection(&e, args, &config))?;
    let echo = config_echo(&config, args);
    let text = match args.format {
        Format::Json => json(&config, echo, &result, args.spectra)?,
        Format::Table => table(&echo, &result, args.spectra),
    };
    std::io::Write::write_all(&mut std::io::stdout().lock(), text.as_bytes())
        .context("writing to stdout")?;
    Ok(ExitCode::SUCCESS)
}

fn reconstruction_name(config: &McConfig) -> &'static str {
    match config.reconstruction_kind() {
        Reconstruction::Monochromatic => "monochromatic",
        Reconstruction::Extended => "extended",
        Reconstruction::Full => "full",
    }
}

/// The echoed configuration: (field, value) in output order.
type Echo = [(&'static str, Value); 21];

/// The configuration that ran, in output order (band and law as given: name or path).
fn config_echo(config: &McConfig, args: &Args) -> Echo {
    let noise = config.net_uk_sqrt_s.is_some();
    [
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
        ("phase_scheme", scheme_name(config.phase_scheme).into()),
        ("n_subbands", config.n_subbands.into()),
        ("reconstruction", reconstruction_name(config).into()),
        ("n_phases", config.n_phases.into()),
        ("n_maps", config.n_maps.into()),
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

fn json(config: &McConfig, echo: Echo, result: &McResult, spectra: bool) -> anyhow::Result<String> {
    let mut value = serde_json::to_value(&result.summary).context("serializing the summary")?;
    let object = value.as_object_mut().context("summary is a JSON object")?;
    object.insert("reconstruction".into(), reconstruction_name(config).into());
    let echo: Map<String, Value> = echo
        .into_iter()
        .map(|(name, value)| (name.to_owned(), value))
        .collect();
    object.insert("config".into(), Value::Object(echo));
    if spectra {
        object.insert(
            "spectra".into(),
            serde_json::to_value(&result.spectra).context("serializing the spectra")?,
        );
    }
    Ok(format!("{}\n", serde_json::to_string(&value)?))
}

fn table(echo: &[(&'static str, Value)], result: &McResult, spectra: bool) -> String {
    let s = &result.summary;
    let mut out = String::new();
    for (name, value) in echo {
        let value = match value {
            Value::String(text) => text.clone(),
            Value::Null => "none".to_owned(),
            Value::Number(number) if number.is_f64() => {
                format!("{}", number.as_f64().unwrap_or(f64::NAN))
            }
            other => other.to_string(),
        };
        let _ = writeln!(out, "# {name:<19} {value}");
    }
    let lines = [
        ("n_unknowns", s.n_unknowns.to_string()),
        ("n_samples", s.n_samples.to_string()),
        ("condition_number", format!("{:.4e}", s.condition_number)),
        ("leakage", format!("{:.4e}", s.leakage)),
        ("pol_power_bias", format!("{:.4}", s.pol_power_bias)),
        ("vis_rel_err_i", format!("{:.4e}", s.vis_rel_err_i)),
        ("vis_rel_err_pol", format!("{:.4e}", s.vis_rel_err_pol)),
        ("rel_err_tt", format!("{:.4}", s.rel_err_tt)),
        ("rel_err_ee", format!("{:.4}", s.rel_err_ee)),
        ("rel_err_bb", format!("{:.4}", s.rel_err_bb)),
        ("rel_err_expected", format!("{:.4}", s.rel_err_expected)),
        ("sigma_vis_uk_sr", format!("{:.4e}", s.sigma_vis_uk_sr)),
        ("elapsed_s", format!("{:.3}", s.elapsed_s)),
    ];
    for (name, value) in lines {
        let _ = writeln!(out, "{name:<18} {value}");
    }
    if spectra {
        let _ = writeln!(
            out,
            "\n{:<8} {:>8} {:>13} {:>13} {:>10} {:>10} {:>4}",
            "spectrum", "ell", "cl_in_uk2", "cl_rec_uk2", "rel_err", "expected", "n"
        );
        for r in &result.spectra {
            let _ = writeln!(
                out,
                "{:<8} {:>8.2} {:>13.5e} {:>13.5e} {:>10.4} {:>10.4} {:>4}",
                r.spectrum, r.ell, r.cl_in, r.cl_rec, r.rel_err, r.rel_err_expected, r.n_classes
            );
        }
    }
    out
}
