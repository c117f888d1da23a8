//! The registry of point parameters: every scalar a sweep can fix or vary, its type,
//! default, allowed range and unit (the unit is part of the name, as in the tables).

use std::fmt;

use serde::{Deserialize, Serialize};

use crate::choices::{
    BandShape, Choice, KernelKind, PhaseScheme, ReconstructionChoice, ShifterLaw, SolverChoice,
};

/// A parameter's value type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// 64-bit float (TOML integers are accepted and converted).
    Float,
    /// Integer.
    Int,
    /// One of a fixed set of names.
    Str,
    /// `true` / `false`.
    Bool,
}

/// One parameter value. Serialized untagged, so floats keep their `.0` in JSON.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Value {
    /// A boolean.
    Bool(bool),
    /// An integer.
    Int(i64),
    /// A float.
    Float(f64),
    /// A name.
    Str(String),
}

impl Value {
    /// The value as a float (integers convert; `None` for names and booleans).
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Self::Float(x) => Some(*x),
            Self::Int(i) => Some(*i as f64),
            Self::Bool(_) | Self::Str(_) => None,
        }
    }

    /// The value as an integer (`None` for other kinds).
    pub fn as_i64(&self) -> Option<i64> {
        match self {
            Self::Int(i) => Some(*i),
            _ => None,
        }
    }

    /// The value as a name (`None` for other kinds).
    pub fn as_str(&self) -> Option<&str> {
        match self {
            Self::Str(s) => Some(s),
            _ => None,
        }
    }

    /// The value as a boolean (`None` for other kinds).
    pub fn as_bool(&self) -> Option<bool> {
        match self {
            Self::Bool(b) => Some(*b),
            _ => None,
        }
    }

    /// Equality used by `where` filters and duplicate checks: floats within a relative
    /// 1e-9, so that a linspace value matches the number a user types.
    pub fn matches(&self, other: &Self) -> bool {
        match (self, other) {
            (Self::Float(_) | Self::Int(_), Self::Float(_) | Self::Int(_)) => {
                let (a, b) = (
                    self.as_f64().unwrap_or(f64::NAN),
                    other.as_f64().unwrap_or(f64::NAN),
                );
                (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1e-300)
            }
            _ => self == other,
        }
    }
}

impl fmt::Display for Value {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Bool(b) => write!(f, "{b}"),
            Self::Int(i) => write!(f, "{i}"),
            Self::Float(x) => write!(f, "{}", Number(*x)),
            Self::Str(s) => write!(f, "{s}"),
        }
    }
}

/// A float for people: plain notation in 1e-5 ≤ |x| < 1e15 (and 0), scientific outside,
/// so that 1e308 prints as `1e308`, not as 309 digits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Number(pub f64);

impl fmt::Display for Number {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let x = self.0;
        if x == 0.0 || !x.is_finite() || (1e-5..1e15).contains(&x.abs()) {
            write!(f, "{x}")
        } else {
            write!(f, "{x:e}")
        }
    }
}

/// The allowed values of a parameter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Allowed {
    /// A float interval; `open_lo`/`open_hi` exclude the bound.
    Float {
        /// Lower bound.
        lo: f64,
        /// Upper bound.
        hi: f64,
        /// Lower bound excluded.
        open_lo: bool,
        /// Upper bound excluded.
        open_hi: bool,
    },
    /// An inclusive integer interval.
    Int {
        /// Lower bound.
        lo: i64,
        /// Upper bound.
        hi: i64,
    },
    /// A perfect square in an inclusive interval (horn counts of square arrays).
    Square {
        /// Lower bound.
        lo: i64,
        /// Upper bound.
        hi: i64,
    },
    /// One of these names.
    Choice(&'static [&'static str]),
    /// Any boolean.
    Bool,
}

impl Allowed {
    /// Whether `v` (already of the right kind) is allowed.
    pub fn contains(&self, v: &Value) -> bool {
        match (*self, v) {
            (
                Self::Float {
                    lo,
                    hi,
                    open_lo,
                    open_hi,
                },
                _,
            ) => {
                let x = v.as_f64().unwrap_or(f64::NAN);
                x.is_finite()
                    && (if open_lo { x > lo } else { x >= lo })
                    && (if open_hi { x < hi } else { x <= hi })
            }
            (Self::Int { lo, hi }, Value::Int(i)) => (lo..=hi).contains(i),
            (Self::Square { lo, hi }, Value::Int(i)) => {
                let r = (*i as f64).sqrt().round() as i64;
                (lo..=hi).contains(i) && r * r == *i
            }
            (Self::Choice(names), Value::Str(s)) => names.contains(&s.as_str()),
            (Self::Bool, Value::Bool(_)) => true,
            _ => false,
        }
    }
}

impl fmt::Display for Allowed {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::Float {
                lo,
                hi,
                open_lo,
                open_hi,
            } => write!(
                f,
                "{}{lo}, {hi}{}",
                if open_lo { '(' } else { '[' },
                if open_hi { ')' } else { ']' }
            ),
            Self::Int { lo, hi } => write!(f, "integers in [{lo}, {hi}]"),
            Self::Square { lo, hi } => write!(f, "perfect squares in [{lo}, {hi}]"),
            Self::Choice(names) => write!(f, "one of {}", names.join(", ")),
            Self::Bool => write!(f, "true or false"),
        }
    }
}

/// A default value (static, so the registry can be a `static`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DefaultValue {
    /// Float default.
    F(f64),
    /// Integer default.
    I(i64),
    /// Name default.
    S(&'static str),
    /// Boolean default.
    B(bool),
}

impl DefaultValue {
    /// The default as a [`Value`].
    pub fn value(self) -> Value {
        match self {
            Self::F(x) => Value::Float(x),
            Self::I(i) => Value::Int(i),
            Self::S(s) => Value::Str(s.to_owned()),
            Self::B(b) => Value::Bool(b),
        }
    }
}

/// Which stage reads a parameter (documentation only: every parameter
/// is a column of `points.parquet` whatever the stages).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// The analytic layer (and the MC, which shares the instrument).
    Analytic,
    /// The Monte-Carlo (the bolometer's position also sets the analytic power kept of
    /// `ell.parquet`, which `bbi eval` does not print).
    Mc,
    /// The exact stage only (its sensitivity model).
    Exact,
}

/// One sweepable point parameter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParamDef {
    /// Name in specs and column name in `points.parquet` (carries the unit).
    pub name: &'static str,
    /// Value type.
    pub kind: Kind,
    /// Value when neither fixed nor swept.
    pub default: DefaultValue,
    /// Allowed values.
    pub allowed: Allowed,
    /// Unit ("" for dimensionless or names).
    pub unit: &'static str,
    /// Which stage reads it.
    pub stage: Stage,
    /// Meaning (used in docs/schema.md).
    pub doc: &'static str,
}

const fn float(lo: f64, hi: f64, open_lo: bool, open_hi: bool) -> Allowed {
    Allowed::Float {
        lo,
        hi,
        open_lo,
        open_hi,
    }
}

/// Index of each parameter in [`PARAMS`] (and in a point's value vector).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(usize)]
#[allow(
    missing_docs,
    reason = "each variant is its registry entry, documented there"
)]
pub enum P {
    Bandwidth,
    Bandpass,
    NSubbands,
    FwhmDeg,
    BeamFrequencyScaling,
    Nu0Ghz,
    TCmbK,
    PhaseLaw,
    KernelModel,
    NHorns,
    HornSpacingLambda,
    PhaseRangeTurns,
    PhaseScheme,
    NPhases,
    Reconstruction,
    Solver,
    NSamplesFactor,
    NFreq,
    NMaps,
    NetUkSqrtS,
    SampleTimeS,
    UvStep,
    AutoTerms,
    BolometerXMm,
    BolometerYMm,
    FocalLengthMm,
    NetBi20UkSqrtS,
    ObservingTimeS,
    NetHiUkSqrtS,
    ImagerFwhmDeg,
    ExactBins,
}

/// Every point parameter, in the canonical order: the order of the columns of
/// `points.parquet` and of the grid's dimensions (earlier varies slower).
pub static PARAMS: &[ParamDef] = &[
    ParamDef {
        name: "bandwidth",
        kind: Kind::Float,
        default: DefaultValue::F(0.2),
        allowed: float(0.0, 2.0, true, true),
        unit: "",
        stage: Stage::Analytic,
        doc: "paper bandwidth b = Δν/ν0 with Δν = ∫J dν / J(ν0)",
    },
    ParamDef {
        name: "bandpass",
        kind: Kind::Str,
        default: DefaultValue::S(BandShape::Gaussian.name()),
        allowed: Allowed::Choice(BandShape::NAMES),
        unit: "",
        stage: Stage::Analytic,
        doc: "band shape",
    },
    ParamDef {
        name: "n_subbands",
        kind: Kind::Int,
        default: DefaultValue::I(1),
        allowed: Allowed::Int { lo: 1, hi: 64 },
        unit: "",
        stage: Stage::Analytic,
        doc: "number of virtual sub-bands n (K_sp^SB, and n_vsb of the MC)",
    },
    ParamDef {
        name: "fwhm_deg",
        kind: Kind::Float,
        default: DefaultValue::F(15.0),
        allowed: float(0.0, 180.0, true, true),
        unit: "deg",
        stage: Stage::Analytic,
        doc: "FWHM of the primary beam's power pattern at ν0",
    },
    ParamDef {
        name: "beam_frequency_scaling",
        kind: Kind::Bool,
        default: DefaultValue::B(false),
        allowed: Allowed::Bool,
        unit: "",
        stage: Stage::Analytic,
        doc: "beam solid angle scales as (ν0/ν)² when true",
    },
    ParamDef {
        name: "nu0_ghz",
        kind: Kind::Float,
        default: DefaultValue::F(90.0),
        allowed: float(0.0, 10000.0, true, false),
        unit: "GHz",
        stage: Stage::Analytic,
        doc: "central frequency ν0",
    },
    ParamDef {
        name: "t_cmb_k",
        kind: Kind::Float,
        default: DefaultValue::F(2.725),
        allowed: float(0.0, 1000.0, true, false),
        unit: "K",
        stage: Stage::Analytic,
        doc: "black-body temperature of the refined kernel's Planck weighting",
    },
    ParamDef {
        name: "phase_law",
        kind: Kind::Str,
        default: DefaultValue::S(ShifterLaw::Constant.name()),
        allowed: Allowed::Choice(ShifterLaw::NAMES),
        unit: "",
        stage: Stage::Mc,
        doc: "phase-shifter law ΔΦ(ν): constant (achromatic) or linear (delay line)",
    },
    ParamDef {
        name: "kernel_model",
        kind: Kind::Str,
        default: DefaultValue::S(KernelKind::Approximate.name()),
        allowed: Allowed::Choice(KernelKind::NAMES),
        unit: "",
        stage: Stage::Analytic,
        doc: "kernel of the derived ℓ quantities: approximate β̃ or refined β̃^T (§1.5)",
    },
    ParamDef {
        name: "n_horns",
        kind: Kind::Int,
        default: DefaultValue::I(16),
        allowed: Allowed::Square { lo: 4, hi: 1024 },
        unit: "",
        stage: Stage::Mc,
        doc: "number of horns N_h of the square array",
    },
    ParamDef {
        name: "horn_spacing_lambda",
        kind: Kind::Float,
        default: DefaultValue::F(8.0),
        allowed: float(0.0, 1000.0, true, false),
        unit: "λ0",
        stage: Stage::Mc,
        doc: "horn spacing d in wavelengths at ν0",
    },
    ParamDef {
        name: "phase_range_turns",
        kind: Kind::Float,
        default: DefaultValue::F(1.0),
        allowed: float(0.0, 1000.0, true, false),
        unit: "turns",
        stage: Stage::Mc,
        doc: "range of the phase shifters' phases, in turns of 2π",
    },
    ParamDef {
        name: "phase_scheme",
        kind: Kind::Str,
        default: DefaultValue::S(PhaseScheme::Coherent.name()),
        allowed: Allowed::Choice(PhaseScheme::NAMES),
        unit: "",
        stage: Stage::Mc,
        doc: "phase sequences: idealized coherent classes, physical affine, or random",
    },
    ParamDef {
        name: "n_phases",
        kind: Kind::Int,
        default: DefaultValue::I(15),
        allowed: Allowed::Int { lo: 2, hi: 4096 },
        unit: "",
        stage: Stage::Mc,
        doc: "number of discrete phase values N_φ",
    },
    ParamDef {
        name: "reconstruction",
        kind: Kind::Str,
        default: DefaultValue::S(ReconstructionChoice::Auto.name()),
        allowed: Allowed::Choice(ReconstructionChoice::NAMES),
        unit: "",
        stage: Stage::Mc,
        doc: "design matrix; auto = monochromatic for one sub-band or the constant law, extended otherwise",
    },
    ParamDef {
        name: "solver",
        kind: Kind::Str,
        default: DefaultValue::S(SolverChoice::Auto.name()),
        allowed: Allowed::Choice(SolverChoice::NAMES),
        unit: "",
        stage: Stage::Mc,
        doc: "least-squares solver of the Monte-Carlo; auto = dense QR up to 5000 unknowns, the structured iterative one above (same results to 1e-11; the exact stage takes its pseudo-inverse rows from it: by QR, or by conjugate gradients to 1e-9; not part of the point's seed)",
    },
    ParamDef {
        name: "n_samples_factor",
        kind: Kind::Float,
        default: DefaultValue::F(4.0),
        allowed: float(1.0, 1000.0, false, false),
        unit: "",
        stage: Stage::Mc,
        doc: "number of bolometer samples N_d as a multiple of the number of unknowns",
    },
    ParamDef {
        name: "n_freq",
        kind: Kind::Int,
        default: DefaultValue::I(32),
        allowed: Allowed::Int { lo: 4, hi: 4096 },
        unit: "",
        stage: Stage::Mc,
        doc: "frequency nodes of the MC band integral",
    },
    ParamDef {
        name: "n_maps",
        kind: Kind::Int,
        default: DefaultValue::I(100),
        allowed: Allowed::Int {
            lo: 1,
            hi: 1_000_000,
        },
        unit: "",
        stage: Stage::Mc,
        doc: "number of CMB sky realizations",
    },
    ParamDef {
        name: "net_uk_sqrt_s",
        kind: Kind::Float,
        default: DefaultValue::F(0.0),
        allowed: float(0.0, 1e9, false, false),
        unit: "μK√s",
        stage: Stage::Mc,
        doc: "photon-noise NET per bolometer sample; 0 = noise-free",
    },
    ParamDef {
        name: "sample_time_s",
        kind: Kind::Float,
        default: DefaultValue::F(1.0),
        allowed: float(0.0, 1e9, true, false),
        unit: "s",
        stage: Stage::Mc,
        doc: "integration time per bolometer sample (with net_uk_sqrt_s)",
    },
    ParamDef {
        name: "uv_step",
        kind: Kind::Float,
        default: DefaultValue::F(0.25),
        allowed: float(0.0, 0.5, true, false),
        unit: "1/√Ω",
        stage: Stage::Mc,
        doc: "step of the MC sky's uv grid in units of 1/√Ω",
    },
    ParamDef {
        name: "auto_terms",
        kind: Kind::Bool,
        default: DefaultValue::B(false),
        allowed: Allowed::Bool,
        unit: "",
        stage: Stage::Mc,
        doc: "model the offset and same-horn ∥⊥ terms as 3 extra unknowns",
    },
    ParamDef {
        name: "bolometer_x_mm",
        kind: Kind::Float,
        default: DefaultValue::F(0.0),
        allowed: float(-1000.0, 1000.0, false, false),
        unit: "mm",
        stage: Stage::Mc,
        doc: "focal-plane position of the simulated bolometer along the array's x axis; its direction x/F sets the geometrical phases 2π (ν/ν0) u·θ of the combiner (0: on the axis; the exact stage models the on-axis bolometer only; sets bolometer_power_ratio of ell.parquet; not part of the point's seed, so every bolometer sees the same skies)",
    },
    ParamDef {
        name: "bolometer_y_mm",
        kind: Kind::Float,
        default: DefaultValue::F(0.0),
        allowed: float(-1000.0, 1000.0, false, false),
        unit: "mm",
        stage: Stage::Mc,
        doc: "focal-plane position of the simulated bolometer along y (as bolometer_x_mm)",
    },
    ParamDef {
        name: "focal_length_mm",
        kind: Kind::Float,
        default: DefaultValue::F(300.0),
        allowed: float(0.0, 1e5, true, false),
        unit: "mm",
        stage: Stage::Mc,
        doc: "focal length F of the beam combiner (QUBIC: 300 mm; with bolometer_x_mm, bolometer_y_mm, not part of the point's seed)",
    },
    ParamDef {
        name: "net_bi_20_uk_sqrt_s",
        kind: Kind::Float,
        default: DefaultValue::F(300.0),
        allowed: float(0.0, 1e9, true, false),
        unit: "μK√s",
        stage: Stage::Exact,
        doc: "NET of a 20%-bandwidth bolometer (NET² ∝ 0.20/b is applied); noise of σ(r) and \
              ΔC_ℓ^BI",
    },
    ParamDef {
        name: "observing_time_s",
        kind: Kind::Float,
        default: DefaultValue::F(3.155_76e7),
        allowed: float(0.0, 1e11, true, false),
        unit: "s",
        stage: Stage::Exact,
        doc: "total integration time t of σ(r) and ΔC_ℓ^BI (default one year)",
    },
    ParamDef {
        name: "net_hi_uk_sqrt_s",
        kind: Kind::Float,
        default: DefaultValue::F(300.0),
        allowed: float(0.0, 1e9, true, false),
        unit: "μK√s",
        stage: Stage::Exact,
        doc: "NET of the heterodyne interferometer compared with (heterodyne_ratio)",
    },
    ParamDef {
        name: "imager_fwhm_deg",
        kind: Kind::Float,
        default: DefaultValue::F(0.5),
        allowed: float(0.0, 180.0, true, false),
        unit: "deg",
        stage: Stage::Exact,
        doc: "beam FWHM of the imager compared with (imager_ratio, via its window B_ℓ)",
    },
    ParamDef {
        name: "exact_bins",
        kind: Kind::Int,
        default: DefaultValue::I(0),
        allowed: Allowed::Int {
            lo: 0,
            hi: 1_000_000,
        },
        unit: "",
        stage: Stage::Exact,
        doc: "ℓ bins the exact stage evaluates, each with all its baseline classes: 0 = \
              all; n = n bins evenly spaced in the instrument's ℓ-ordered list, the first \
              and the last included, so that its cost, which grows with the classes \
              evaluated, fits arrays too large for all (QUBIC's 400 horns: 179 bins, 760 \
              classes); each stands for the bins around it (a trapezoid rule) in the \
              scalars, which are then estimates of the array's (not part of the point's \
              seed)",
    },
];

impl P {
    /// Every parameter, in registry order (`P::ALL[i]` is the entry `PARAMS[i]`).
    pub const ALL: [Self; 31] = [
        Self::Bandwidth,
        Self::Bandpass,
        Self::NSubbands,
        Self::FwhmDeg,
        Self::BeamFrequencyScaling,
        Self::Nu0Ghz,
        Self::TCmbK,
        Self::PhaseLaw,
        Self::KernelModel,
        Self::NHorns,
        Self::HornSpacingLambda,
        Self::PhaseRangeTurns,
        Self::PhaseScheme,
        Self::NPhases,
        Self::Reconstruction,
        Self::Solver,
        Self::NSamplesFactor,
        Self::NFreq,
        Self::NMaps,
        Self::NetUkSqrtS,
        Self::SampleTimeS,
        Self::UvStep,
        Self::AutoTerms,
        Self::BolometerXMm,
        Self::BolometerYMm,
        Self::FocalLengthMm,
        Self::NetBi20UkSqrtS,
        Self::ObservingTimeS,
        Self::NetHiUkSqrtS,
        Self::ImagerFwhmDeg,
        Self::ExactBins,
    ];

    /// The parameter's registry entry.
    pub fn def(self) -> &'static ParamDef {
        &PARAMS[self as usize]
    }

    /// The parameter's name (its column in `points.parquet`).
    pub fn name(self) -> &'static str {
        self.def().name
    }
}

/// The registry entry of a parameter name.
pub fn param_index(name: &str) -> Option<usize> {
    PARAMS.iter().position(|p| p.name == name)
}

/// The parameter names, for error messages.
pub fn param_names() -> Vec<&'static str> {
    PARAMS.iter().map(|p| p.name).collect()
}

/// The values of every registry parameter, indexed by [`P`]: one design point, or the
/// configuration of `bbi eval`/`bbi mc` (the registry defaults with the flags applied).
#[derive(Debug, Clone, PartialEq)]
pub struct ParamSet(Vec<Value>);

impl ParamSet {
    /// Every parameter at its registry default.
    pub fn defaults() -> Self {
        Self(PARAMS.iter().map(|p| p.default.value()).collect())
    }

    /// Values in registry order; they must be of the registry's kinds.
    ///
    /// # Panics
    /// When the count or a kind does not match the registry (a programming error: specs
    /// and flags are checked before they become values).
    pub fn from_values(values: Vec<Value>) -> Self {
        assert_eq!(
            values.len(),
            PARAMS.len(),
            "one value per registry parameter"
        );
        for (def, v) in PARAMS.iter().zip(&values) {
            assert!(
                def.kind.holds(v),
                "{} = {v} is not a {:?}",
                def.name,
                def.kind
            );
        }
        Self(values)
    }

    /// The values, in registry order.
    pub fn values(&self) -> &[Value] {
        &self.0
    }

    /// One value.
    pub fn get(&self, p: P) -> &Value {
        &self.0[p as usize]
    }

    /// Sets one value after checking it against the registry's kind and allowed range.
    pub fn set(&mut self, p: P, value: Value) -> Result<(), String> {
        let def = &PARAMS[p as usize];
        let value = def.kind.coerce(value);
        if !def.kind.holds(&value) || !def.allowed.contains(&value) {
            return Err(format!(
                "invalid {} = {value}: allowed {} ({})",
                def.name, def.allowed, def.doc
            ));
        }
        self.0[p as usize] = value;
        Ok(())
    }

    /// A float parameter.
    pub fn f(&self, p: P) -> f64 {
        self.get(p).as_f64().unwrap_or_else(|| kind_bug(p))
    }

    /// An integer parameter.
    pub fn i(&self, p: P) -> i64 {
        self.get(p).as_i64().unwrap_or_else(|| kind_bug(p))
    }

    /// A count parameter (a non-negative integer).
    pub fn count(&self, p: P) -> usize {
        usize::try_from(self.i(p)).unwrap_or_else(|_| kind_bug(p))
    }

    /// A boolean parameter.
    pub fn flag(&self, p: P) -> bool {
        self.get(p).as_bool().unwrap_or_else(|| kind_bug(p))
    }

    /// A named parameter as its text.
    pub fn text(&self, p: P) -> &str {
        self.get(p).as_str().unwrap_or_else(|| kind_bug(p))
    }

    /// A named parameter as its enum.
    pub fn choice<C: Choice>(&self, p: P) -> C {
        self.get(p)
            .as_str()
            .and_then(C::from_name)
            .unwrap_or_else(|| kind_bug(p))
    }
}

fn kind_bug(p: P) -> ! {
    let def = &PARAMS[p as usize];
    panic!(
        "parameter {} does not hold a valid {:?}",
        def.name, def.kind
    )
}

impl Kind {
    /// Whether `v` is of this kind (an integer is a float).
    pub fn holds(self, v: &Value) -> bool {
        matches!(
            (self, v),
            (Self::Float, Value::Float(_) | Value::Int(_))
                | (Self::Int, Value::Int(_))
                | (Self::Str, Value::Str(_))
                | (Self::Bool, Value::Bool(_))
        )
    }

    /// `v` converted to this kind where that loses nothing (an integer for a float).
    pub fn coerce(self, v: Value) -> Value {
        match (self, v) {
            (Self::Float, Value::Int(i)) => Value::Float(i as f64),
            (_, v) => v,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn index_enum_matches_registry() {
        assert_eq!(PARAMS[P::Bandwidth as usize].name, "bandwidth");
        assert_eq!(PARAMS[P::KernelModel as usize].name, "kernel_model");
        assert_eq!(PARAMS[P::NHorns as usize].name, "n_horns");
        assert_eq!(PARAMS[P::SampleTimeS as usize].name, "sample_time_s");
        assert_eq!(PARAMS[P::AutoTerms as usize].name, "auto_terms");
        assert_eq!(PARAMS[P::ImagerFwhmDeg as usize].name, "imager_fwhm_deg");
        assert_eq!(PARAMS[P::ExactBins as usize].name, "exact_bins");
        assert_eq!(PARAMS.len(), P::ExactBins as usize + 1);
        for (i, p) in P::ALL.iter().enumerate() {
            assert_eq!(*p as usize, i);
        }
    }

    #[test]
    fn defaults_are_allowed() {
        for p in PARAMS {
            assert!(p.allowed.contains(&p.default.value()), "{}", p.name);
        }
    }

    #[test]
    fn ranges() {
        let b = PARAMS[P::Bandwidth as usize].allowed;
        assert!(!b.contains(&Value::Float(0.0)));
        assert!(b.contains(&Value::Float(1.999)));
        assert!(!b.contains(&Value::Float(2.0)));
        assert_eq!(b.to_string(), "(0, 2)");
        let h = PARAMS[P::NHorns as usize].allowed;
        assert!(h.contains(&Value::Int(16)));
        assert!(!h.contains(&Value::Int(15)));
        assert!(Value::Float(0.30000000000000004).matches(&Value::Float(0.3)));
        assert!(Value::Int(90).matches(&Value::Float(90.0)));
        assert!(!Value::Float(0.3).matches(&Value::Float(0.31)));
        assert_eq!(Value::Float(1e308).to_string(), "1e308");
        assert_eq!(Value::Float(-2.5e-9).to_string(), "-2.5e-9");
        assert_eq!(Value::Float(0.25).to_string(), "0.25");
        assert_eq!(Value::Float(90.0).to_string(), "90");
    }
}
