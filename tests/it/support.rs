//! Helpers shared by the end-to-end tests of the `bbi` binary: running it, reading its
//! output, and per-test scratch folders.

use std::ops::Deref;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use arrow_array::Array;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;

/// The `bbi` binary under test.
pub const BBI: &str = env!("CARGO_BIN_EXE_bbi");

/// The smoke sweep spec of the repository (32 points, a few seconds in a debug build).
pub const SMOKE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/sweeps/smoke.toml");

/// `bbi` ready to take arguments, with the git commit it records in the tables fixed to
/// `e2e-test-sha`, so that the tables do not depend on the state of the checkout.
pub fn command() -> Command {
    let mut command = Command::new(BBI);
    command.env("BBI_GIT_SHA", "e2e-test-sha");
    command
}

/// Runs `bbi args` to completion and returns its exit status and output.
pub fn bbi(args: &[&str]) -> Output {
    command().args(args).output().expect("bbi runs")
}

/// Runs `bbi args` and asserts that it exits with 0 (the failure shows its stderr).
pub fn run_ok(args: &[&str]) -> Output {
    let out = bbi(args);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{args:?}: {}",
        text(&out.stderr)
    );
    out
}

/// Column `name` of the first record batch of `dir`'s `points.parquet`.
pub fn column<T: Array + Clone + 'static>(dir: &Path, name: &str) -> T {
    let file = std::fs::File::open(dir.join("points.parquet")).unwrap();
    let batch = ParquetRecordBatchReaderBuilder::try_new(file)
        .unwrap()
        .build()
        .unwrap()
        .next()
        .unwrap()
        .unwrap();
    batch
        .column_by_name(name)
        .unwrap()
        .as_any()
        .downcast_ref::<T>()
        .unwrap()
        .clone()
}

/// Output bytes as text (invalid UTF-8 replaced, so that a failure message still prints).
pub fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// A path as a command-line argument (the test folders are UTF-8).
pub fn path_str(path: &Path) -> &str {
    path.to_str().expect("UTF-8 path")
}

/// A fresh, empty folder `bbi-e2e-<test file>-<name>-<pid>` in the system's temporary
/// folder: `name` tells the tests of one file apart, the process id concurrent runs.
#[track_caller]
pub fn scratch(name: &str) -> Scratch {
    // The calling test module's file names the folder, so that modules may reuse names.
    let module = Path::new(std::panic::Location::caller().file())
        .file_stem()
        .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
    let dir = std::env::temp_dir().join(format!("bbi-e2e-{module}-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("creating {}: {e}", dir.display()));
    Scratch(dir)
}

/// A test's scratch folder (see [`scratch`]), derefs to its path. Removed when dropped at
/// the end of a passing test; kept when the test panics, for a look at what it holds.
#[must_use = "the folder is removed when the guard is dropped"]
pub struct Scratch(PathBuf);

impl Deref for Scratch {
    type Target = Path;

    fn deref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<Path> for Scratch {
    fn as_ref(&self) -> &Path {
        self
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}
