//! Records the git revision and dirtiness of the tree the optimiser is built from (for the
//! `quadcpg` binary and the Python package alike), so that provenance names the build, not
//! whatever checkout the binary later runs in.

use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let o = Command::new("git")
        .arg("-C")
        .arg("..")
        .args(args)
        .output()
        .ok()?;
    o.status
        .success()
        .then(|| String::from_utf8_lossy(&o.stdout).to_string())
}

fn main() {
    // Rebuild the record when HEAD moves or any source changes.
    for p in [
        "../.git/HEAD",
        "../.git/index",
        "../.git/refs",
        "../.git/packed-refs",
        "../engine/src",
        "../kernels/src",
        "../optimizer/src",
        "../terrains/src",
        "../cli/src",
        "../python/src",
        "../Cargo.toml",
    ] {
        println!("cargo:rerun-if-changed={p}");
    }
    let rev = git(&["rev-parse", "HEAD"])
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty());
    let (rev, dirty) = match rev {
        Some(r) => {
            let dirty =
                git(&["status", "--porcelain", "--untracked-files=no"]).map_or("unknown", |s| {
                    if s.trim().is_empty() { "false" } else { "true" }
                });
            (r, dirty)
        }
        None => ("unknown".to_string(), "unknown"),
    };
    println!("cargo:rustc-env=QUADCPG_BUILD_GIT_REVISION={rev}");
    println!("cargo:rustc-env=QUADCPG_BUILD_GIT_DIRTY={dirty}");
}
