//! Names and Arrow schemas of the result tables (documented in `docs/schema.md`; a
//! test checks that the two agree). bbi-report reads the tables with these names.

use std::sync::Arc;

use arrow_schema::{DataType, Field, Schema, SchemaRef};

use crate::params::{Kind, PARAMS};

/// Version of the table layout, stored as `bbi.schema_version`. Bump it when a column
/// is renamed, removed or changes meaning.
pub const SCHEMA_VERSION: &str = "1";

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

/// The MC scalar columns of `points.parquet`, in order (nullable: null where the MC
/// did not run or failed). `n_unknowns` and `n_samples` are Int64, the rest Float64.
pub const MC_COLUMNS: [&str; 12] = [
    col::LEAKAGE,
    col::CONDITION_NUMBER,
    col::N_UNKNOWNS,
    col::N_SAMPLES,
    col::REL_ERR_TT,
    col::REL_ERR_EE,
    col::REL_ERR_BB,
    col::REL_ERR_EXPECTED,
    col::VIS_REL_ERR_I,
    col::VIS_REL_ERR_POL,
    col::POL_POWER_BIAS,
    col::SIGMA_VIS_UK_SR,
];

/// Arrow type of an MC scalar column.
pub fn mc_column_type(name: &str) -> DataType {
    if name == col::N_UNKNOWNS || name == col::N_SAMPLES {
        DataType::Int64
    } else {
        DataType::Float64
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
}

impl Table {
    /// Every table, in file order.
    pub const ALL: [Self; 4] = [Self::Points, Self::Ell, Self::Kernels, Self::McSpectra];

    /// Table name (`points`, ...).
    pub fn name(self) -> &'static str {
        match self {
            Self::Points => "points",
            Self::Ell => "ell",
            Self::Kernels => "kernels",
            Self::McSpectra => "mc_spectra",
        }
    }

    /// File name in a results folder (`points.parquet`, ...).
    pub fn file_name(self) -> String {
        format!("{}.parquet", self.name())
    }

    /// Arrow schema of the table.
    pub fn schema(self) -> SchemaRef {
        let f = |name: &str, t: DataType| Field::new(name, t, false);
        let fields = match self {
            Self::Points => points_fields(),
            Self::Ell => [
                col::ELL,
                col::KAPPA1,
                col::OMEGA_S_SR,
                col::K_SP,
                col::K_SP_SUBBAND,
                col::SUBBAND_INEFFICIENCY,
                col::ELL_CENTROID_SHIFT,
            ]
            .iter()
            .map(|n| f(n, DataType::Float64))
            .collect(),
            Self::Kernels => vec![
                f(col::ELL0, DataType::Float64),
                f(col::W_OVER_U0, DataType::Float64),
                f(col::KERNEL, DataType::Utf8),
                f(col::VALUE, DataType::Float64),
            ],
            Self::McSpectra => vec![
                f(col::RECONSTRUCTION, DataType::Utf8),
                f(col::SPECTRUM, DataType::Utf8),
                f(col::ELL, DataType::Float64),
                f(col::CL_IN, DataType::Float64),
                f(col::CL_REC, DataType::Float64),
                f(col::REL_ERR, DataType::Float64),
                f(col::REL_ERR_EXPECTED, DataType::Float64),
                f(col::N_CLASSES, DataType::Int64),
            ],
        };
        let mut all = vec![f(col::POINT_ID, DataType::UInt64)];
        all.extend(fields);
        Arc::new(Schema::new(all))
    }
}

/// Arrow type of a parameter column.
pub fn param_type(kind: Kind) -> DataType {
    match kind {
        Kind::Float => DataType::Float64,
        Kind::Int => DataType::Int64,
        Kind::Str => DataType::Utf8,
        Kind::Bool => DataType::Boolean,
    }
}

fn points_fields() -> Vec<Field> {
    let mut v: Vec<Field> = PARAMS
        .iter()
        .map(|p| Field::new(p.name, param_type(p.kind), false))
        .collect();
    v.push(Field::new(col::SEED, DataType::UInt64, false));
    v.push(Field::new(col::MC_RUN, DataType::Boolean, false));
    v.extend(
        MC_COLUMNS
            .iter()
            .map(|n| Field::new(*n, mc_column_type(n), true)),
    );
    v.push(Field::new(col::STATUS, DataType::Utf8, false));
    v.push(Field::new(col::ERROR, DataType::Utf8, true));
    v.push(Field::new(col::ELAPSED_S, DataType::Float64, false));
    v
}
