//! Records the git commit of the source tree (for `manifest.json`'s `build`)
//! in `SNSGRASP_GIT_COMMIT`; empty when git or the repository is absent (a
//! source tarball, a registry build), never a build failure.

use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    if !out.status.success() {
        return None;
    }
    let s = String::from_utf8(out.stdout).ok()?.trim().to_string();
    (!s.is_empty()).then_some(s)
}

fn main() {
    let commit = git(&["rev-parse", "HEAD"]).unwrap_or_default();
    println!("cargo:rustc-env=SNSGRASP_GIT_COMMIT={commit}");
    // Re-run when HEAD moves (a commit, a checkout); works in worktrees too.
    for p in ["HEAD", "logs/HEAD"] {
        if let Some(path) = git(&["rev-parse", "--path-format=absolute", "--git-path", p]) {
            println!("cargo:rerun-if-changed={path}");
        }
    }
    println!("cargo:rerun-if-changed=build.rs");
}
