//! What a re-submission must know: which shards are already complete, and whether the
//! jobs of the previous submission are finished (from `squeue`'s output, which the
//! command runs).

use std::collections::BTreeSet;
use std::fs;
use std::path::{Path, PathBuf};

use bbi_results::{Manifest, ResultsDir, Spec};
use serde::{Deserialize, Serialize};

use super::plan::Plan;
use crate::error::SweepError;

/// Shards whose folder holds every result table. The sweep writes each table under a
/// temporary name and renames it when the shard is done, so present tables are finished
/// ones. A folder holding another spec or another split (its `sweep.json`) is an error:
/// neither `bbi sweep --resume` nor `bbi merge` would accept it.
///
/// The conflict is a [`SweepError::Conflict`] about the results folder (`--out`).
pub fn complete_shards(plan: &Plan, spec: &Spec) -> Result<BTreeSet<u32>, SweepError> {
    let hash = spec.hash();
    let mut complete = BTreeSet::new();
    for i in 0..plan.shards {
        let dir = plan.shard_dir(i);
        let Some(manifest) = Manifest::read(&dir)? else {
            continue;
        };
        let expected = format!("{i}/{}", plan.shards);
        let problem = if manifest.spec_hash != hash {
            Some("a different version of the spec".to_owned())
        } else if manifest.shard.as_deref() != Some(expected.as_str()) {
            Some(format!(
                "shard {} of another split",
                manifest.shard.as_deref().unwrap_or("(all points)")
            ))
        } else {
            None
        };
        if let Some(problem) = problem {
            return Err(SweepError::Conflict(format!(
                "{} holds {problem}, not shard {expected} of this spec; choose another \
                 --out, or remove {} to start over",
                dir.display(),
                plan.shards_dir().display()
            )));
        }
        if ResultsDir::new(&dir).is_complete() {
            complete.insert(i);
        }
    }
    Ok(complete)
}

/// One `--submit`: the job ids, kept in `<results>/slurm/submissions.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Submission {
    /// The array job (none when every shard was already complete).
    pub array_job: Option<String>,
    /// The shard indices the array ran.
    pub indices: Vec<u32>,
    /// The merge-and-report job.
    pub merge_job: String,
}

/// All submissions of one results folder.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct SubmissionLog {
    /// Oldest first.
    pub submissions: Vec<Submission>,
}

impl SubmissionLog {
    fn path(slurm_dir: &Path) -> PathBuf {
        slurm_dir.join("submissions.json")
    }

    /// The log of `slurm_dir`, empty when there is none yet.
    pub fn load(slurm_dir: &Path) -> Result<Self, SweepError> {
        let path = Self::path(slurm_dir);
        match fs::read_to_string(&path) {
            Ok(text) => serde_json::from_str(&text).map_err(|e| {
                SweepError::format(&path, format!("not a bbi slurm submission log: {e}"))
            }),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(Self::default()),
            Err(e) => Err(SweepError::io(&path, e)),
        }
    }

    /// Writes the log (to a temporary name, then renamed).
    pub fn save(&self, slurm_dir: &Path) -> Result<(), SweepError> {
        let path = Self::path(slurm_dir);
        let tmp = path.with_extension("json.tmp");
        let text = serde_json::to_string_pretty(self).expect("a log always serializes");
        fs::write(&tmp, text + "\n").map_err(|e| SweepError::io(&tmp, e))?;
        fs::rename(&tmp, &path).map_err(|e| SweepError::io(&path, e))
    }
}

/// One line of `squeue`: job id as squeue prints it (`12`, `12_3`, `12_[1-3%2]`), state,
/// reason.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct QueuedJob {
    /// Job id text.
    pub id: String,
    /// State, e.g. `RUNNING`.
    pub state: String,
    /// Reason, e.g. `DependencyNeverSatisfied`.
    pub reason: String,
}

impl QueuedJob {
    /// The job id without an array task suffix.
    pub fn base(&self) -> &str {
        self.id.split('_').next().unwrap_or(&self.id)
    }
}

/// Parses `squeue --noheader --format=%i|%T|%r`.
pub fn parse_squeue(text: &str) -> Vec<QueuedJob> {
    text.lines()
        .filter_map(|line| {
            let mut fields = line.trim().splitn(3, '|');
            Some(QueuedJob {
                id: fields.next().filter(|s| !s.is_empty())?.to_owned(),
                state: fields.next()?.to_owned(),
                reason: fields.next().unwrap_or_default().to_owned(),
            })
        })
        .collect()
}

/// What to do about the jobs of earlier submissions that are still queued.
#[derive(Debug, PartialEq, Eq)]
pub enum Previous {
    /// Nothing of theirs is queued any more.
    Finished,
    /// Only merge jobs that can never start (an array task failed): cancel these ids.
    CancelStaleMerges(Vec<String>),
    /// Jobs still pending or running: re-submitting now would run shards twice.
    Active(Vec<QueuedJob>),
}

/// Classifies the queued jobs `queued` of the submissions in `log`.
pub fn classify(log: &SubmissionLog, queued: &[QueuedJob]) -> Previous {
    let merges: BTreeSet<&str> = log
        .submissions
        .iter()
        .map(|s| s.merge_job.as_str())
        .collect();
    let ours: BTreeSet<&str> = log
        .submissions
        .iter()
        .filter_map(|s| s.array_job.as_deref())
        .chain(merges.iter().copied())
        .collect();
    let mine: Vec<&QueuedJob> = queued.iter().filter(|j| ours.contains(j.base())).collect();
    let stale = |j: &QueuedJob| {
        merges.contains(j.id.as_str())
            && j.state == "PENDING"
            && j.reason == "DependencyNeverSatisfied"
    };
    if mine.is_empty() {
        Previous::Finished
    } else if mine.iter().all(|j| stale(j)) {
        Previous::CancelStaleMerges(mine.iter().map(|j| j.id.clone()).collect())
    } else {
        Previous::Active(mine.into_iter().cloned().collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn log() -> SubmissionLog {
        SubmissionLog {
            submissions: vec![Submission {
                array_job: Some("12".into()),
                indices: vec![0, 1, 2, 3],
                merge_job: "13".into(),
            }],
        }
    }

    #[test]
    fn squeue_lines() {
        let jobs = parse_squeue("12_[2-3%1]|PENDING|JobArrayTaskLimit\n12_1|RUNNING|None\n\n");
        assert_eq!(jobs.len(), 2);
        assert_eq!(jobs[0].base(), "12");
        assert_eq!(jobs[1].id, "12_1");
        assert_eq!(jobs[1].state, "RUNNING");
    }

    #[test]
    fn finished_when_none_of_ours_is_queued() {
        let queued = parse_squeue("99|RUNNING|None\n120_1|RUNNING|None\n");
        assert_eq!(classify(&log(), &queued), Previous::Finished);
    }

    #[test]
    fn a_merge_that_can_never_start_is_cancelled() {
        let queued = parse_squeue("13|PENDING|DependencyNeverSatisfied\n");
        assert_eq!(
            classify(&log(), &queued),
            Previous::CancelStaleMerges(vec!["13".into()])
        );
    }

    #[test]
    fn running_tasks_block_a_resubmission() {
        let queued = parse_squeue("12_3|RUNNING|None\n13|PENDING|Dependency\n");
        let Previous::Active(jobs) = classify(&log(), &queued) else {
            panic!("running array task not seen")
        };
        assert_eq!(jobs.len(), 2);
        // A merge job waiting on a healthy array is not stale either.
        let queued = parse_squeue("13|PENDING|Dependency\n");
        assert!(matches!(classify(&log(), &queued), Previous::Active(_)));
    }

    #[test]
    fn log_round_trips() {
        let dir = std::env::temp_dir().join(format!("bbi-slurm-log-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        assert!(SubmissionLog::load(&dir).unwrap().submissions.is_empty());
        log().save(&dir).unwrap();
        let back = SubmissionLog::load(&dir).unwrap();
        assert_eq!(back.submissions[0].merge_job, "13");
        assert_eq!(back.submissions[0].indices, [0, 1, 2, 3]);
        fs::remove_dir_all(&dir).unwrap();
    }
}
