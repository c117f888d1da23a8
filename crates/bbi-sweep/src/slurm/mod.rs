//! Planning a sweep as a Slurm job array: the two sbatch scripts (pure functions of a
//! [`Plan`]), the checks of the values they hold, and what a re-submission must know
//! (complete shards, the earlier submissions' jobs). The `bbi slurm` command runs
//! `sbatch`, `squeue` and `scancel`; nothing here starts a process.

mod checks;
mod jobs;
mod plan;

pub use checks::{checked_directive_path, checked_mem, checked_partition, checked_time};
pub use jobs::{
    Previous, QueuedJob, Submission, SubmissionLog, classify, complete_shards, parse_squeue,
};
pub use plan::{Plan, Resources, array_script, array_spec, merge_script, submit_commands};
