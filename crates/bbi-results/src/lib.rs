//! The contracts of bbi's results, shared by the sweep runner, the store, the Slurm
//! planner, the report and the binary: the parameter registry (names, typed values,
//! defaults, limits, units), the table schemas, the normalized spec model and its JSON,
//! the manifest and run records, and the layout of a results folder.
//!
//! A leaf crate: no physics, no Arrow, no Parquet, so every layer can read the contracts
//! without building the others.

mod choices;
mod error;
mod exact_schema;
mod layout;
mod lock;
mod params;
mod records;
pub mod schema;
mod spec;

pub use choices::{
    BandShape, Choice, KernelKind, PhaseScheme, ReconstructionChoice, ShifterLaw, SolverChoice,
};
pub use error::{ResultsError, is_user_path_error};
pub use exact_schema::{EXACT_BIN_COLUMNS, EXACT_SCALARS, Quantity};
pub use layout::{ResultsDir, Shard, folder_name};
pub use lock::{FolderLock, LOCK_FILE};
pub use params::{
    Allowed, DefaultValue, Kind, Number, P, PARAMS, ParamDef, ParamSet, Stage, Value, param_index,
    param_names,
};
pub use records::{
    MANIFEST, Manifest, Provenance, RunRecord, host_name, rfc3339_utc, shell_join, shell_quote,
};
pub use spec::{
    DEFAULT_KERNEL_POINTS, DEFAULT_ROW_GROUP_POINTS, Filter, KernelSpec, Location, MAX_POINTS,
    Spec, SpecError, SpecErrors, hex,
};
