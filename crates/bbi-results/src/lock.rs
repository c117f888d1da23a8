//! One writer per results folder: `bbi sweep` and `bbi merge` hold `<folder>/.lock`
//! (the pid and host of the holder) while they write. A lock whose process is gone on
//! this host is stale and taken over; one held from another host is respected, since
//! its process cannot be checked from here.

use std::fs::{self, OpenOptions};
use std::io::Write as _;
use std::path::{Path, PathBuf};

use crate::error::ResultsError;
use crate::records::host_name;

/// File name of the lock inside a results folder.
pub const LOCK_FILE: &str = ".lock";

/// A held lock; released (the file removed) when dropped.
#[derive(Debug)]
pub struct FolderLock {
    path: PathBuf,
}

impl Drop for FolderLock {
    fn drop(&mut self) {
        // Nothing useful can be done if the folder vanished meanwhile.
        let _ = fs::remove_file(&self.path);
    }
}

/// The holder recorded in a lock file: pid and host.
fn holder(text: &str) -> (Option<u32>, String) {
    let mut words = text.split_whitespace();
    let pid = words.next().and_then(|w| w.parse().ok());
    (pid, words.next().unwrap_or("").to_owned())
}

/// Whether the recorded holder is a process that no longer exists on this host.
fn is_stale(pid: Option<u32>, host: &str) -> bool {
    let here = host_name().unwrap_or_default();
    match pid {
        Some(pid) if host == here => !Path::new("/proc").join(pid.to_string()).exists(),
        Some(_) => false,
        None => true,
    }
}

/// Takes the lock of `folder` (created when missing).
pub(crate) fn lock(folder: &Path) -> Result<FolderLock, ResultsError> {
    fs::create_dir_all(folder).map_err(|e| ResultsError::io(folder, e))?;
    let path = folder.join(LOCK_FILE);
    for _ in 0..2 {
        match OpenOptions::new().write(true).create_new(true).open(&path) {
            Ok(mut file) => {
                let me = format!(
                    "{} {}\n",
                    std::process::id(),
                    host_name().unwrap_or_default()
                );
                file.write_all(me.as_bytes())
                    .map_err(|e| ResultsError::io(&path, e))?;
                return Ok(FolderLock { path });
            }
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                let text = fs::read_to_string(&path).unwrap_or_default();
                let (pid, host) = holder(&text);
                if !is_stale(pid, &host) {
                    return Err(ResultsError::Locked {
                        path,
                        holder: text.trim().to_owned(),
                    });
                }
                fs::remove_file(&path).map_err(|e| ResultsError::io(&path, e))?;
            }
            Err(e) => return Err(ResultsError::io(&path, e)),
        }
    }
    Err(ResultsError::Locked {
        path,
        holder: "another process (taken while a stale lock was removed)".to_owned(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn folder(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("bbi-lock-{name}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        dir
    }

    #[test]
    fn a_second_writer_is_refused_until_the_first_releases() {
        let dir = folder("second");
        let first = lock(&dir).unwrap();
        let err = lock(&dir).unwrap_err().to_string();
        assert!(err.contains(&std::process::id().to_string()), "{err}");
        assert!(err.contains("another bbi process"), "{err}");
        drop(first);
        assert!(!dir.join(LOCK_FILE).exists());
        drop(lock(&dir).unwrap());
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_lock_of_a_dead_process_on_this_host_is_taken_over() {
        let dir = folder("stale");
        fs::create_dir_all(&dir).unwrap();
        // Pids are below 2^22 on Linux: this one never runs.
        let dead = format!("4294967 {}\n", host_name().unwrap_or_default());
        fs::write(dir.join(LOCK_FILE), dead).unwrap();
        drop(lock(&dir).unwrap());
        // Another host's lock cannot be checked from here and is respected.
        fs::write(dir.join(LOCK_FILE), "4294967 some-other-host\n").unwrap();
        assert!(lock(&dir).is_err());
        fs::remove_dir_all(&dir).unwrap();
    }
}
