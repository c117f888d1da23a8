//! `bbi mc`: Monte-Carlo run of one configuration.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context as _;
use bbi_physics::{Bandpass, BandwidthConvention, PhaseLaw};
use bbi_results::schema::{McScalar, col};
use bbi_results::{
    BandShape, Choice as _, P, ParamSet, PhaseScheme, ReconstructionChoice, ShifterLaw,
    Value as Param,
};
use bbi_sim::{McConfig, McResult, Reconstruction, SampleCount, SimError};
use serde_json::{Map, Value};

use super::args::{BeamScaling, Format, changed_flags, choice, flag};
use super::eval::bandpass_arg;
use super::usage;

/// Shown by `bbi mc --help` after the output fields ([`fields_help`]).
const CONVENTIONS: &str = "\
With --spectra also the binned spectra rows (the mc_spectra.parquet columns: cl_in and
cl_rec in μK²).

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

/// What `bbi mc --help` shows after the options: the output fields, from the one
/// declaration of the Monte-Carlo scalars, then [`CONVENTIONS`].
fn fields_help() -> String {
    let mut out = String::from(
        "Output (table: a `#` header echoing the configuration, then one field per line; \
         json: one object with the fields at the top level, `reconstruction` and a `config` \
         object echoing the configuration; csv: a header line and a value line):\n",
    );
    for scalar in McScalar::ALL {
        field_line(&mut out, scalar.name(), scalar.doc());
    }
    field_line(&mut out, "elapsed_s", "wall time in s");
    out + CONVENTIONS
}

/// `  name  text`, the text wrapped under itself within 90 columns.
fn field_line(out: &mut String, name: &str, text: &str) {
    const INDENT: usize = 20;
    let mut line = format!("  {name:<18}");
    for word in text.split_whitespace() {
        if line.chars().count() + 1 + word.chars().count() > 90 && line.trim().len() > name.len() {
            let _ = writeln!(out, "{}", line.trim_end());
            line = " ".repeat(INDENT);
        }
        line.push_str(word);
        line.push(' ');
    }
    let _ = writeln!(out, "{}", line.trim_end());
}

/// Monte-Carlo simulation of one configuration (paper §5): CMB skies → visibilities over
/// the band → phase-modulated bolometer samples → least-squares reconstruction → C_ℓ
/// (see [`fields_help`]).
#[derive(Debug, clap::Args)]
#[command(after_long_help = fields_help())]
pub struct Args {
    /// Number of horns N_h, a square n² (n ≥ 2).
    #[arg(long, value_name = "N", allow_hyphen_values = true, default_value_t = McConfig::default().n_horns)]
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
    #[arg(long, value_name = "N", allow_hyphen_values = true, default_value_t = McConfig::default().n_subbands)]
    n_subbands: usize,
    /// Design matrix: auto (monochromatic for one sub-band or the constant law, whose
    /// sub-band columns are identical; extended otherwise), monochromatic, extended or
    /// full.
    #[arg(long, value_name = "MATRIX", value_parser = choice::<ReconstructionChoice>(),
          default_value_t = ReconstructionChoice::Auto)]
    reconstruction: ReconstructionChoice,
    /// Phase sequences: coherent (idealized per-class differences), affine (physical
    /// per-channel, needs N_φ ≥ 2n − 1) or random (per channel).
    #[arg(long, value_name = "SCHEME", value_parser = choice::<PhaseScheme>(),
          default_value_t = McConfig::default().phase_scheme)]
    phase_scheme: PhaseScheme,
    /// Number of discrete phase values N_φ (≥ 2).
    #[arg(long, value_name = "N", allow_hyphen_values = true, default_value_t = McConfig::default().n_phases)]
    n_phases: usize,
    /// Range of the N_φ phase values in turns: Φ_m = 2π·range·m/N_φ (> 0).
    #[arg(long, value_name = "TURNS", allow_hyphen_values = true,
          default_value_t = McConfig::default().phase_range_turns)]
    phase_range_turns: f64,
    /// Number of CMB realizations (≥ 1).
    #[arg(long, value_name = "N", allow_hyphen_values = true, default_value_t = McConfig::default().n_maps)]
    n_maps: usize,
    /// Seed of every random draw.
    #[arg(long, value_name = "SEED", allow_hyphen_values = true,
          default_value_t = McConfig::default().seed)]
    seed: u64,
    /// Number of bolometer samples N_d (≥ the number of unknowns).
    #[arg(
        long,
        value_name = "N",
        allow_hyphen_values = true,
        conflicts_with = "n_samples_factor"
    )]
    n_samples: Option<usize>,
    #[arg(long, value_name = "F", allow_hyphen_values = true, help = format!(
        "N_d as a factor of the number of unknowns [default: {}]",
        samples_text(McConfig::default().n_samples)
    ))]
    n_samples_factor: Option<f64>,
    /// Number of frequency nodes of the band integral (≥ 4).
    #[arg(long, value_name = "N", allow_hyphen_values = true, default_value_t = McConfig::default().n_freq)]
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
    /// Output format: table (human), json (one object) or csv (a header and a value line).
    #[arg(long, value_enum, default_value = "table")]
    format: Format,
    /// Also print the binned spectra rows.
    #[arg(long)]
    spectra: bool,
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

/// The registry parameters the flags set, checked against the registry's limits.
fn params(args: &Args) -> anyhow::Result<ParamSet> {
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
        (
            P::PhaseScheme,
            Param::Str(args.phase_scheme.name().to_owned()),
        ),
        (P::NPhases, count(args.n_phases)),
        (P::PhaseRangeTurns, Param::Float(args.phase_range_turns)),
        (P::NMaps, count(args.n_maps)),
        (P::NFreq, count(args.n_freq)),
        (P::UvStep, Param::Float(args.uv_step)),
        (P::AutoTerms, Param::Bool(args.auto_terms)),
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
    for (param, value) in values {
        p.set(param, value).map_err(|e| usage(&flag(param), e))?;
    }
    Ok(p)
}

/// The configuration from the arguments: the registry parameters through the one
/// mapping every sweep point uses, then what only the command line can give (table
/// files, an absolute sample count, the seed, a CAMB file).
fn config(args: &Args) -> anyhow::Result<McConfig> {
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
    let params = params(args)?;
    let mut config =
        McConfig::from_params(&params, args.seed).map_err(|e| usage("--bandwidth", e))?;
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
fn rejection(err: &SimError, args: &Args, config: &McConfig) -> anyhow::Error {
    if let SimError::NonFinite { .. } = err {
        let suspects =
            params(args).map_or_else(|_| "configuration".to_owned(), |p| changed_flags(&p, &[]));
        return usage(&suspects, err);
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

pub fn run(args: &Args) -> anyhow::Result<ExitCode> {
    let config = config(args)?;
    let result = bbi_sim::run(&config).map_err(|e| rejection(&e, args, &config))?;
    let echo = config_echo(&config, args);
    let text = match args.format {
        Format::Json => json(&config, echo, &result, args.spectra)?,
        Format::Table => table(&echo, &result, args.spectra),
        Format::Csv => csv(&echo, &result),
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
        ("phase_scheme", config.phase_scheme.name().into()),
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
    for scalar in McScalar::ALL {
        let _ = writeln!(out, "{:<18} {}", scalar.name(), scalar_text(s, scalar));
    }
    let _ = writeln!(out, "{:<18} {:.3}", "elapsed_s", s.elapsed_s);
    if spectra {
        let _ = writeln!(
            out,
            "\n{:<8} {:>8} {:>13} {:>13} {:>10} {:>10} {:>4}",
            col::SPECTRUM,
            col::ELL,
            col::CL_IN,
            col::CL_REC,
            col::REL_ERR,
            "expected",
            "n"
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

/// A summary scalar as text: counts as integers, measurements with 5 significant digits.
fn scalar_text(s: &bbi_sim::McSummary, scalar: McScalar) -> String {
    let value = s.scalar(scalar);
    if scalar.is_count() {
        format!("{value}")
    } else {
        format!("{value:.4e}")
    }
}

/// One header line and one value line: the summary scalars and the echoed configuration (spectra are not part of the CSV form).
fn csv(echo: &[(&'static str, Value)], result: &McResult) -> String {
    let s = &result.summary;
    let mut names: Vec<&str> = McScalar::ALL.iter().map(|m| m.name()).collect();
    let mut values: Vec<String> = McScalar::ALL.iter().map(|m| scalar_text(s, *m)).collect();
    names.push("elapsed_s");
    values.push(format!("{:.3}", s.elapsed_s));
    for (name, value) in echo {
        names.push(name);
        values.push(match value {
            Value::String(text) => super::csv_field(text),
            Value::Null => String::new(),
            other => other.to_string(),
        });
    }
    format!("{}\n{}\n", names.join(","), values.join(","))
}
