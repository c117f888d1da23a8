//! Command-line interface: one module per subcommand.

mod args;
mod eval;
mod exact;
mod instrument;
mod mc;
mod merge;
mod report;
mod slurm;
mod sweep;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Bad user input (an argument value the physics or the spec rejects): exit code 2.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct UsageError(pub String);

/// Wraps any displayable error as a [`UsageError`] naming the argument.
pub fn usage(argument: &str, err: impl std::fmt::Display) -> anyhow::Error {
    UsageError(format!("{argument}: {err}")).into()
}

/// A CSV field: quoted (with `"` doubled) when it holds a comma, a quote or a newline.
pub fn csv_field(text: &str) -> String {
    if text.contains([',', '"', '\n']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_owned()
    }
}

/// Design studies of broadband bolometric interferometers (QUBIC concept).
///
/// bbi evaluates the bandwidth-smearing physics of Charlassier et al. (A&A 2010):
/// the smearing penalty K_sp, virtual sub-band inefficiency and I→polarization leakage,
/// and what a design costs in r, one configuration at a time (`eval`, `mc`, `exact`) or
/// over design grids (`sweep`).
#[derive(Debug, Parser)]
#[command(name = "bbi", version, about, long_about)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Analytic quantities (κ1, Ω_s, K_sp, K_sp^SB, ...) of one configuration at many ℓ.
    Eval(eval::Args),
    /// Monte-Carlo simulation of one configuration: skies → samples → reconstruction → C_ℓ.
    Mc(mc::Args),
    /// Exact expectations of one configuration (no maps): bias, leakage, noise, r_spurious, σ(r).
    Exact(exact::Args),
    /// Run a sweep specification (`sweeps/*.toml`) and write Parquet tables.
    Sweep(sweep::Args),
    /// Merge shard outputs of one sweep into one dataset.
    Merge(merge::Args),
    /// Render the HTML and markdown design-review report of a results folder.
    Report(report::Args),
    /// Write (and optionally submit) a Slurm job array that runs a sweep in shards.
    Slurm(slurm::Args),
}

impl Cli {
    /// Runs the chosen subcommand.
    pub fn run(self) -> anyhow::Result<ExitCode> {
        match self.command {
            Command::Eval(args) => eval::run(&args),
            Command::Mc(args) => mc::run(&args),
            Command::Exact(args) => exact::run(&args),
            Command::Sweep(args) => sweep::run(&args),
            Command::Merge(args) => merge::run(&args),
            Command::Report(args) => report::run(&args),
            Command::Slurm(args) => slurm::run(&args),
        }
    }
}

#[cfg(test)]
mod tests {
    use bbi_results::{P, PARAMS, ParamSet, Stage, param_index};
    use clap::CommandFactory as _;

    use super::Cli;

    /// The registry parameter a flag sets, if any.
    fn parameter(long: &str) -> Option<P> {
        let name = match long {
            "beam-scaling" => "beam_frequency_scaling",
            other => &other.replace('-', "_"),
        };
        param_index(name).map(|i| P::ALL[i])
    }

    /// (flag, registry parameter, the flag's shown default) of a subcommand.
    fn registry_flags(subcommand: &str) -> Vec<(String, P, Option<String>)> {
        let cli = Cli::command();
        let cmd = cli.find_subcommand(subcommand).expect("subcommand");
        cmd.get_arguments()
            .filter_map(|arg| {
                let long = arg.get_long()?;
                let p = parameter(long)?;
                let default = arg
                    .get_default_values()
                    .first()
                    .map(|v| v.to_string_lossy().into_owned());
                let shown = default.or_else(|| {
                    let help = arg.get_help()?.to_string();
                    let start = help.find("[default: ")? + "[default: ".len();
                    Some(help[start..start + help[start..].find(']')?].to_owned())
                });
                Some((long.to_owned(), p, shown))
            })
            .collect()
    }

    /// The registry default as a flag shows it.
    fn registry_default(p: P) -> String {
        let d = ParamSet::defaults();
        match p {
            P::BeamFrequencyScaling => if d.flag(p) { "diffraction" } else { "none" }.to_owned(),
            _ => d.get(p).to_string(),
        }
    }

    #[test]
    fn mc_flags_default_to_the_registry_entry_by_entry() {
        // Every registry parameter but the analytic-only ones (t_cmb_k, kernel_model:
        // `bbi eval`) and the exact stage's sensitivity model.
        let mut absent = vec![P::TCmbK, P::KernelModel];
        absent.extend(P::ALL.into_iter().filter(|p| p.def().stage == Stage::Exact));
        assert_instrument_flags("mc", &absent);
    }

    #[test]
    fn exact_flags_default_to_the_registry_entry_by_entry() {
        // `bbi exact` draws no map: every instrument and sensitivity parameter but n_maps.
        assert_instrument_flags("exact", &[P::TCmbK, P::KernelModel, P::NMaps]);
    }

    /// Every registry parameter but `absent` is a flag of `subcommand`, and every flag
    /// shows the registry default.
    fn assert_instrument_flags(subcommand: &str, absent: &[P]) {
        let flags = registry_flags(subcommand);
        let covered: Vec<P> = flags.iter().map(|(_, p, _)| *p).collect();
        for def in PARAMS {
            let p = P::ALL[param_index(def.name).unwrap()];
            assert_eq!(
                covered.contains(&p),
                !absent.contains(&p),
                "{subcommand}: {}",
                def.name
            );
        }
        for (long, p, shown) in flags {
            // Photon noise and the automatic sample count have no numeric default to show.
            if matches!(p, P::NetUkSqrtS | P::AutoTerms) {
                continue;
            }
            assert_eq!(shown, Some(registry_default(p)), "--{long}");
        }
    }

    #[test]
    fn eval_flags_default_to_the_registry() {
        for (long, p, shown) in registry_flags("eval") {
            // `bbi eval` defaults to the paper's diffraction-limited refined kernel.
            if p == P::BeamFrequencyScaling {
                assert_eq!(shown.as_deref(), Some("diffraction"));
                continue;
            }
            if p == P::Bandwidth {
                continue; // documented in the flag's help text
            }
            assert_eq!(shown, Some(registry_default(p)), "--{long}");
        }
    }
}
