//! The build script's git watch list: every path it names exists (a missing one makes cargo
//! rebuild on every command), and after a commit, an edit, a `git gc` and a checkout some watched
//! path changes, while the recorded revision and dirtiness follow the tree. Each case runs git in
//! a fresh repository of its own, as a clone without `packed-refs` and one with it.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::SystemTime;

mod git_info {
    include!("../build/git_info.rs");
}
use git_info::{git_revision_and_dirty, git_watch_paths};

fn git(dir: &Path, args: &[&str]) -> String {
    let o = Command::new("git")
        .arg("-C")
        .arg(dir)
        .args([
            "-c",
            "user.name=t",
            "-c",
            "user.email=t@t",
            "-c",
            "commit.gpgsign=false",
        ])
        .args(args)
        .output()
        .expect("git runs");
    assert!(
        o.status.success(),
        "git {args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).trim().to_string()
}

/// The newest modification time under `p`, as cargo reads a watched path (a directory is
/// scanned through); `None` where `p` is missing.
fn newest_mtime(p: &Path) -> Option<SystemTime> {
    let meta = fs::metadata(p).ok()?;
    let mut newest = meta.modified().ok()?;
    if meta.is_dir() {
        for e in fs::read_dir(p).ok()?.flatten() {
            if let Some(t) = newest_mtime(&e.path()) {
                newest = newest.max(t);
            }
        }
    }
    Some(newest)
}

/// A build's freshness record: the watched paths and when the build ran.
struct Built {
    paths: Vec<PathBuf>,
    at: SystemTime,
}

fn build(dir: &Path) -> Built {
    let paths = git_watch_paths(dir);
    for p in &paths {
        assert!(
            p.exists(),
            "the build script watches {} which is missing",
            p.display()
        );
    }
    let built = Built {
        paths,
        at: SystemTime::now(),
    };
    // File systems stamp with coarse clocks: let the next change land strictly after.
    std::thread::sleep(std::time::Duration::from_millis(30));
    built
}

/// Whether cargo would rerun the build script: a watched path missing or newer than the build.
fn stale(b: &Built) -> bool {
    b.paths
        .iter()
        .any(|p| newest_mtime(p).is_none_or(|t| t > b.at))
}

fn repo(packed_refs: bool) -> tempdir::Dir {
    let d = tempdir::Dir::new();
    git(d.path(), &["init", "-q", "-b", "main"]);
    fs::write(d.path().join("a.txt"), "one\n").unwrap();
    git(d.path(), &["add", "a.txt"]);
    git(d.path(), &["commit", "-q", "-m", "one"]);
    if packed_refs {
        git(d.path(), &["pack-refs", "--all"]);
        assert!(d.path().join(".git/packed-refs").exists());
    } else {
        assert!(!d.path().join(".git/packed-refs").exists());
    }
    d
}

mod tempdir {
    use std::path::{Path, PathBuf};
    use std::sync::atomic::{AtomicU32, Ordering};
    static N: AtomicU32 = AtomicU32::new(0);
    /// A directory removed when dropped.
    pub struct Dir(PathBuf);
    impl Dir {
        pub fn new() -> Self {
            let p = std::env::temp_dir().join(format!(
                "quadcpg-build-provenance-{}-{}",
                std::process::id(),
                N.fetch_add(1, Ordering::SeqCst)
            ));
            let _ = std::fs::remove_dir_all(&p);
            std::fs::create_dir_all(&p).unwrap();
            Dir(p)
        }
        pub fn path(&self) -> &Path {
            &self.0
        }
    }
    impl Drop for Dir {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

fn git_available() -> bool {
    Command::new("git")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success())
}

fn the_record_follows_commits_edits_gc_and_checkouts(packed_refs: bool) {
    let r = repo(packed_refs);
    let dir = r.path();
    let first = git(dir, &["rev-parse", "HEAD"]);
    assert_eq!(git_revision_and_dirty(dir), (first.clone(), "false"));

    // A build with nothing changed since is fresh.
    let b = build(dir);
    assert!(
        !stale(&b),
        "nothing changed, yet a watched path is newer or missing: {:?}",
        b.paths
    );
    // Running the build script's own git calls again changes nothing it watches.
    let _ = git_revision_and_dirty(dir);
    assert!(
        !stale(&b),
        "the build script's git status touched a watched path"
    );

    // A commit names the new revision.
    fs::write(dir.join("a.txt"), "two\n").unwrap();
    git(dir, &["commit", "-q", "-am", "two"]);
    let second = git(dir, &["rev-parse", "HEAD"]);
    assert!(stale(&b), "a commit changed no watched path");
    assert_eq!(git_revision_and_dirty(dir), (second.clone(), "false"));

    // An edit of a tracked file says dirty, and undoing it clean (the build script watches the
    // source directories themselves; here the record is what must follow).
    fs::write(dir.join("a.txt"), "three\n").unwrap();
    assert_eq!(git_revision_and_dirty(dir), (second.clone(), "true"));
    git(dir, &["checkout", "-q", "--", "a.txt"]);
    assert_eq!(git_revision_and_dirty(dir), (second.clone(), "false"));

    // `git gc` packs the refs: the record stays right, and the next commit is still seen.
    let b = build(dir);
    git(dir, &["gc", "-q"]);
    assert!(dir.join(".git/packed-refs").exists());
    if !packed_refs {
        assert!(stale(&b), "gc moved the branch into packed-refs unseen");
    }
    let after_gc = build(dir);
    assert_eq!(git_revision_and_dirty(dir), (second.clone(), "false"));
    fs::write(dir.join("a.txt"), "four\n").unwrap();
    git(dir, &["commit", "-q", "-am", "four"]);
    let third = git(dir, &["rev-parse", "HEAD"]);
    assert!(
        stale(&after_gc),
        "a commit after gc changed no watched path"
    );
    assert_eq!(git_revision_and_dirty(dir), (third.clone(), "false"));

    // Checking out an older revision (detached) and a branch back.
    let b = build(dir);
    git(dir, &["checkout", "-q", &first]);
    assert!(stale(&b), "a checkout changed no watched path");
    assert_eq!(git_revision_and_dirty(dir), (first.clone(), "false"));
    let detached = build(dir);
    assert!(!stale(&detached));
    git(dir, &["checkout", "-q", "main"]);
    assert!(
        stale(&detached),
        "checking the branch out again changed no watched path"
    );
    assert_eq!(git_revision_and_dirty(dir), (third, "false"));
}

#[test]
fn a_clone_without_packed_refs_watches_only_existing_paths_and_follows_the_tree() {
    if !git_available() {
        eprintln!("skipped: git is not installed");
        return;
    }
    the_record_follows_commits_edits_gc_and_checkouts(false);
}

#[test]
fn a_clone_with_packed_refs_watches_only_existing_paths_and_follows_the_tree() {
    if !git_available() {
        eprintln!("skipped: git is not installed");
        return;
    }
    the_record_follows_commits_edits_gc_and_checkouts(true);
}

#[test]
fn outside_a_checkout_the_record_is_unknown_and_nothing_is_watched() {
    let d = tempdir::Dir::new();
    let dir = d.path();
    let out = Command::new("git")
        .arg("-C")
        .arg(dir)
        .args(["rev-parse", "--git-dir"])
        .output();
    if out.as_ref().is_ok_and(|o| o.status.success()) {
        eprintln!("skipped: the temp dir lies inside a git checkout");
        return;
    }
    assert!(git_watch_paths(dir).is_empty());
    assert_eq!(
        git_revision_and_dirty(dir),
        ("unknown".to_string(), "unknown")
    );
}
