//! Sweep specification files: TOML with spans → a validated, normalized [`Spec`], every
//! problem reported with its file, line, column, key and value.
//!
//! The parser walks the document once (`document`), building values as it goes
//! (`values`: scalars, value lists, axes and zips; `filters`: `where` filters, `[mc]`
//! and `[kernels]`), and collects every error rather than stopping at the first.

mod document;
mod filters;
mod values;

use std::collections::HashMap;
use std::ops::Range;
use std::path::Path;

use bbi_results::{
    Allowed, DefaultValue, Kind, Location, ParamDef, Spec, SpecError, SpecErrors, Stage, Value,
};
use toml::Spanned;
use toml::de::DeValue;

use crate::error::SweepError;

/// Reads and validates a spec file.
pub fn load_spec(path: &Path) -> Result<Spec, SweepError> {
    let text = std::fs::read_to_string(path).map_err(|e| SweepError::io(path, e))?;
    Ok(parse_spec(&text, &path.display().to_string())?)
}

/// Parses and validates spec text; `file` names it in errors.
pub fn parse_spec(text: &str, file: &str) -> Result<Spec, SpecErrors> {
    let mut p = Parser {
        src: text,
        file,
        errors: Vec::new(),
        locations: HashMap::new(),
        array_stages: Vec::new(),
    };
    let spec = p.document();
    match spec {
        Some(spec) if p.errors.is_empty() => Ok(spec),
        _ => Err(SpecErrors(p.errors)),
    }
}

const ELL_DEF: ParamDef = ParamDef {
    name: "ell",
    kind: Kind::Float,
    default: DefaultValue::F(100.0),
    allowed: Allowed::Float {
        lo: 0.0,
        hi: 100_000.0,
        open_lo: true,
        open_hi: false,
    },
    unit: "",
    stage: Stage::Analytic,
    doc: "multipole",
};

struct Parser<'a> {
    src: &'a str,
    file: &'a str,
    errors: Vec<SpecError>,
    locations: HashMap<String, Location>,
    array_stages: Vec<&'static str>,
}

type Val<'i> = Spanned<DeValue<'i>>;

impl Parser<'_> {
    fn location(&self, span: Range<usize>, key: &str) -> Location {
        let start = span.start.min(self.src.len());
        let before = &self.src[..start];
        let line = before.matches('\n').count() + 1;
        let column = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
        let mut value: String = self
            .src
            .get(span)
            .unwrap_or("")
            .split_whitespace()
            .collect::<Vec<_>>()
            .join(" ");
        if value.chars().count() > 60 {
            value = value.chars().take(57).collect::<String>() + "...";
        }
        Location {
            file: self.file.to_owned(),
            line,
            column,
            key: key.to_owned(),
            value,
        }
    }

    fn err(&mut self, span: Range<usize>, key: &str, message: impl Into<String>) {
        let e = self.location(span, key).error(message);
        self.errors.push(e);
    }

    /// An error located at a key, showing its value.
    fn err_kv(&mut self, k: Range<usize>, v: Range<usize>, key: &str, message: impl Into<String>) {
        let mut loc = self.location(k, key);
        loc.value = self.location(v, key).value;
        self.errors.push(loc.error(message));
    }
}

fn floats(vals: &[Value]) -> Vec<f64> {
    vals.iter().filter_map(Value::as_f64).collect()
}
