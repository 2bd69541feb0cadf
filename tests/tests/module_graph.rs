//! Inside every crate, the modules import one another in one direction only: no module imports
//! one that imports it back, directly or through others (a file is a module: `run/work.rs` is
//! `run::work`). References in comments and in `#[cfg(test)]` code do not count.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Every `.rs` file under `dir`, as (module path, file): `lib.rs`/`main.rs` are the root "",
/// `a/mod.rs` and `a.rs` are "a", `a/b.rs` is "a::b".
fn modules(dir: &Path) -> Vec<(String, PathBuf)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "rs") {
                let rel = p.strip_prefix(dir).unwrap().with_extension("");
                let mut parts: Vec<String> = rel
                    .components()
                    .map(|c| c.as_os_str().to_string_lossy().into_owned())
                    .collect();
                if matches!(
                    parts.last().map(String::as_str),
                    Some("mod" | "lib" | "main")
                ) {
                    parts.pop();
                }
                out.push((parts.join("::"), p));
            }
        }
    }
    out.sort();
    out
}

/// The paths (`a::b::c`) a module's code names after `crate::`, `super::` or `self::`,
/// resolved to absolute paths; `use crate::{a, b::X}` groups expanded one level.
fn named_paths(module: &str, code: &str) -> Vec<String> {
    let mut out = Vec::new();
    let here: Vec<&str> = if module.is_empty() {
        Vec::new()
    } else {
        module.split("::").collect()
    };
    for line in code.lines() {
        let line = line.split("//").next().unwrap_or_default();
        // A parent's `pub use child::X` (a re-export) imports its child.
        if let Some(rest) = line.trim_start().strip_prefix("pub use ") {
            let first: String = rest
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            if rest[first.len()..].starts_with("::")
                && !["crate", "super", "self"].contains(&first.as_str())
            {
                let mut path: Vec<String> = here.iter().map(|s| s.to_string()).collect();
                path.push(first);
                out.push(path.join("::"));
            }
        }
        for (prefix, base) in [
            ("crate::", Vec::new()),
            ("super::", here[..here.len().saturating_sub(1)].to_vec()),
            ("self::", here.clone()),
        ] {
            let mut rest = line;
            while let Some(i) = rest.find(prefix) {
                let before = rest[..i].chars().next_back();
                rest = &rest[i + prefix.len()..];
                if before.is_some_and(|c| c.is_alphanumeric() || c == '_' || c == ':') {
                    continue;
                }
                let tails: Vec<String> = if let Some(group) = rest.strip_prefix('{') {
                    let end = group.find('}').unwrap_or(group.len());
                    group[..end]
                        .split(',')
                        .map(|s| s.trim().to_string())
                        .collect()
                } else {
                    let p: String = rest
                        .chars()
                        .take_while(|c| c.is_alphanumeric() || *c == '_' || *c == ':')
                        .collect();
                    vec![p]
                };
                for t in tails {
                    let mut path: Vec<String> = base.iter().map(|s| s.to_string()).collect();
                    path.extend(
                        t.split("::")
                            .filter(|s| !s.is_empty() && *s != "self")
                            .map(str::to_string),
                    );
                    out.push(path.join("::"));
                }
            }
        }
    }
    out
}

/// Module → the modules of its crate it imports: a named path's longest prefix that is a module
/// (not itself, nor one of its ancestors: a child naming its parent's items counts as "up").
fn graph(crate_dir: &str) -> BTreeMap<String, BTreeSet<String>> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(crate_dir)
        .join("src");
    let mods = modules(&src);
    let names: BTreeSet<&str> = mods.iter().map(|(m, _)| m.as_str()).collect();
    let mut g = BTreeMap::new();
    for (m, file) in &mods {
        let text = std::fs::read_to_string(file).unwrap();
        let code = text.split("#[cfg(test)]").next().unwrap_or_default();
        let mut deps = BTreeSet::new();
        for p in named_paths(m, code) {
            let parts: Vec<&str> = p.split("::").collect();
            let target = (1..=parts.len())
                .rev()
                .map(|n| parts[..n].join("::"))
                .find(|c| names.contains(c.as_str()));
            if let Some(t) = target {
                let ancestor = m == &t || m.starts_with(&format!("{t}::")) || t.is_empty();
                if !ancestor {
                    deps.insert(t);
                }
            }
        }
        g.insert(m.clone(), deps);
    }
    g
}

/// Every crate's directory.
const CRATES: [&str; 6] = [
    "terrains",
    "engine",
    "kernels",
    "optimizer",
    "cli",
    "python",
];

/// Every import cycle, each once, as "a → b → a".
fn cycles(g: &BTreeMap<String, BTreeSet<String>>) -> Vec<String> {
    fn walk(
        g: &BTreeMap<String, BTreeSet<String>>,
        start: &str,
        node: &str,
        path: &mut Vec<String>,
        seen: &mut BTreeSet<String>,
    ) -> Option<Vec<String>> {
        for n in g.get(node).into_iter().flatten() {
            if n == start {
                let mut c = path.clone();
                c.push(start.to_string());
                return Some(c);
            }
            if seen.insert(n.clone()) {
                path.push(n.clone());
                if let Some(c) = walk(g, start, n, path, seen) {
                    return Some(c);
                }
                path.pop();
            }
        }
        None
    }
    let mut found: Vec<String> = Vec::new();
    let mut members: BTreeSet<BTreeSet<String>> = BTreeSet::new();
    for start in g.keys() {
        let mut path = vec![start.clone()];
        if let Some(c) = walk(g, start, start, &mut path, &mut BTreeSet::new())
            && members.insert(c.iter().cloned().collect())
        {
            found.push(c.join(" → "));
        }
    }
    found
}

#[test]
fn the_reader_resolves_crate_super_and_grouped_imports_to_modules() {
    let g = graph("optimizer");
    assert!(g.len() > 30, "{:?}", g.keys());
    let rundir = &g["campaign::rundir"];
    assert!(rundir.contains("campaign::runlock"), "{rundir:?}");
    assert!(rundir.contains("campaign::checkpoint"), "{rundir:?}");
    assert!(
        g["campaign::run::work"]
            .iter()
            .any(|m| m.starts_with("campaign::run::")),
        "super:: resolves"
    );
    // The rooms: the campaign runs experiments (its envelope), which read statistics, never the
    // campaign.
    let r = rooms(&g);
    assert!(r["campaign"].contains("experiments"), "{:?}", r["campaign"]);
    assert!(
        !r["experiments"].contains("campaign"),
        "{:?}",
        r["experiments"]
    );
    let mut planted = BTreeMap::new();
    planted.insert("a".to_string(), BTreeSet::from(["b".to_string()]));
    planted.insert("b".to_string(), BTreeSet::from(["a".to_string()]));
    assert_eq!(cycles(&planted), ["a → b → a"]);
}

/// The graph between top-level rooms (a module's first path segment; the root is left out).
fn rooms(g: &BTreeMap<String, BTreeSet<String>>) -> BTreeMap<String, BTreeSet<String>> {
    let room = |m: &str| m.split("::").next().unwrap_or_default().to_string();
    let mut r: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for (m, deps) in g.iter().filter(|(m, _)| !m.is_empty()) {
        let e = r.entry(room(m)).or_default();
        e.extend(
            deps.iter()
                .map(|d| room(d))
                .filter(|d| !d.is_empty() && *d != room(m)),
        );
    }
    r
}

/// Where a room (a top-level module, or a directory of them) imports another, that one never
/// imports it back, through any of their modules: no arrow runs up (a plot that reads the
/// campaign's records while the campaign writes plots, say).
#[test]
fn no_room_of_any_crate_imports_one_that_imports_it_back() {
    let mut all = Vec::new();
    for c in CRATES {
        for cycle in cycles(&rooms(&graph(c))) {
            all.push(format!("{c}: {cycle}"));
        }
    }
    assert!(all.is_empty(), "cycles between rooms:\n{}", all.join("\n"));
}

#[test]
fn no_module_of_any_crate_imports_one_that_imports_it_back() {
    let mut all = Vec::new();
    for c in CRATES {
        for cycle in cycles(&graph(c)) {
            all.push(format!("{c}: {cycle}"));
        }
    }
    assert!(all.is_empty(), "import cycles:\n{}", all.join("\n"));
}
