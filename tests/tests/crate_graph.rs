//! The crates depend on one another in one order, read from their manifests: terrains is a leaf;
//! the engine knows no GPU; the kernels sit on the engine; the optimizer sees only the engine's
//! `Backend` (no kernels, no GPU); the command line and Python sit on top, and nothing depends
//! on them.

use std::collections::BTreeSet;
use std::path::Path;

/// The dependencies (normal and per-target, not dev) a manifest names.
fn dependencies(crate_dir: &str) -> BTreeSet<String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let path = root.join(crate_dir).join("Cargo.toml");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path:?}: {e}"));
    let manifest: toml::Table = text.parse().unwrap_or_else(|e| panic!("{path:?}: {e}"));
    let mut deps = BTreeSet::new();
    let mut add = |t: Option<&toml::Value>| {
        if let Some(t) = t.and_then(|v| v.as_table()) {
            deps.extend(t.keys().cloned());
        }
    };
    add(manifest.get("dependencies"));
    if let Some(targets) = manifest.get("target").and_then(|v| v.as_table()) {
        for t in targets.values() {
            add(t.get("dependencies"));
        }
    }
    deps
}

/// quadcpg's own crates among `deps`.
fn own(deps: &BTreeSet<String>) -> Vec<&str> {
    deps.iter()
        .map(String::as_str)
        .filter(|d| d.starts_with("quadcpg"))
        .collect()
}

const GPU: [&str; 3] = ["wgpu", "naga", "pollster"];

#[test]
fn terrains_is_a_leaf() {
    assert_eq!(own(&dependencies("terrains")), Vec::<&str>::new());
}

#[test]
fn the_engine_knows_only_terrains_and_no_gpu() {
    let deps = dependencies("engine");
    assert_eq!(own(&deps), ["quadcpg-terrains"]);
    for g in GPU {
        assert!(!deps.contains(g), "the engine depends on {g}");
    }
}

#[test]
fn the_kernels_sit_on_the_engine_alone() {
    assert_eq!(
        own(&dependencies("kernels")),
        ["quadcpg-engine", "quadcpg-terrains"]
    );
}

#[test]
fn the_optimizer_sees_the_engines_backend_not_the_kernels() {
    let deps = dependencies("optimizer");
    assert_eq!(own(&deps), ["quadcpg-engine", "quadcpg-terrains"]);
    for g in GPU {
        assert!(!deps.contains(g), "the optimizer depends on {g}");
    }
}

#[test]
fn the_command_line_and_python_sit_on_top() {
    let cli = dependencies("cli");
    for c in [
        "quadcpg-engine",
        "quadcpg-kernels",
        "quadcpg-optimizer",
        "quadcpg-terrains",
    ] {
        assert!(cli.contains(c), "the command line lacks {c}");
    }
    let python = dependencies("python");
    // Python takes the kernels for `backend="gpu"` (and the rule that picks a backend).
    assert_eq!(
        own(&python),
        ["quadcpg-engine", "quadcpg-kernels", "quadcpg-optimizer"]
    );
    for lib in ["terrains", "engine", "kernels", "optimizer", "tests"] {
        let deps = dependencies(lib);
        for top in ["quadcpg", "quadcpg-python"] {
            assert!(!deps.contains(top), "{lib} depends on {top}");
        }
    }
}
