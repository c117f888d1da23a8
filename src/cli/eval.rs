//! `bbi eval`: analytic quantities of one configuration at many ℓ.

use std::fmt::Write as _;
use std::process::ExitCode;

use anyhow::Context as _;
use bbi_physics::{
    Bandpass, BandwidthConvention, Beam, EllRecord, Instrument, KernelModel, PhysicsError,
    convert_bandwidth, ell_records, kappa2,
};

use bbi_results::{P, ParamSet, Value as Param};

use super::args::{BeamScaling, Format, changed_flags, flag};
use super::usage;
use bbi_results::schema::ELL_RECORD_COLUMNS;

/// Shown by `bbi eval --help`: what the numbers mean.
const CONVENTIONS: &str = "\
Prints one record per (ℓ, n_subbands), ℓ-major, with the fields ell, n_subbands, kappa1,
omega_s_sr, k_sp, k_sp_subband, subband_inefficiency, ell_centroid_shift (the columns of
ell.parquet).

Conventions (docs/conventions.md):
  bandwidth  paper b = Δν/ν0 with Δν = ∫J dν / J(ν0); a Gaussian of b = 0.2 has
             σ_ν/ν0 = 0.0798 (QUBIC edges 0.188, litebird_sim 0.283)
  beam       FWHM of the power pattern, Ω = 2πσ² (15° ⇒ 0.077661 sr)
  ℓ          2π|u0|, u0 in wavelengths at ν0
  kappa1     Ω/Ω_s, Ω_s = K(u0, w = u0) in sr
  k_sp       κ1^{3/2};  k_sp_subband = n κ1(b/n)^{3/2}, κ1 of the band shape stretched
             to b/n (Gaussian, approximate kernel: n (1 + (κ1² − 1)/n²)^{3/4})
  shift      ℓ_c − ℓ, ℓ_c the centroid of the window |K(u0, w)|² projected on u0
             (0 for the approximate kernel of a band symmetric about ν0)
Defaults are the paper's fiducial instrument (15°, 90 GHz, 20% Gaussian band).

Example:
  bbi eval --fwhm-deg 15 --nu0-ghz 90 --bandwidth 0.2 --bandpass gaussian \\
           --ell 50,100,150,200 --n-subbands 1,2,5 --format json";

/// The default `--ell` list.
const DEFAULT_ELL: &str = "50,100,150,200";

/// Analytic smearing quantities (κ1, Ω_s, K_sp, K_sp^SB, ...) of one configuration
/// (see [`CONVENTIONS`]).
#[derive(Debug, clap::Args)]
#[command(after_long_help = CONVENTIONS)]
pub struct Args {
    /// FWHM of the horns' power pattern at ν0, in degrees (> 0).
    #[arg(
        long,
        value_name = "DEG",
        default_value_t = 15.0,
        allow_hyphen_values = true
    )]
    fwhm_deg: f64,
    /// Central frequency ν0 in GHz (> 0); a tabulated bandpass's frequencies are in GHz
    /// too, converted to x = ν/ν0 with this ν0.
    #[arg(
        long,
        value_name = "GHZ",
        default_value_t = 90.0,
        allow_hyphen_values = true
    )]
    nu0_ghz: f64,
    /// Bandwidth of a gaussian or tophat band, in (0, 2) in the paper convention
    /// (default 0.2). Not allowed with a tabulated band (the table fixes it).
    #[arg(long, value_name = "B", allow_hyphen_values = true)]
    bandwidth: Option<f64>,
    /// Convention of --bandwidth: paper (Δν = ∫J/J(ν0)), qubic (2(ν_max − ν_min)/
    /// (ν_max + ν_min), half-maximum edges) or litebird ((∫J)²/∫J²); converted to the
    /// paper convention for the band shape.
    #[arg(long, value_name = "CONVENTION", value_enum, default_value = "paper")]
    bandwidth_convention: ConventionArg,
    /// Band shape: `gaussian`, `tophat`, or the path of a two-column text table
    /// (frequency in GHz, weight; `#` comments; linear between rows, zero outside).
    #[arg(long, value_name = "SHAPE|PATH", default_value = "gaussian")]
    bandpass: String,
    /// Multipoles ℓ ≥ 0: a comma list and/or ranges START:STOP:STEP (inclusive).
    #[arg(
        long,
        value_name = "LIST",
        value_delimiter = ',',
        default_value = DEFAULT_ELL,
        allow_hyphen_values = true
    )]
    ell: Vec<String>,
    /// Numbers of virtual sub-bands n ≥ 1 (comma list).
    #[arg(
        long,
        value_name = "LIST",
        value_delimiter = ',',
        default_value = "1",
        allow_hyphen_values = true
    )]
    n_subbands: Vec<u32>,
    /// Output format: table (human, with a header of derived instrument numbers),
    /// json (an array of records, one per line) or csv.
    #[arg(long, value_enum, default_value = "table")]
    format: Format,
    /// Use the refined kernel β̃^T (exact CMB Planck derivative, frequency-dependent
    /// beam) instead of the approximate β̃.
    #[arg(long)]
    refined: bool,
    /// Beam size versus frequency in the refined kernel: diffraction (Ω_ν = Ω(ν0/ν)²,
    /// the paper's) or none (Ω fixed).
    #[arg(long, value_enum, default_value = "diffraction")]
    beam_scaling: BeamScaling,
    /// Black-body temperature for the refined kernel and κ2, in K (> 0).
    #[arg(long, value_name = "K", default_value_t = bbi_physics::T_CMB_K, allow_hyphen_values = true)]
    t_cmb_k: f64,
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
enum ConventionArg {
    Paper,
    Qubic,
    Litebird,
}

/// Record fields in output order (also the CSV header): `ell`, `n_subbands`, then the
/// analytic columns of ell.parquet that do not depend on the bolometer's position.
fn fields() -> Vec<&'static str> {
    let [ell, rest @ ..] = ELL_RECORD_COLUMNS;
    let mut fields = vec![ell, "n_subbands"];
    fields.extend(rest);
    fields
}

/// Parses `--ell` items: numbers or inclusive START:STOP:STEP ranges.
fn parse_ells(items: &[String]) -> anyhow::Result<Vec<f64>> {
    let number = |text: &str| -> anyhow::Result<f64> {
        let value: f64 = text
            .trim()
            .parse()
            .map_err(|_| usage("--ell", format!("{text:?} is not a number")))?;
        if !(value.is_finite() && value >= 0.0) {
            return Err(usage(
                "--ell",
                format!("invalid ell = {value}: must be ≥ 0"),
            ));
        }
        Ok(value)
    };
    let mut ells = Vec::new();
    for item in items {
        let parts: Vec<&str> = item.split(':').collect();
        match parts.as_slice() {
            [single] => ells.push(number(single)?),
            [start, stop, step] => {
                let (start, stop, step) = (number(start)?, number(stop)?, number(step)?);
                if step <= 0.0 || stop < start {
                    return Err(usage(
                        "--ell",
                        format!("range {item:?} needs STEP > 0 and STOP ≥ START"),
                    ));
                }
                let count = ((stop - start) / step + 1e-9).floor() as usize;
                if count > 10_000_000 {
                    return Err(usage(
                        "--ell",
                        format!("range {item:?} has too many values"),
                    ));
                }
                ells.extend((0..=count).map(|i| start + step * i as f64));
            }
            _ => {
                return Err(usage(
                    "--ell",
                    format!("{item:?} is neither a number nor START:STOP:STEP"),
                ));
            }
        }
    }
    Ok(ells)
}

/// The `--bandpass SHAPE|PATH` and `--bandwidth B` pair shared by the subcommands:
/// `gaussian` or `tophat` of bandwidth `bandwidth` (default 0.2) given in convention
/// `from` and converted to the paper's, or a two-column table file (frequency in GHz,
/// weight) read here and expressed at ν0 = `nu0_ghz` (a bandwidth is then an error).
/// Every rejection is a usage error naming `--bandpass` or `--bandwidth`.
pub(super) fn bandpass_arg(
    shape_or_path: &str,
    bandwidth: Option<f64>,
    from: BandwidthConvention,
    nu0_ghz: f64,
) -> anyhow::Result<Bandpass> {
    let shape = match shape_or_path {
        "gaussian" => Bandpass::gaussian(0.2),
        "tophat" | "top-hat" => Bandpass::top_hat(0.2),
        path => {
            if bandwidth.is_some() {
                return Err(usage(
                    "--bandwidth",
                    "not allowed with a tabulated --bandpass (the table fixes the band)",
                ));
            }
            let text = std::fs::read_to_string(path)
                .map_err(|e| usage("--bandpass", format!("cannot read {path}: {e}")))?;
            return Bandpass::from_table(&text, nu0_ghz)
                .map_err(|e| usage("--bandpass", format!("{path}: {e}")));
        }
    }
    .map_err(|e| usage("--bandpass", e))?;
    let paper = convert_bandwidth(
        bandwidth.unwrap_or(0.2),
        from,
        BandwidthConvention::Paper,
        &shape,
    )
    .map_err(|e| usage("--bandwidth", e))?;
    shape.stretched(paper).map_err(|e| usage("--bandwidth", e))
}

/// The flag of a physics parameter name (as `PhysicsError` spells it).
fn flag_of(parameter: &str) -> String {
    match parameter {
        // The solid angle follows from the FWHM.
        "omega_sr" => "--fwhm-deg".to_owned(),
        name => {
            bbi_results::param_index(name).map_or_else(|| "--ell".to_owned(), |i| flag(P::ALL[i]))
        }
    }
}

/// A physics error as a usage error naming the flag at fault; for a result that is not
/// finite, the flags the user changed (`suspects`).
fn physics_usage(err: &PhysicsError, suspects: &str) -> anyhow::Error {
    match err {
        PhysicsError::OutOfRange { parameter, .. } => usage(&flag_of(parameter), err),
        PhysicsError::Table { .. } => usage("--bandpass", err),
        PhysicsError::NonFinite { .. } => usage(suspects, err),
    }
}

/// Builds the instrument from the arguments, the registry's limits checked first (the
/// same as a sweep spec's); every rejection names its argument.
fn instrument(args: &Args) -> anyhow::Result<(Instrument, ParamSet)> {
    let mut params = ParamSet::defaults();
    for (p, value) in [
        (P::FwhmDeg, args.fwhm_deg),
        (P::Nu0Ghz, args.nu0_ghz),
        (P::TCmbK, args.t_cmb_k),
    ] {
        params
            .set(p, Param::Float(value))
            .map_err(|e| usage(&flag(p), e))?;
    }
    let beam = Beam::from_fwhm_deg(args.fwhm_deg, args.beam_scaling.scales())
        .map_err(|e| physics_usage(&e, "--fwhm-deg"))?;
    let from = match args.bandwidth_convention {
        ConventionArg::Paper => BandwidthConvention::Paper,
        ConventionArg::Qubic => BandwidthConvention::QubicEdges,
        ConventionArg::Litebird => BandwidthConvention::LitebirdSim,
    };
    let bandpass = bandpass_arg(&args.bandpass, args.bandwidth, from, args.nu0_ghz)?;
    if !matches!(bandpass, Bandpass::Tabulated { .. }) {
        params
            .set(P::Bandwidth, Param::Float(bandpass.bandwidth()))
            .map_err(|e| usage("--bandwidth", e))?;
    }
    let instrument = Instrument {
        beam,
        bandpass,
        nu0_ghz: args.nu0_ghz,
        t_cmb_k: args.t_cmb_k,
    };
    Ok((instrument, params))
}

pub fn run(args: &Args) -> anyhow::Result<ExitCode> {
    let (instrument, params) = instrument(args)?;
    let ells = parse_ells(&args.ell)?;
    for &n in &args.n_subbands {
        ParamSet::defaults()
            .set(P::NSubbands, Param::Int(i64::from(n)))
            .map_err(|e| usage("--n-subbands", e))?;
    }
    let model = if args.refined {
        KernelModel::Refined
    } else {
        KernelModel::Approximate
    };
    let records = ell_records(&instrument, &ells, &args.n_subbands, model).map_err(|e| {
        let ell_flag: &[&str] = if args.ell.join(",") == DEFAULT_ELL {
            &[]
        } else {
            &["--ell"]
        };
        physics_usage(&e, &changed_flags(&params, ell_flag))
    })?;
    let text = match args.format {
        Format::Json => json(&records)?,
        Format::Csv => csv(&records),
        Format::Table => table(&instrument, model, &records)?,
    };
    std::io::Write::write_all(&mut std::io::stdout().lock(), text.as_bytes())
        .context("writing to stdout")?;
    Ok(ExitCode::SUCCESS)
}

/// Record cells in field order: full precision, or `decimals` for the table
/// (ℓ and n keep their own form).
fn cells(r: &EllRecord, decimals: Option<usize>) -> [String; 9] {
    // Fixed decimals read best in the usual range; outside it they would print 1e300 as
    // 300 digits and 1e-9 as 0.000000, so scientific notation takes over.
    let real = |v: f64| match decimals {
        None => format!("{v}"),
        Some(d) if v == 0.0 || (1e-3..1e6).contains(&v.abs()) => format!("{v:.d$}"),
        Some(d) => format!("{v:.d$e}"),
    };
    [
        format!("{}", r.ell),
        format!("{}", r.n_subbands),
        real(r.kappa1),
        real(r.omega_s_sr),
        real(r.k_sp),
        real(r.k_sp_subband),
        real(r.subband_inefficiency),
        real(r.ell_centroid_shift),
        // Empty where the optimum is not defined (refined kernel, no valid b*).
        r.optimal_bandwidth.map_or_else(String::new, real),
    ]
}

fn json(records: &[EllRecord]) -> anyhow::Result<String> {
    let lines = records
        .iter()
        .map(serde_json::to_string)
        .collect::<Result<Vec<_>, _>>()
        .context("serialising records")?;
    Ok(format!("[\n{}\n]\n", lines.join(",\n")))
}

fn csv(records: &[EllRecord]) -> String {
    let mut out = fields().join(",") + "\n";
    for r in records {
        out += &cells(r, None).join(",");
        out.push('\n');
    }
    out
}

fn table(
    instrument: &Instrument,
    model: KernelModel,
    records: &[EllRecord],
) -> anyhow::Result<String> {
    let band = &instrument.bandpass;
    let paper = band.bandwidth();
    let convert = |to| convert_bandwidth(paper, BandwidthConvention::Paper, to, band);
    let qubic = convert(BandwidthConvention::QubicEdges)?;
    let litebird = convert(BandwidthConvention::LitebirdSim)?;
    let k2 = kappa2(band, instrument.nu0_ghz, instrument.t_cmb_k)?;
    let shape = match band {
        Bandpass::Gaussian { .. } => "gaussian",
        Bandpass::TopHat { .. } => "top-hat",
        Bandpass::Tabulated { .. } => "tabulated",
    };
    let mut out = String::new();
    writeln!(
        out,
        "# beam Ω = {:.6} sr (f_sky = {:.5}), ν0 = {} GHz, {shape} band b = {paper:.4} (paper) = {qubic:.4} (QUBIC edges) = {litebird:.4} (litebird_sim)",
        instrument.beam.omega_sr,
        instrument.beam.f_sky(),
        instrument.nu0_ghz
    )?;
    writeln!(
        out,
        "# kernel: {}, κ2 − 1 = {:+.3e} at T = {} K",
        match model {
            KernelModel::Approximate => "approximate β̃",
            KernelModel::Refined => "refined β̃^T",
        },
        k2 - 1.0,
        instrument.t_cmb_k
    )?;
    let rows: Vec<[String; 9]> = records.iter().map(|r| cells(r, Some(6))).collect();
    let widths: Vec<usize> = (0..fields().len())
        .map(|i| {
            rows.iter()
                .map(|r| r[i].len())
                .chain([fields()[i].len()])
                .max()
                .unwrap_or(0)
        })
        .collect();
    let line = |cells: &[&str]| -> String {
        cells
            .iter()
            .zip(&widths)
            .map(|(c, w)| format!("{c:>w$}"))
            .collect::<Vec<_>>()
            .join("  ")
            + "\n"
    };
    out += &line(&fields());
    for row in &rows {
        out += &line(&row.iter().map(String::as_str).collect::<Vec<_>>());
    }
    Ok(out)
}
