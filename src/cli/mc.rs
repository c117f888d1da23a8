//! `bbi mc`: Monte-Carlo run of one configuration.

use std::fmt::Write as _;
use std::process::ExitCode;

use anyhow::Context as _;
use bbi_results::schema::{McScalar, col};
use bbi_results::{P, Value as Param};
use bbi_sim::{McConfig, McResult};
use serde_json::Value;

use super::args::Format;
use super::instrument::{
    Echo, InstrumentArgs, config, config_echo, params, reconstruction_name, rejection,
};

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
Threads: every core (RAYON_NUM_THREADS=N for fewer): the maps and the dense QR run in
parallel. A sweep runs each point on one thread; the two agree to rounding (~1e-11).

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
pub(super) fn field_line(out: &mut String, name: &str, text: &str) {
    const INDENT: usize = 20;
    let mut line = format!("  {name:<18}");
    if name.chars().count() >= 18 {
        // A long name gets a line of its own, the text below it.
        let _ = writeln!(out, "{}", line.trim_end());
        line = " ".repeat(INDENT);
    }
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
    #[command(flatten)]
    instrument: InstrumentArgs,
    /// Number of CMB realizations (≥ 1).
    #[arg(long, value_name = "N", allow_hyphen_values = true, default_value_t = McConfig::default().n_maps)]
    n_maps: usize,
    /// Output format: table (human), json (one object) or csv (a header and a value line).
    #[arg(long, value_enum, default_value = "table")]
    format: Format,
    /// Also print the binned spectra rows.
    #[arg(long)]
    spectra: bool,
}

pub fn run(args: &Args) -> anyhow::Result<ExitCode> {
    let n_maps = i64::try_from(args.n_maps).unwrap_or(i64::MAX);
    let params = params(&args.instrument, vec![(P::NMaps, Param::Int(n_maps))])?;
    let config = config(&args.instrument, &params)?;
    let result =
        bbi_sim::run(&config).map_err(|e| rejection(&e, &args.instrument, &params, &config))?;
    let mut echo = config_echo(&config, &args.instrument);
    echo.insert(14, ("n_maps", config.n_maps.into()));
    let text = match args.format {
        Format::Json => json(&config, echo, &result, args.spectra)?,
        Format::Table => table(&echo, &result, args.spectra),
        Format::Csv => csv(&echo, &result),
    };
    std::io::Write::write_all(&mut std::io::stdout().lock(), text.as_bytes())
        .context("writing to stdout")?;
    Ok(ExitCode::SUCCESS)
}

fn json(config: &McConfig, echo: Echo, result: &McResult, spectra: bool) -> anyhow::Result<String> {
    let mut value = serde_json::to_value(&result.summary).context("serializing the summary")?;
    let object = value.as_object_mut().context("summary is a JSON object")?;
    object.insert("reconstruction".into(), reconstruction_name(config).into());
    object.insert("config".into(), echo_object(echo));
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
    let mut out = echo_lines(echo);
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
    value_text(s.scalar(scalar), scalar.is_count())
}

/// An output number as text: counts as integers, measurements with 5 significant digits.
pub(super) fn value_text(value: f64, count: bool) -> String {
    if count {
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
    echo_csv(echo, &mut names, &mut values);
    format!("{}\n{}\n", names.join(","), values.join(","))
}

/// The `# name value` header lines echoing a configuration.
pub(super) fn echo_lines(echo: &[(&'static str, Value)]) -> String {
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
    out
}

/// The echoed configuration as a JSON object.
pub(super) fn echo_object(echo: Echo) -> Value {
    Value::Object(
        echo.into_iter()
            .map(|(name, value)| (name.to_owned(), value))
            .collect(),
    )
}

/// Appends the echoed configuration to CSV names and values.
pub(super) fn echo_csv<'a>(
    echo: &'a [(&'static str, Value)],
    names: &mut Vec<&'a str>,
    values: &mut Vec<String>,
) {
    for (name, value) in echo {
        names.push(name);
        values.push(match value {
            Value::String(text) => super::csv_field(text),
            Value::Null => String::new(),
            other => other.to_string(),
        });
    }
}
