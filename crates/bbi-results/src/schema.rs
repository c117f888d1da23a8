//! Names, types and meaning of the result tables' columns (documented in
//! `docs/schema.md`; a test checks that the two agree). The store turns [`Table::columns`]
//! into Arrow schemas; the report reads the tables by these names.

use crate::exact_schema::{EXACT_BIN_COLUMNS, EXACT_SCALARS};
use crate::params::{Kind, PARAMS};

/// Version of the table layout, stored as `bbi.schema_version`. Bump it when a column
/// is renamed, removed or changes meaning.
pub const SCHEMA_VERSION: &str = "2";

/// File-level key–value metadata keys.
pub mod meta {
    /// Layout version ([`super::SCHEMA_VERSION`]).
    pub const SCHEMA_VERSION: &str = "bbi.schema_version";
    /// Version of the bbi binary that wrote the file.
    pub const VERSION: &str = "bbi.version";
    /// Git commit the bbi binary was built from (see docs/schema.md), when known.
    pub const GIT_SHA: &str = "bbi.git_sha";
    /// SHA-256 of the normalized spec.
    pub const SPEC_HASH: &str = "bbi.spec_hash";
    /// The normalized spec as JSON.
    pub const SPEC: &str = "bbi.spec";
    /// Which table this file is (`points`, `ell`, `kernels`, `mc_spectra`).
    pub const TABLE: &str = "bbi.table";
}

/// Column names shared by the tables.
pub mod col {
    /// Grid index of the point (all tables).
    pub const POINT_ID: &str = "point_id";
    /// Seed of the point's random draws.
    pub const SEED: &str = "seed";
    /// Whether the MC stage ran on the point.
    pub const MC_RUN: &str = "mc_run";
    /// Whether the exact stage was scheduled for the point.
    pub const EXACT_RUN: &str = "exact_run";
    /// MC: rms(V̂_Q, V̂_U)/rms(V_I) on an unpolarized sky.
    pub const LEAKAGE: &str = "leakage";
    /// MC: condition number of the design matrix.
    pub const CONDITION_NUMBER: &str = "condition_number";
    /// MC: number of unknowns.
    pub const N_UNKNOWNS: &str = "n_unknowns";
    /// MC: number of bolometer samples N_d.
    pub const N_SAMPLES: &str = "n_samples";
    /// MC: mean |relative error| of TT bins.
    pub const REL_ERR_TT: &str = "rel_err_tt";
    /// MC: mean |relative error| of EE bins.
    pub const REL_ERR_EE: &str = "rel_err_ee";
    /// MC: mean |relative error| of BB bins.
    pub const REL_ERR_BB: &str = "rel_err_bb";
    /// Expected relative scatter (points: 1/√N_maps; mc_spectra: per bin).
    pub const REL_ERR_EXPECTED: &str = "rel_err_expected";
    /// MC: relative error of the intensity visibilities.
    pub const VIS_REL_ERR_I: &str = "vis_rel_err_i";
    /// MC: relative error of the polarization visibilities.
    pub const VIS_REL_ERR_POL: &str = "vis_rel_err_pol";
    /// MC: polarization power bias (1 = unbiased).
    pub const POL_POWER_BIAS: &str = "pol_power_bias";
    /// MC: noise rms of one reconstructed visibility, μK·sr.
    pub const SIGMA_VIS_UK_SR: &str = "sigma_vis_uk_sr";
    /// `ok` or `failed`.
    pub const STATUS: &str = "status";
    /// Error text of a failed point (null when ok).
    pub const ERROR: &str = "error";
    /// Wall time of the point in s (the only column that varies between runs).
    pub const ELAPSED_S: &str = "elapsed_s";
    /// Multipole ℓ.
    pub const ELL: &str = "ell";
    /// κ1 = Ω/Ω_s.
    pub const KAPPA1: &str = "kappa1";
    /// Effective beam Ω_s in sr.
    pub const OMEGA_S_SR: &str = "omega_s_sr";
    /// Smearing penalty K_sp.
    pub const K_SP: &str = "k_sp";
    /// Sub-band penalty K_sp^SB.
    pub const K_SP_SUBBAND: &str = "k_sp_subband";
    /// K_sp^SB / K_sp.
    pub const SUBBAND_INEFFICIENCY: &str = "subband_inefficiency";
    /// Centroid shift of the refined window in ℓ.
    pub const ELL_CENTROID_SHIFT: &str = "ell_centroid_shift";
    /// Bandwidth b* minimizing (0.20/b)·K_sp at the row's ℓ (approximate kernel).
    pub const OPTIMAL_BANDWIDTH: &str = "optimal_bandwidth";
    /// Power the point's bolometer keeps at the row's ℓ over the on-axis bolometer's.
    pub const BOLOMETER_POWER_RATIO: &str = "bolometer_power_ratio";
    /// Multipole beyond which the point's n sub-bands cost less than the full band.
    pub const ELL_SUBBAND_BREAKEVEN: &str = "ell_subband_breakeven";
    /// Reference multipole of a kernel profile.
    pub const ELL0: &str = "ell0";
    /// Position along u0, |w|/|u0|.
    pub const W_OVER_U0: &str = "w_over_u0";
    /// `monochromatic`, `approximate` or `refined`.
    pub const KERNEL: &str = "kernel";
    /// Kernel value normalized to the monochromatic peak.
    pub const VALUE: &str = "value";
    /// Design matrix of an MC spectrum.
    pub const RECONSTRUCTION: &str = "reconstruction";
    /// `TT`, `EE` or `BB`.
    pub const SPECTRUM: &str = "spectrum";
    /// Input C_ℓ, μK².
    pub const CL_IN: &str = "cl_in";
    /// Reconstructed C_ℓ, μK².
    pub const CL_REC: &str = "cl_rec";
    /// cl_rec / cl_in − 1.
    pub const REL_ERR: &str = "rel_err";
    /// Baseline classes in the ℓ bin.
    pub const N_CLASSES: &str = "n_classes";
}

/// `status` of a point that completed every stage.
pub const STATUS_OK: &str = "ok";
/// `status` of a point with an error in some stage.
pub const STATUS_FAILED: &str = "failed";

/// Value type of a column (the Arrow/Parquet logical type).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ColumnType {
    /// Unsigned 64-bit integer.
    UInt64,
    /// Signed 64-bit integer.
    Int64,
    /// 64-bit float.
    Float64,
    /// UTF-8 text.
    Utf8,
    /// Boolean.
    Boolean,
}

impl ColumnType {
    /// The column type of a parameter kind.
    pub fn of(kind: Kind) -> Self {
        match kind {
            Kind::Float => Self::Float64,
            Kind::Int => Self::Int64,
            Kind::Str => Self::Utf8,
            Kind::Bool => Self::Boolean,
        }
    }
}

/// One column of a table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Column {
    /// Column name (carries the unit where there is one).
    pub name: &'static str,
    /// Value type.
    pub ty: ColumnType,
    /// Whether nulls occur.
    pub nullable: bool,
}

impl Column {
    const fn required(name: &'static str, ty: ColumnType) -> Self {
        Self {
            name,
            ty,
            nullable: false,
        }
    }
}

/// The Monte-Carlo scalars of one point: the nullable MC columns of `points.parquet`
/// (null where the MC did not run or failed), the fields of `bbi mc`'s output and of the
/// simulation's summary, in this order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[allow(
    missing_docs,
    reason = "each variant is documented by its column's doc"
)]
pub enum McScalar {
    Leakage,
    ConditionNumber,
    NUnknowns,
    NSamples,
    RelErrTt,
    RelErrEe,
    RelErrBb,
    RelErrExpected,
    VisRelErrI,
    VisRelErrPol,
    PolPowerBias,
    SigmaVisUkSr,
}

impl McScalar {
    /// Every MC scalar, in column order.
    pub const ALL: [Self; 12] = [
        Self::Leakage,
        Self::ConditionNumber,
        Self::NUnknowns,
        Self::NSamples,
        Self::RelErrTt,
        Self::RelErrEe,
        Self::RelErrBb,
        Self::RelErrExpected,
        Self::VisRelErrI,
        Self::VisRelErrPol,
        Self::PolPowerBias,
        Self::SigmaVisUkSr,
    ];

    /// Column (and output field) name.
    pub fn name(self) -> &'static str {
        match self {
            Self::Leakage => col::LEAKAGE,
            Self::ConditionNumber => col::CONDITION_NUMBER,
            Self::NUnknowns => col::N_UNKNOWNS,
            Self::NSamples => col::N_SAMPLES,
            Self::RelErrTt => col::REL_ERR_TT,
            Self::RelErrEe => col::REL_ERR_EE,
            Self::RelErrBb => col::REL_ERR_BB,
            Self::RelErrExpected => col::REL_ERR_EXPECTED,
            Self::VisRelErrI => col::VIS_REL_ERR_I,
            Self::VisRelErrPol => col::VIS_REL_ERR_POL,
            Self::PolPowerBias => col::POL_POWER_BIAS,
            Self::SigmaVisUkSr => col::SIGMA_VIS_UK_SR,
        }
    }

    /// Meaning and unit, for `bbi mc --help` and the schema documentation.
    pub fn doc(self) -> &'static str {
        match self {
            Self::Leakage => {
                "I → polarization leakage on the unpolarized version of each sky (Q = U = V = \
                 0): rms over maps and classes of √(|V̂_Q|² + |V̂_U|²) over rms |V_I|, \
                 band-integrated (0 for an exact reconstruction; the rms over the set \
                 {V̂_Q, V̂_U} is leakage/√2)"
            }
            Self::ConditionNumber => "ratio of the extreme singular values of the design matrix",
            Self::NUnknowns => {
                "columns of the design matrix: 8 N_≠ (monochromatic), (2 n_vsb + 6) N_≠ \
                 (extended), 8 n_vsb N_≠ (full), +3 with auto terms"
            }
            Self::NSamples => "bolometer samples N_d",
            Self::RelErrTt => "mean |Ĉ_ℓ/C_ℓ − 1| of TT over the ℓ bins",
            Self::RelErrEe => "mean |Ĉ_ℓ/C_ℓ − 1| of EE over the ℓ bins",
            Self::RelErrBb => "mean |Ĉ_ℓ/C_ℓ − 1| of BB over the ℓ bins (0 with no input BB)",
            Self::RelErrExpected => {
                "1/√N_maps, the sample-variance scale of one class's estimate (bins average \
                 several classes, so rel_err_* sit below it when unbiased)"
            }
            Self::VisRelErrI => "rms(V̂_I − V_I)/rms(V_I) on the CMB skies, noise-free part",
            Self::VisRelErrPol => "the same for (V_Q, V_U)",
            Self::PolPowerBias => {
                "Σ|V̂_Q|² + |V̂_U|² / Σ|V_Q|² + |V_U|² on the CMB skies (1 = unbiased)"
            }
            Self::SigmaVisUkSr => {
                "noise rms of one reconstructed visibility component (mean over the ReV_I \
                 unknowns), in μK·sr; 0 when noise-free"
            }
        }
    }

    /// Whether the value is a count (Int64) rather than a measurement (Float64).
    pub fn is_count(self) -> bool {
        matches!(self, Self::NUnknowns | Self::NSamples)
    }

    /// Column type.
    pub fn column_type(self) -> ColumnType {
        if self.is_count() {
            ColumnType::Int64
        } else {
            ColumnType::Float64
        }
    }
}

/// One results table.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Table {
    /// One row per point.
    Points,
    /// One row per (point, ℓ).
    Ell,
    /// Kernel profiles.
    Kernels,
    /// Binned MC spectra.
    McSpectra,
    /// Exact band powers per ℓ bin.
    ExactSpectra,
}

/// The ℓ-table columns after `point_id` that `bbi eval` prints too: the analytic
/// quantities of one (point, ℓ) (all but `optimal_bandwidth` never null). The table then
/// has `bolometer_power_ratio`, which depends on the bolometer's position.
pub const ELL_RECORD_COLUMNS: [&str; 8] = [
    col::ELL,
    col::KAPPA1,
    col::OMEGA_S_SR,
    col::K_SP,
    col::K_SP_SUBBAND,
    col::SUBBAND_INEFFICIENCY,
    col::ELL_CENTROID_SHIFT,
    col::OPTIMAL_BANDWIDTH,
];

impl Table {
    /// Every table, in file order.
    pub const ALL: [Self; 5] = [
        Self::Points,
        Self::Ell,
        Self::Kernels,
        Self::McSpectra,
        Self::ExactSpectra,
    ];

    /// Table name (`points`, ...).
    pub fn name(self) -> &'static str {
        match self {
            Self::Points => "points",
            Self::Ell => "ell",
            Self::Kernels => "kernels",
            Self::McSpectra => "mc_spectra",
            Self::ExactSpectra => "exact_spectra",
        }
    }

    /// File name in a results folder (`points.parquet`, ...).
    pub fn file_name(self) -> String {
        format!("{}.parquet", self.name())
    }

    /// The table's columns, `point_id` first.
    pub fn columns(self) -> Vec<Column> {
        use ColumnType::{Float64, Int64, Utf8};
        let f = Column::required;
        let mut all = vec![f(col::POINT_ID, ColumnType::UInt64)];
        match self {
            Self::Points => all.extend(points_columns()),
            Self::Ell => {
                all.extend(ELL_RECORD_COLUMNS.iter().map(|n| Column {
                    nullable: *n == col::OPTIMAL_BANDWIDTH,
                    ..f(n, Float64)
                }));
                all.push(f(col::BOLOMETER_POWER_RATIO, Float64));
            }
            Self::Kernels => all.extend([
                f(col::ELL0, Float64),
                f(col::W_OVER_U0, Float64),
                f(col::KERNEL, Utf8),
                f(col::VALUE, Float64),
            ]),
            Self::McSpectra => all.extend([
                f(col::RECONSTRUCTION, Utf8),
                f(col::SPECTRUM, Utf8),
                f(col::ELL, Float64),
                f(col::CL_IN, Float64),
                f(col::CL_REC, Float64),
                f(col::REL_ERR, Float64),
                f(col::REL_ERR_EXPECTED, Float64),
                f(col::N_CLASSES, Int64),
            ]),
            Self::ExactSpectra => all.extend(
                EXACT_BIN_COLUMNS
                    .iter()
                    .map(|q| f(q.name, if q.count { Int64 } else { Float64 })),
            ),
        }
        all
    }
}

fn points_columns() -> Vec<Column> {
    let f = Column::required;
    let mut v: Vec<Column> = PARAMS
        .iter()
        .map(|p| f(p.name, ColumnType::of(p.kind)))
        .collect();
    v.push(f(col::SEED, ColumnType::UInt64));
    v.push(Column {
        nullable: true,
        ..f(col::ELL_SUBBAND_BREAKEVEN, ColumnType::Float64)
    });
    v.push(f(col::MC_RUN, ColumnType::Boolean));
    v.extend(McScalar::ALL.iter().map(|m| Column {
        name: m.name(),
        ty: m.column_type(),
        nullable: true,
    }));
    v.push(f(col::EXACT_RUN, ColumnType::Boolean));
    v.extend(EXACT_SCALARS.iter().map(|q| Column {
        name: q.column,
        ty: if q.count {
            ColumnType::Int64
        } else {
            ColumnType::Float64
        },
        nullable: true,
    }));
    v.push(f(col::STATUS, ColumnType::Utf8));
    v.push(Column {
        nullable: true,
        ..f(col::ERROR, ColumnType::Utf8)
    });
    v.push(f(col::ELAPSED_S, ColumnType::Float64));
    v
}
