//! Argument types shared by several subcommands.

use bbi_results::{Choice, Kind, P, ParamSet};
use clap::builder::{PossibleValuesParser, TypedValueParser as _, ValueParser};

/// Output format of `bbi eval` and `bbi mc`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// Aligned text for people.
    Table,
    /// JSON.
    Json,
    /// Comma-separated values with a header line.
    Csv,
}

/// Beam size versus frequency.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum BeamScaling {
    /// Ω fixed.
    None,
    /// Diffraction-limited horns: Ω_ν = Ω(ν0/ν)².
    Diffraction,
}

impl BeamScaling {
    /// The flag value of the registry's `beam_frequency_scaling`.
    pub fn of(frequency_scaling: bool) -> Self {
        if frequency_scaling {
            Self::Diffraction
        } else {
            Self::None
        }
    }

    /// Whether the beam scales with frequency.
    pub fn scales(self) -> bool {
        self == Self::Diffraction
    }
}

/// The command-line flag of a registry parameter.
pub fn flag(p: P) -> String {
    match p {
        P::BeamFrequencyScaling => "--beam-scaling".to_owned(),
        p => format!("--{}", p.name().replace('_', "-")),
    }
}

/// The numeric flags whose values differ from the registry's defaults, `--a/--b`: the
/// suspects when a result is not finite and no single parameter can be blamed.
pub fn changed_flags(params: &ParamSet, extra: &[&str]) -> String {
    let defaults = ParamSet::defaults();
    let mut flags: Vec<String> = P::ALL
        .iter()
        .filter(|p| matches!(p.def().kind, Kind::Float | Kind::Int))
        .filter(|p| !params.get(**p).matches(defaults.get(**p)))
        .map(|p| flag(*p))
        .collect();
    flags.extend(extra.iter().map(|f| (*f).to_owned()));
    if flags.is_empty() {
        "configuration".to_owned()
    } else {
        flags.join("/")
    }
}

/// A value parser accepting the registry's names of a text parameter.
pub fn choice<C: Choice + Send + Sync + Clone>() -> ValueParser {
    PossibleValuesParser::new(C::NAMES)
        .map(|name| C::from_name(&name).expect("clap checked the name"))
        .into()
}
