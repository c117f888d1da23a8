//! `bbi exact`: the exact expectations of one configuration, and what it costs in r.

use std::fmt::Write as _;
use std::process::ExitCode;

use anyhow::Context as _;
use bbi_results::{EXACT_BIN_COLUMNS, EXACT_SCALARS, P, ParamSet, Quantity, Value as Param};
use bbi_sim::{ExactResult, McConfig, Sensitivity};
use serde_json::{Map, Value};

use super::args::Format;
use super::instrument::{
    Echo, InstrumentArgs, config, config_echo, params, reconstruction_name, rejection,
};
use super::mc::field_line;

/// What `bbi exact --help` shows after the options: the output fields, from their one
/// declaration.
fn fields_help() -> String {
    let mut out = String::from(
        "Output (table: a `#` header echoing the configuration, the scalars one per line, then \
         the ℓ bins; json: one object with the scalars at the top level, `elapsed_s`, \
         `reconstruction`, `solver`, a `config` object and `bins`, a list of objects; csv: a header \
         line and a value line of the scalars and the configuration):\n",
    );
    for q in &EXACT_SCALARS {
        field_line(&mut out, q.name, q.doc);
    }
    field_line(
        &mut out,
        "solver",
        "solver of the pseudo-inverse rows: dense-qr, or block-cgls (conjugate gradients, \
         rows to 1e-9); --solver auto takes block-cgls above 5000 unknowns",
    );
    field_line(&mut out, "elapsed_s", "wall time in s");
    out.push_str("\nFields of each bin (the exact_spectra.parquet columns):\n");
    for q in &EXACT_BIN_COLUMNS {
        field_line(&mut out, q.name, q.doc);
    }
    out + "\nNo map is drawn: the numbers are the expectations over the Gaussian sky that \
           `bbi mc` samples (same instrument flags, same seed ⇒ same phase sequence), so a \
           Monte-Carlo mean converges to them as 1/√N_maps.\n\nThreads: every core \
           (RAYON_NUM_THREADS=N for fewer): the sums over sky modes and the\ndense QR run in \
           parallel. A sweep runs each point on one thread; the two agree to\nrounding \
           (~1e-11).\n\nExample:\n  bbi exact \
           --phase-law linear --n-subbands 5 --format json"
}

/// Exact expectations of one configuration: reconstructed and true band powers, leakage,
/// noise penalties and bias, r_spurious and σ(r), with no map drawn (see
/// [`fields_help`]).
#[derive(Debug, clap::Args)]
#[command(after_long_help = fields_help())]
pub struct Args {
    #[command(flatten)]
    instrument: InstrumentArgs,
    /// NET of a 20%-bandwidth bolometer in μK√s, for σ(r) and ΔC_ℓ^BI (NET² ∝ 0.20/b).
    #[arg(long, value_name = "UK_SQRT_S", allow_hyphen_values = true,
          default_value_t = ParamSet::defaults().f(P::NetBi20UkSqrtS))]
    net_bi_20_uk_sqrt_s: f64,
    /// Total integration time t in s, for σ(r) and ΔC_ℓ^BI (default one year).
    #[arg(long, value_name = "S", allow_hyphen_values = true,
          default_value_t = ParamSet::defaults().f(P::ObservingTimeS))]
    observing_time_s: f64,
    /// NET of the heterodyne interferometer compared with, in μK√s.
    #[arg(long, value_name = "UK_SQRT_S", allow_hyphen_values = true,
          default_value_t = ParamSet::defaults().f(P::NetHiUkSqrtS))]
    net_hi_uk_sqrt_s: f64,
    /// Beam FWHM in degrees of the imager compared with.
    #[arg(long, value_name = "DEG", allow_hyphen_values = true,
          default_value_t = ParamSet::defaults().f(P::ImagerFwhmDeg))]
    imager_fwhm_deg: f64,
    /// ℓ bins evaluated, each with all its baseline classes: 0 = all; n = n bins evenly
    /// spaced in the instrument's list, the first and the last included. Each reported bin
    /// is exact; the scalars (leakage, biases, r) weigh each bin by the bins it stands for
    /// and are then estimates of the array's. The cost grows with the classes evaluated;
    /// QUBIC's 400 horns (179 bins, 760 classes, the structured solver) fit with a few.
    #[arg(long, value_name = "N", allow_hyphen_values = true,
          default_value_t = ParamSet::defaults().count(P::ExactBins))]
    exact_bins: usize,
    /// Output format: table (human), json (one object) or csv (a header and a value line).
    #[arg(long, value_enum, default_value = "table")]
    format: Format,
}

pub fn run(args: &Args) -> anyhow::Result<ExitCode> {
    let sensitivity = vec![
        (P::NetBi20UkSqrtS, Param::Float(args.net_bi_20_uk_sqrt_s)),
        (P::ObservingTimeS, Param::Float(args.observing_time_s)),
        (P::NetHiUkSqrtS, Param::Float(args.net_hi_uk_sqrt_s)),
        (P::ImagerFwhmDeg, Param::Float(args.imager_fwhm_deg)),
        (P::ExactBins, Param::Int(args.exact_bins as i64)),
    ];
    let params = params(&args.instrument, sensitivity)?;
    let config = config(&args.instrument, &params)?;
    let result = bbi_sim::exact(&config, &Sensitivity::from_params(&params))
        .map_err(|e| rejection(&e, &args.instrument, &params, &config))?;
    let mut echo = config_echo(&config, &args.instrument);
    echo.push(("exact_bins", config.exact_bins.into()));
    let text = match args.format {
        Format::Json => json(&config, echo, &result)?,
        Format::Table => table(&echo, &result),
        Format::Csv => csv(&echo, &result),
    };
    std::io::Write::write_all(&mut std::io::stdout().lock(), text.as_bytes())
        .context("writing to stdout")?;
    Ok(ExitCode::SUCCESS)
}

/// A value as JSON: counts as integers.
fn number(q: &Quantity, value: f64) -> Value {
    if q.count {
        (value as u64).into()
    } else {
        value.into()
    }
}

fn json(config: &McConfig, echo: Echo, result: &ExactResult) -> anyhow::Result<String> {
    let mut object: Map<String, Value> = EXACT_SCALARS
        .iter()
        .zip(result.summary.values())
        .map(|(q, v)| (q.name.to_owned(), number(q, v)))
        .collect();
    object.insert("elapsed_s".into(), result.summary.elapsed_s.into());
    object.insert("reconstruction".into(), reconstruction_name(config).into());
    object.insert("solver".into(), result.summary.solver.into());
    object.insert("config".into(), super::mc::echo_object(echo));
    let bins: Vec<Value> = result
        .bins
        .iter()
        .map(|b| {
            let fields: Map<String, Value> = EXACT_BIN_COLUMNS
                .iter()
                .zip(b.values())
                .map(|(q, v)| (q.name.to_owned(), number(q, v)))
                .collect();
            Value::Object(fields)
        })
        .collect();
    object.insert("bins".into(), Value::Array(bins));
    Ok(format!(
        "{}\n",
        serde_json::to_string(&Value::Object(object))?
    ))
}

/// A value as text: counts as integers, measurements with 5 significant digits.
fn text(q: &Quantity, value: f64) -> String {
    super::mc::value_text(value, q.count)
}

/// The bin columns the table shows (all are in json and in exact_spectra.parquet).
const TABLE_BIN_COLUMNS: [&str; 9] = [
    "ell",
    "cl_true_tt",
    "cl_rec_tt",
    "cl_true_ee",
    "cl_rec_ee",
    "cl_true_bb",
    "cl_rec_bb",
    "tensor_bb_r1",
    "delta_cl_bi_bb",
];

fn table(echo: &[(&'static str, Value)], result: &ExactResult) -> String {
    let mut out = super::mc::echo_lines(echo);
    for (q, v) in EXACT_SCALARS.iter().zip(result.summary.values()) {
        let _ = writeln!(out, "{:<26} {}", q.name, text(q, v));
    }
    let _ = writeln!(out, "{:<26} {}", "solver", result.summary.solver);
    let _ = writeln!(out, "{:<26} {:.3}", "elapsed_s", result.summary.elapsed_s);
    let shown: Vec<usize> = TABLE_BIN_COLUMNS
        .iter()
        .filter_map(|name| EXACT_BIN_COLUMNS.iter().position(|q| q.name == *name))
        .collect();
    out.push('\n');
    for &i in &shown {
        let _ = write!(out, "{:>15}", EXACT_BIN_COLUMNS[i].name);
    }
    out.push('\n');
    for bin in &result.bins {
        let values = bin.values();
        for &i in &shown {
            let _ = write!(out, "{:>15}", text(&EXACT_BIN_COLUMNS[i], values[i]));
        }
        out.push('\n');
    }
    out
}

fn csv(echo: &[(&'static str, Value)], result: &ExactResult) -> String {
    let mut names: Vec<&str> = EXACT_SCALARS.iter().map(|q| q.name).collect();
    let mut values: Vec<String> = EXACT_SCALARS
        .iter()
        .zip(result.summary.values())
        .map(|(q, v)| text(q, v))
        .collect();
    names.extend(["solver", "elapsed_s"]);
    values.push(result.summary.solver.to_owned());
    values.push(format!("{:.3}", result.summary.elapsed_s));
    super::mc::echo_csv(echo, &mut names, &mut values);
    format!("{}\n{}\n", names.join(","), values.join(","))
}
