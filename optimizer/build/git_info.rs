// The build script's view of git, shared with the test that holds it (`tests/build_provenance.rs`
// `include!`s this file): which files say when the tree's revision or dirtiness changed, and what
// they are now. Every path it returns exists, because cargo counts a missing watched path as
// changed and would rebuild the optimizer (and all above it) on every command.

use std::path::{Path, PathBuf};
use std::process::Command;

/// Runs git in `dir` without taking optional locks (so `status` never rewrites the index it is
/// watched by); `None` when git is missing, fails or `dir` is not in a work tree.
fn git_in(dir: &Path, args: &[&str]) -> Option<String> {
    let o = Command::new("git")
        .arg("--no-optional-locks")
        .arg("-C")
        .arg(dir)
        .args(args)
        .output()
        .ok()?;
    o.status
        .success()
        .then(|| String::from_utf8_lossy(&o.stdout).trim().to_string())
}

/// The revision of `dir`'s checkout and whether its tracked files differ from it ("true",
/// "false", or "unknown"); ("unknown", "unknown") outside a git checkout.
pub fn git_revision_and_dirty(dir: &Path) -> (String, &'static str) {
    match git_in(dir, &["rev-parse", "--verify", "HEAD"]).filter(|s| !s.is_empty()) {
        Some(rev) => {
            let dirty = git_in(dir, &["status", "--porcelain", "--untracked-files=no"])
                .map_or("unknown", |s| if s.is_empty() { "false" } else { "true" });
            (rev, dirty)
        }
        None => ("unknown".to_string(), "unknown"),
    }
}

/// The git files whose change means a new revision or dirtiness: HEAD, the index, the loose ref
/// HEAD names (or the directory it will be written to) and `packed-refs`, each only where it
/// exists. Empty outside a git checkout.
pub fn git_watch_paths(dir: &Path) -> Vec<PathBuf> {
    let Some(git_dir) = git_in(dir, &["rev-parse", "--absolute-git-dir"]) else {
        return Vec::new();
    };
    let git_dir = PathBuf::from(git_dir);
    // Refs live in the common directory (the main checkout's .git for a linked worktree).
    let common = git_in(dir, &["rev-parse", "--git-common-dir"])
        .map(|c| {
            let c = PathBuf::from(c);
            if c.is_absolute() { c } else { dir.join(c) }
        })
        .unwrap_or_else(|| git_dir.clone());
    let mut paths = vec![git_dir.join("HEAD"), git_dir.join("index")];
    match git_in(dir, &["symbolic-ref", "-q", "HEAD"]) {
        // On a branch: its loose ref file where it exists, else the directory a commit writes it
        // into (a new file there changes the directory), and packed-refs where the ref may live.
        Some(r) if !r.is_empty() => {
            let loose = common.join(&r);
            if loose.is_file() {
                paths.push(loose);
            } else {
                paths.extend(loose.ancestors().skip(1).find(|p| p.is_dir()).map(Path::to_path_buf));
            }
        }
        // Detached: HEAD holds the revision itself.
        _ => {}
    }
    paths.push(common.join("packed-refs"));
    paths.retain(|p| p.exists());
    paths.sort();
    paths.dedup();
    paths
}
