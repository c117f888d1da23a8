//! Embeds the git commit the `bbi` binary is built from as `BBI_BUILD_GIT_SHA`:
//! `git rev-parse HEAD`, with `-dirty` appended when `git status --porcelain` lists
//! changes, or empty when git or the repository is unavailable (a source tarball).
//!
//! Reruns only when HEAD moves (`HEAD`, the branch it points to, `packed-refs`), the
//! index changes, or a source file changes (for the dirty flag), so a warm build does not
//! pay for git.

use std::path::Path;
use std::process::Command;

/// Stdout of `git <args>` in the package folder, trimmed; `None` when git fails.
fn git(dir: &Path, args: &[&str]) -> Option<String> {
    let out = Command::new("git")
        .arg("-C")
        .arg(dir)
        .args(args)
        .stderr(std::process::Stdio::null())
        .output()
        .ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_owned())
}

fn main() {
    let dir = std::env::var_os("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR");
    let dir = Path::new(&dir);
    println!("cargo:rerun-if-changed=build.rs");
    for source in ["src", "crates", "templates", "Cargo.toml", "Cargo.lock"] {
        println!("cargo:rerun-if-changed={source}");
    }
    let sha = git(dir, &["rev-parse", "HEAD"]).filter(|s| !s.is_empty());
    if let Some(git_dir) = git(dir, &["rev-parse", "--absolute-git-dir"]) {
        let git_dir = Path::new(&git_dir);
        let mut watched = vec![
            git_dir.join("HEAD"),
            git_dir.join("index"),
            git_dir.join("packed-refs"),
        ];
        if let Some(branch) = git(dir, &["symbolic-ref", "-q", "HEAD"]) {
            watched.push(git_dir.join(branch));
        }
        for path in watched.iter().filter(|p| p.exists()) {
            println!("cargo:rerun-if-changed={}", path.display());
        }
    }
    let value = match sha {
        Some(sha) => {
            let dirty = git(dir, &["status", "--porcelain"]).is_none_or(|s| !s.is_empty());
            if dirty { format!("{sha}-dirty") } else { sha }
        }
        None => String::new(),
    };
    println!("cargo:rustc-env=BBI_BUILD_GIT_SHA={value}");
}
