//! `bbi mc`: Monte-Carlo run of one configuration.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context as _;
use bbi_physics::{BandwidthConvention, PhaseLaw};
use bbi_sim::{McConfig, McResult, PhaseScheme, Reconstruction, SampleCount, SimError};

use super::eval::bandpass_arg;
use super::usage;

/// Monte-Carlo simulation of one configuration (paper §5): CMB skies → visibilities over
/// the band → phase-modulated bolometer samples → least-squares reconstruction → C_ℓ.
///
/// Prints the summary: leakage (spurious polarization fraction on an unpolarized sky),
/// condition_number, n_unknowns, n_samples, rel_err_tt/ee/bb (mean |relative error| over
/// ℓ bins), rel_err_expected (1/√N_maps), elapsed_s, and the reconstruction errors
/// vis_rel_err_i/pol, pol_power_bias and sigma_vis_uk_sr. With --spectra also the binned
/// spectra (the mc_spectra.parquet columns; C_ℓ in μK²). Defaults are the paper's
/// instrument (16 horns 8 λ0 apart, 15°, 90 GHz, 20% Gaussian band, constant shifters,
/// 15 phase values, N_d = 4× unknowns, 32 frequency nodes, 100 maps, seed 1).
///
/// Example: bbi mc --n-horns 16 --fwhm-deg 15 --nu0-ghz 90 --bandwidth 0.2
/// --phase-law linear --n-subbands 5 --n-phases 15 --n-maps 100 --seed 1 --format json
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Number of horns N_h, a square n² (n ≥ 2).
    #[arg(long, value_name = "N")]
    n_horns: Option<usize>,
    /// Horn spacing in wavelengths at ν0 (> 0; default 8, i.e. ℓ from 50 to 213 for 4×4).
    #[arg(long, value_name = "LAMBDA", allow_hyphen_values = true)]
    horn_spacing_lambda: Option<f64>,
    /// FWHM of the horns' power pattern at ν0, in degrees (> 0).
    #[arg(long, value_name = "DEG", allow_hyphen_values = true)]
    fwhm_deg: Option<f64>,
    /// Beam size versus frequency: none (Ω fixed, the paper's MC) or diffraction
    /// (Ω_ν = Ω(ν0/ν)², diffraction-limited horns).
    #[arg(long, value_enum, default_value = "none")]
    beam_scaling: BeamScaling,
    /// Central frequency ν0 in GHz (> 0).
    #[arg(long, value_name = "GHZ", allow_hyphen_values = true)]
    nu0_ghz: Option<f64>,
    /// Paper bandwidth b = Δν/ν0 (Δν = ∫J dν / J(ν0)) of a gaussian or tophat band, in
    /// (0, 2); default 0.2. Not allowed with a tabulated band.
    #[arg(long, value_name = "B", allow_hyphen_values = true)]
    bandwidth: Option<f64>,
    /// Band shape: `gaussian`, `tophat`, or the path of a two-column text table
    /// (frequency in GHz, weight; `#` comments).
    #[arg(long, value_name = "SHAPE|PATH", default_value = "gaussian")]
    bandpass: String,
    /// Phase-shifter law ΔΦ(ν) = ΔΦ·f(ν/ν0): `constant` (f = 1), `linear` (delay lines,
    /// f = ν/ν0, unwrapped) or the path of a two-column table (frequency in GHz, f;
    /// `#` comments; linear between rows, constant beyond).
    #[arg(long, value_name = "LAW|PATH", default_value = "constant")]
    phase_law: String,
    /// Number of virtual sub-bands n_vsb (≥ 1).
    #[arg(long, value_name = "N")]
    n_subbands: Option<usize>,
    /// Design matrix; default monochromatic for one sub-band, extended otherwise.
    #[arg(long, value_enum)]
    reconstruction: Option<ReconstructionArg>,
    /// Phase sequences: coherent (idealized per-class differences), affine (physical
    /// per-channel, needs N_φ ≥ 2n − 1) or random (per channel).
    #[arg(long, value_enum, default_value = "coherent")]
    phase_scheme: SchemeArg,
    /// Number of discrete phase values N_φ (≥ 2).
    #[arg(long, value_name = "N")]
    n_phases: Option<usize>,
    /// Range of the N_φ phase values in turns: Φ_m = 2π·range·m/N_φ (> 0, default 1).
    #[arg(long, value_name = "TURNS", allow_hyphen_values = true)]
    phase_range_turns: Option<f64>,
    /// Number of CMB realizations (≥ 1).
    #[arg(long, value_name = "N")]
    n_maps: Option<usize>,
    /// Seed of every random draw.
    #[arg(long, value_name = "SEED")]
    seed: Option<u64>,
    /// Number of bolometer samples N_d (≥ the number of unknowns).
    #[arg(long, value_name = "N", conflicts_with = "n_samples_factor")]
    n_samples: Option<usize>,
    /// N_d as a factor of the number of unknowns (default 4).
    #[arg(long, value_name = "F", allow_hyphen_values = true)]
    n_samples_factor: Option<f64>,
    /// Number of frequency nodes of the band integral.
    #[arg(long, value_name = "N")]
    n_freq: Option<usize>,
    /// Photon noise: NET per bolometer sample in μK√s (> 0); default noise-free.
    #[arg(long, value_name = "UK_SQRT_S", allow_hyphen_values = true)]
    net_uk_sqrt_s: Option<f64>,
    /// Integration time of one sample in s (> 0, with --net-uk-sqrt-s; default 1).
    #[arg(long, value_name = "S", allow_hyphen_values = true)]
    sample_time_s: Option<f64>,
    /// Simulate and fit the auto terms (offset, same-horn ∥⊥) as 3 extra unknowns.
    #[arg(long)]
    auto_terms: bool,
    /// CAMB `*_lensedCls.dat` / `*_scalCls.dat` input spectra (default: embedded WMAP-5).
    #[arg(long, value_name = "PATH")]
    cl_file: Option<PathBuf>,
    /// uv-grid spacing of the sky modes in units of 1/√Ω (in (0, 0.5], default 0.25).
    #[arg(long, value_name = "STEP", allow_hyphen_values = true)]
    uv_step: Option<f64>,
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

/// The configuration from the arguments, starting from the paper's defaults.
fn config(args: &Args) -> anyhow::Result<McConfig> {
    let d = McConfig::default();
    let nu0_ghz = args.nu0_ghz.unwrap_or(d.nu0_ghz);
    if !(nu0_ghz.is_finite() && nu0_ghz > 0.0) {
        return Err(usage(
            "--nu0-ghz",
            format!("invalid nu0_ghz = {nu0_ghz}: must be > 0"),
        ));
    }
    let bandpass = bandpass_arg(
        &args.bandpass,
        args.bandwidth,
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
        n_horns: args.n_horns.unwrap_or(d.n_horns),
        horn_spacing_lambda: args.horn_spacing_lambda.unwrap_or(d.horn_spacing_lambda),
        fwhm_deg: args.fwhm_deg.unwrap_or(d.fwhm_deg),
        beam_frequency_scaling: args.beam_scaling == BeamScaling::Diffraction,
        nu0_ghz,
        bandpass,
        phase_law,
        phase_range_turns: args.phase_range_turns.unwrap_or(d.phase_range_turns),
        phase_scheme: match args.phase_scheme {
            SchemeArg::Coherent => PhaseScheme::Coherent,
            SchemeArg::Affine => PhaseScheme::Affine,
            SchemeArg::Random => PhaseScheme::Random,
        },
        n_phases: args.n_phases.unwrap_or(d.n_phases),
        n_subbands: args.n_subbands.unwrap_or(d.n_subbands),
        reconstruction: args.reconstruction.map(|r| match r {
            ReconstructionArg::Monochromatic => Reconstruction::Monochromatic,
            ReconstructionArg::Extended => Reconstruction::Extended,
            ReconstructionArg::Full => Reconstruction::Full,
        }),
        n_samples,
        n_freq: args.n_freq.unwrap_or(d.n_freq),
        n_maps: args.n_maps.unwrap_or(d.n_maps),
        net_uk_sqrt_s: args.net_uk_sqrt_s,
        sample_time_s: args.sample_time_s.unwrap_or(d.sample_time_s),
        seed: args.seed.unwrap_or(d.seed),
        uv_step: args.uv_step.unwrap_or(d.uv_step),
        auto_terms: args.auto_terms,
        cl_file: args.cl_file.clone(),
    })
}

/// The command-line flag of a rejected configuration parameter.
fn flag(err: &SimError, args: &Args) -> String {
    match err.parameter() {
        Some("n_samples") if args.n_samples.is_none() => "--n-samples-factor".to_owned(),
        Some("bandpass") if args.bandpass != "gaussian" && args.bandpass != "tophat" => {
            "--bandpass".to_owned()
        }
        Some("bandpass") => "--bandwidth".to_owned(),
        Some(parameter) => format!("--{}", parameter.replace('_', "-")),
        None => "--n-phases/--n-samples/--phase-range-turns".to_owned(),
    }
}

pub fn run(args: &Args) -> anyhow::Result<ExitCode> {
    let config = config(args)?;
    let result = bbi_sim::run(&config).map_err(|e| usage(&flag(&e, args), e))?;
    let text = match args.format {
        Format::Json => json(&config, &result, args.spectra)?,
        Format::Table => table(&config, &result, args.spectra),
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

fn json(config: &McConfig, result: &McResult, spectra: bool) -> anyhow::Result<String> {
    let mut value = serde_json::to_value(&result.summary).context("serializing the summary")?;
    let object = value.as_object_mut().context("summary is a JSON object")?;
    object.insert("reconstruction".into(), reconstruction_name(config).into());
    if spectra {
        object.insert(
            "spectra".into(),
            serde_json::to_value(&result.spectra).context("serializing the spectra")?,
        );
    }
    Ok(format!("{}\n", serde_json::to_string(&value)?))
}

fn table(config: &McConfig, result: &McResult, spectra: bool) -> String {
    let s = &result.summary;
    let mut out = String::new();
    let lines = [
        ("reconstruction", reconstruction_name(config).to_owned()),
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
