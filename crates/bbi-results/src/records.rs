//! Provenance records of a results folder: the manifest `sweep.json` (what the folder
//! holds, checked on `--resume` and `bbi merge`), the runs that filled it, and the
//! helpers that format their fields (UTC timestamps, shell-quoted command lines).

use std::fs;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::ResultsError;
use crate::layout::Shard;
use crate::spec::Spec;

/// Who wrote a dataset: stored in every table's key–value metadata.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Provenance {
    /// Version of the bbi binary.
    pub version: String,
    /// Git commit the binary was built from (`-dirty` with uncommitted changes), when known.
    pub git_sha: Option<String>,
}

/// Quotes `s` for a POSIX shell: unchanged when it only holds safe characters, else in
/// single quotes (a `'` inside becomes `'\''`).
pub fn shell_quote(s: &str) -> String {
    let plain = !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_./=:,+@%".contains(c));
    if plain {
        s.to_owned()
    } else {
        format!("'{}'", s.replace('\'', r"'\''"))
    }
}

/// Joins arguments into one line that a POSIX shell splits back into the same arguments.
pub fn shell_join<I>(args: I) -> String
where
    I: IntoIterator,
    I::Item: AsRef<str>,
{
    args.into_iter()
        .map(|a| shell_quote(a.as_ref()))
        .collect::<Vec<_>>()
        .join(" ")
}

/// The kernel's host name, else what `hostname` prints.
pub fn host_name() -> Option<String> {
    let from_proc = fs::read_to_string("/proc/sys/kernel/hostname").ok();
    let name = from_proc.or_else(|| {
        let out = std::process::Command::new("hostname")
            .stderr(std::process::Stdio::null())
            .output()
            .ok()?;
        out.status
            .success()
            .then(|| String::from_utf8_lossy(&out.stdout).into_owned())
    })?;
    let name = name.trim();
    (!name.is_empty()).then(|| name.to_owned())
}

/// Seconds since the Unix epoch as an RFC 3339 UTC timestamp (`2026-12-13T15:04:05Z`),
/// proleptic Gregorian, by H. Hinnant's civil-from-days algorithm.
pub fn rfc3339_utc(unix_secs: u64) -> String {
    let days = (unix_secs / 86_400).cast_signed();
    let rem = unix_secs % 86_400;
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        (rem / 60) % 60,
        rem % 60
    )
}

/// One run of `bbi sweep` into a folder (the first, each `--resume`; after `bbi merge`,
/// those of every shard).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    /// `I/N` when the run computed one shard.
    pub shard: Option<String>,
    /// Start time, UTC, RFC 3339.
    pub started_at: String,
    /// The command line.
    pub command_line: String,
    /// Host name, when known.
    pub host: Option<String>,
    /// Worker threads.
    pub threads: usize,
    /// Wall time of the run in s.
    pub wall_time_s: f64,
    /// Points evaluated by this run (not those kept from earlier runs).
    pub points_run: u64,
    /// The run stopped on an interrupt before every point was done.
    pub interrupted: bool,
}

/// `sweep.json` in a results folder: what the folder holds, checked on `--resume`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// SHA-256 of the normalized spec.
    pub spec_hash: String,
    /// `I/N` when the folder holds one shard.
    pub shard: Option<String>,
    /// bbi version that created the folder.
    pub version: String,
    /// Git commit, when known.
    pub git_sha: Option<String>,
    /// The normalized spec.
    pub spec: serde_json::Value,
    /// The runs that computed the folder's points, oldest first (empty in folders written
    /// before runs were recorded).
    #[serde(default)]
    pub runs: Vec<RunRecord>,
}

/// File name of the manifest.
pub const MANIFEST: &str = "sweep.json";

impl Manifest {
    /// The manifest of a new folder for `spec` (one shard of it, or all points).
    pub fn new(spec: &Spec, shard: Option<Shard>, prov: &Provenance) -> Self {
        Self {
            spec_hash: spec.hash(),
            shard: shard.map(|s| s.to_string()),
            version: prov.version.clone(),
            git_sha: prov.git_sha.clone(),
            spec: serde_json::from_str(&spec.normalized_json()).expect("valid JSON"),
            runs: Vec::new(),
        }
    }

    /// Reads `dir/sweep.json` (`None` when absent).
    pub fn read(dir: &Path) -> Result<Option<Self>, ResultsError> {
        let path = dir.join(MANIFEST);
        match fs::read_to_string(&path) {
            Ok(text) => serde_json::from_str(&text)
                .map(Some)
                .map_err(|e| ResultsError::format(&path, e)),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(ResultsError::io(&path, e)),
        }
    }

    /// Writes `dir/sweep.json` atomically (a temporary file renamed).
    pub fn write(&self, dir: &Path) -> Result<(), ResultsError> {
        let path = dir.join(MANIFEST);
        let tmp = dir.join(".sweep.json.tmp");
        let text = serde_json::to_string_pretty(self).expect("serializable") + "\n";
        fs::write(&tmp, text).map_err(|e| ResultsError::io(&tmp, e))?;
        fs::rename(&tmp, &path).map_err(|e| ResultsError::io(&path, e))
    }

    /// The spec it records.
    pub fn spec(&self) -> Result<Spec, ResultsError> {
        Spec::from_normalized_json(&self.spec.to_string())
            .map_err(|e| ResultsError::format(MANIFEST, e))
    }
}

#[cfg(test)]
mod tests {
    use super::{rfc3339_utc, shell_join};

    #[test]
    fn rfc3339_dates() {
        assert_eq!(rfc3339_utc(0), "1970-01-01T00:00:00Z");
        // From `date -u -d @951827696`: a leap day, and the end of a century leap year.
        assert_eq!(rfc3339_utc(951_827_696), "2000-02-29T12:34:56Z");
        assert_eq!(rfc3339_utc(978_307_199), "2000-12-31T23:59:59Z");
        assert_eq!(rfc3339_utc(1_797_120_000), "2026-12-13T00:00:00Z");
    }

    #[test]
    fn command_lines_are_quoted_only_where_needed() {
        assert_eq!(
            shell_join(["bbi", "sweep", "sweeps/a.toml", "--shard", "0/4"]),
            "bbi sweep sweeps/a.toml --shard 0/4"
        );
        assert_eq!(
            shell_join(["bbi", "--out", "my results", "", "it's", "ℓ=100"]),
            r"bbi --out 'my results' '' 'it'\''s' 'ℓ=100'"
        );
    }
}
