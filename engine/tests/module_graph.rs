//! The engine's modules import one another in one direction only: no module imports one that
//! imports it back, directly or through others. (References in comments and in `#[cfg(test)]`
//! modules do not count.)

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// Module name → the modules of this crate it names in code (`crate::name`).
fn graph() -> BTreeMap<String, BTreeSet<String>> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "rs"))
        .collect();
    files.sort();
    let names: BTreeSet<String> = files
        .iter()
        .map(|p| p.file_stem().unwrap().to_string_lossy().into_owned())
        .filter(|n| n != "lib")
        .collect();
    let mut g = BTreeMap::new();
    for p in &files {
        let name = p.file_stem().unwrap().to_string_lossy().into_owned();
        if name == "lib" {
            continue;
        }
        let text = std::fs::read_to_string(p).unwrap();
        let code = match text.find("#[cfg(test)]") {
            Some(i) => &text[..i],
            None => &text[..],
        };
        let mut deps = BTreeSet::new();
        let mut add = |m: &str| {
            if names.contains(m) && m != name {
                deps.insert(m.to_string());
            }
        };
        for line in code.lines() {
            let line = line.split("//").next().unwrap_or_default();
            let mut rest = line;
            while let Some(i) = rest.find("crate::") {
                rest = &rest[i + "crate::".len()..];
                let m: String = rest
                    .chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect();
                add(&m);
            }
            // `use crate::{a, b::X}` groups.
            if let Some(i) = line.find("crate::{") {
                for part in line[i + "crate::{".len()..].split([',', '}']) {
                    add(part.trim().split("::").next().unwrap_or_default());
                }
            }
        }
        g.insert(name, deps);
    }
    g
}

/// A cycle back to `start` through `node`, if any.
fn cycle_from(
    g: &BTreeMap<String, BTreeSet<String>>,
    start: &str,
    node: &str,
    path: &mut Vec<String>,
    seen: &mut BTreeSet<String>,
) -> Option<Vec<String>> {
    for n in &g[node] {
        if n == start {
            let mut c = path.clone();
            c.push(start.to_string());
            return Some(c);
        }
        if seen.insert(n.clone()) {
            path.push(n.clone());
            if let Some(c) = cycle_from(g, start, n, path, seen) {
                return Some(c);
            }
            path.pop();
        }
    }
    None
}

#[test]
fn no_engine_module_imports_one_that_imports_it_back() {
    let g = graph();
    assert!(g.len() > 10, "read the modules: {:?}", g.keys());
    assert!(g["step"].contains("dynamics"), "the reader sees imports");
    assert!(g["compile"].contains("dynamics") && g["compile"].contains("model"));
    let mut cycles = Vec::new();
    for start in g.keys() {
        let mut path = vec![start.clone()];
        if let Some(c) = cycle_from(&g, start, start, &mut path, &mut BTreeSet::new()) {
            cycles.push(c.join(" → "));
        }
    }
    assert!(cycles.is_empty(), "import cycles:\n{}", cycles.join("\n"));
}
