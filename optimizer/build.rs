//! Records the git revision and dirtiness of the tree the optimiser is built from (for the
//! `quadcpg` binary and the Python package alike), so that provenance names the build, not
//! whatever checkout the binary later runs in. It watches only paths that exist: a missing one
//! would make every build rerun it and recompile everything above the optimiser.

include!("build/git_info.rs");

fn main() {
    let crate_dir = std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR");
    let crate_dir = Path::new(&crate_dir);
    let root = crate_dir.join("..");
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-changed=build/git_info.rs");
    // An edit to any source the binaries are built from changes the dirtiness.
    for dir in [
        "engine/src",
        "kernels/src",
        "optimizer/src",
        "terrains/src",
        "cli/src",
        "python/src",
        "Cargo.toml",
    ] {
        let p = root.join(dir);
        if p.exists() {
            println!("cargo:rerun-if-changed={}", p.display());
        }
    }
    for p in git_watch_paths(crate_dir) {
        println!("cargo:rerun-if-changed={}", p.display());
    }
    let (rev, dirty) = git_revision_and_dirty(crate_dir);
    println!("cargo:rustc-env=QUADCPG_BUILD_GIT_REVISION={rev}");
    println!("cargo:rustc-env=QUADCPG_BUILD_GIT_DIRTY={dirty}");
}
