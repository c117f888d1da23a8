//! One writer per results folder: `bbi sweep` and `bbi merge` hold `<folder>/.lock`
//! (the pid and host of the holder) while they write. A lock whose process is gone on
//! this host is stale and taken over; one held from another host is respected, since
//! its process cannot be checked from here.

use std::fs;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use crate::error::ResultsError;
use crate::records::host_name;

/// File name of the lock inside a results folder.
pub const LOCK_FILE: &str = ".lock";

/// A held lock; released (the file removed, if it is still ours) when dropped.
#[derive(Debug)]
pub struct FolderLock {
    path: PathBuf,
    /// The lock file's content: our pid and host.
    me: String,
}

impl Drop for FolderLock {
    fn drop(&mut self) {
        // Remove only our own lock; nothing useful can be done if the folder vanished.
        if fs::read_to_string(&self.path).is_ok_and(|text| text == self.me) {
            let _ = fs::remove_file(&self.path);
        }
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
        // Unreadable content: the file is always written whole (linked into place), so a
        // lock without a pid was not written by bbi and protects nothing.
        None => true,
        Some(_) => false,
    }
}

/// Takes the lock of `folder` (created when missing). The lock file appears with its
/// content at once (written under a temporary name, then hard-linked into place, which
/// fails when the lock exists), so no reader ever sees it half-written.
pub(crate) fn lock(folder: &Path) -> Result<FolderLock, ResultsError> {
    fs::create_dir_all(folder).map_err(|e| ResultsError::io(folder, e))?;
    let path = folder.join(LOCK_FILE);
    let me = format!(
        "{} {}\n",
        std::process::id(),
        host_name().unwrap_or_default()
    );
    let tmp = folder.join(format!(".lock.{}.tmp", std::process::id()));
    fs::File::create(&tmp)
        .and_then(|mut f| f.write_all(me.as_bytes()))
        .map_err(|e| ResultsError::io(&tmp, e))?;
    let taken = take(&tmp, &path, &me);
    let _ = fs::remove_file(&tmp);
    taken?;
    Ok(FolderLock { path, me })
}

/// Links `tmp` into place as the lock `path`, taking over a stale lock.
fn take(tmp: &Path, path: &Path, me: &str) -> Result<(), ResultsError> {
    let locked = |text: String| ResultsError::Locked {
        path: path.to_path_buf(),
        holder: text.trim().to_owned(),
    };
    match fs::hard_link(tmp, path) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
            let text = fs::read_to_string(path).unwrap_or_default();
            let (pid, host) = holder(&text);
            if !is_stale(pid, &host) {
                return Err(locked(text));
            }
            // Replace the stale lock atomically; a concurrent taker may have replaced it
            // too, so only the one whose content is there afterwards holds it.
            fs::rename(tmp, path).map_err(|e| ResultsError::io(path, e))?;
            match fs::read_to_string(path) {
                Ok(text) if text == me => Ok(()),
                Ok(text) => Err(locked(text)),
                Err(e) => Err(ResultsError::io(path, e)),
            }
        }
        Err(e) => Err(ResultsError::io(path, e)),
    }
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
