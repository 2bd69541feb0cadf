//! Where a result came from, for the metadata of recordings: git revision and dirtiness of the
//! source tree the binary was built from, crate version and UTC time (the optimiser's
//! provenance functions, shared).

use std::collections::BTreeMap;

use optimizer::provenance::now_utc;

pub use optimizer::provenance::build_git_info;

/// The provenance every recording carries, plus `extra` entries.
pub fn provenance(extra: &[(&str, String)]) -> BTreeMap<String, String> {
    let (rev, dirty) = build_git_info();
    let mut m = BTreeMap::new();
    m.insert("git_revision".into(), rev);
    m.insert(
        "git_dirty".into(),
        dirty.map_or("unknown".into(), |d| d.to_string()),
    );
    m.insert("crate_version".into(), env!("CARGO_PKG_VERSION").into());
    m.insert("created_utc".into(), now_utc());
    for (k, v) in extra {
        m.insert((*k).into(), v.clone());
    }
    m
}
