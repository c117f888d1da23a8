//! The normalized sweep specification: the fully expanded form of a spec file (every
//! range turned into its values, every unset parameter given its default). Its JSON is
//! what gets hashed, stored in the Parquet metadata and `sweep.json`, compared on
//! `--resume` and `bbi merge`, and read back by the report. The TOML parser that builds
//! it lives in the sweep crate.

use std::collections::{BTreeMap, HashMap};
use std::fmt;

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::params::{Kind, PARAMS, Value, param_index};

/// Largest grid a spec may describe.
pub const MAX_POINTS: u64 = 100_000_000;

/// Default number of points per Parquet row group.
pub const DEFAULT_ROW_GROUP_POINTS: usize = 256;

/// Default number of samples of each kernel profile.
pub const DEFAULT_KERNEL_POINTS: usize = 41;

/// Parameters restricted to given values: a point matches when every listed parameter
/// takes one of its listed values (empty filter: every point).
pub type Filter = BTreeMap<String, Vec<Value>>;

/// Longitudinal kernel profiles to tabulate (`kernels.parquet`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct KernelSpec {
    /// Reference multipoles ℓ0.
    pub ell0: Vec<f64>,
    /// Samples of w/u0 per profile.
    pub n_points: usize,
    /// Points that get profiles (kernels depend only on the instrument, so a filter
    /// such as `{ n_subbands = [1], phase_law = ["constant"] }` avoids duplicates).
    #[serde(rename = "where")]
    pub filter: Filter,
}

/// A validated, normalized sweep specification.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Spec {
    /// Sweep name (default output folder `results/<name>`).
    pub name: String,
    /// Free text.
    pub description: String,
    /// Master seed; each point's seed hashes it with the point's parameters.
    pub seed: u64,
    /// Stages in canonical order: a non-empty subset of `analytic`, `exact`, `mc`.
    pub stages: Vec<String>,
    /// ℓ grid of the analytic stage.
    pub ell: Vec<f64>,
    /// Points per Parquet row group.
    pub row_group_points: usize,
    /// Kernel profiles, if requested.
    pub kernels: Option<KernelSpec>,
    /// Points on which the MC stage runs: those matching any of these filters (no
    /// filter: every point, when `mc` is a stage). One per `[[mc]]` table.
    pub mc_where: Vec<Filter>,
    /// Points on which the exact stage runs, like [`Spec::mc_where`]: one per `[[exact]]`
    /// table (absent from the JSON when empty, so that specs without it keep their hash).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub exact_where: Vec<Filter>,
    /// Every parameter that does not vary, with its value (defaults included).
    pub fixed: BTreeMap<String, Value>,
    /// Grid dimensions in canonical order (earlier varies slower): each is one axis or
    /// one zip group, mapping its parameters to equally long value lists.
    pub dims: Vec<BTreeMap<String, Vec<Value>>>,
    /// Where each parameter was set in the file, for errors found later.
    #[serde(skip)]
    pub locations: HashMap<String, Location>,
}

/// A place in the spec file.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Location {
    /// The file as given.
    pub file: String,
    /// 1-based line.
    pub line: usize,
    /// 1-based column.
    pub column: usize,
    /// Dotted key.
    pub key: String,
    /// Source text of the value.
    pub value: String,
}

impl Location {
    /// An error at this location.
    pub fn error(&self, message: impl Into<String>) -> SpecError {
        SpecError {
            file: self.file.clone(),
            line: self.line,
            column: self.column,
            key: self.key.clone(),
            value: self.value.clone(),
            message: message.into(),
        }
    }
}

/// One problem in a sweep specification, located in its file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SpecError {
    /// The spec file as given.
    pub file: String,
    /// 1-based line (0 when the problem has no location, e.g. an empty grid).
    pub line: usize,
    /// 1-based column.
    pub column: usize,
    /// Dotted key path, e.g. `axes.bandwidth`.
    pub key: String,
    /// The offending value as written in the file.
    pub value: String,
    /// What is wrong, including the allowed range.
    pub message: String,
}

impl fmt::Display for SpecError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}:{}: ", self.file, self.line, self.column)?;
        if !self.key.is_empty() {
            write!(f, "{}", self.key)?;
            if !self.value.is_empty() {
                write!(f, " = {}", self.value)?;
            }
            write!(f, ": ")?;
        }
        write!(f, "{}", self.message)
    }
}

/// All problems found in a spec (validation does not stop at the first one).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SpecErrors(pub Vec<SpecError>);

impl fmt::Display for SpecErrors {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, e) in self.0.iter().enumerate() {
            if i > 0 {
                write!(f, "; ")?;
            }
            write!(f, "{e}")?;
        }
        Ok(())
    }
}

impl std::error::Error for SpecErrors {}

impl Spec {
    /// Reads a normalized spec back from its JSON (Parquet metadata, `sweep.json`).
    pub fn from_normalized_json(json: &str) -> Result<Self, serde_json::Error> {
        let mut spec: Self = serde_json::from_str(json)?;
        // Untagged JSON numbers: a float parameter written as an integer stays a float.
        let fix = |name: &str, v: &mut Value| {
            if let (Some(i), Value::Int(n)) = (param_index(name), &*v)
                && PARAMS[i].kind == Kind::Float
            {
                *v = Value::Float(*n as f64);
            }
        };
        for (k, v) in &mut spec.fixed {
            fix(k, v);
        }
        for dim in &mut spec.dims {
            for (k, vs) in dim.iter_mut() {
                for v in vs.iter_mut() {
                    fix(k, v);
                }
            }
        }
        Ok(spec)
    }

    /// Canonical JSON of the normalized spec (what is hashed and stored).
    pub fn normalized_json(&self) -> String {
        serde_json::to_string(self).expect("a spec always serializes")
    }

    /// SHA-256 (hex) of [`Spec::normalized_json`].
    pub fn hash(&self) -> String {
        hex(&Sha256::digest(self.normalized_json().as_bytes()))
    }

    /// Whether the analytic stage runs.
    pub fn runs_analytic(&self) -> bool {
        self.stages.iter().any(|s| s == "analytic")
    }

    /// Whether the exact stage runs (on the points matching [`Spec::exact_where`]).
    pub fn runs_exact(&self) -> bool {
        self.stages.iter().any(|s| s == "exact")
    }

    /// Whether the MC stage runs (on the points matching [`Spec::mc_where`]).
    pub fn runs_mc(&self) -> bool {
        self.stages.iter().any(|s| s == "mc")
    }

    /// Number of grid points.
    pub fn n_points(&self) -> u64 {
        self.dims
            .iter()
            .map(|d| d.values().next().map_or(1, Vec::len) as u64)
            .product()
    }

    /// The location of a parameter's setting (or a location naming only the key).
    pub fn location_of(&self, param: &str) -> Location {
        self.locations
            .get(param)
            .cloned()
            .unwrap_or_else(|| Location {
                key: param.to_owned(),
                ..Location::default()
            })
    }
}

/// Lower-case hex of a digest.
pub fn hex(bytes: &[u8]) -> String {
    use std::fmt::Write;
    bytes.iter().fold(String::new(), |mut s, b| {
        let _ = write!(s, "{b:02x}");
        s
    })
}
