//! Provenance: where a tuned table came from (source revision, crate version, device, seeds,
//! scenario-set hash, budget, objective, timestamps).

use std::time::{SystemTime, UNIX_EPOCH};

use serde::{Deserialize, Serialize};

/// A campaign resumed from its checkpoint.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Resume {
    /// UTC time of the resume.
    pub at: String,
    /// Where the campaign stood.
    pub stage: String,
    /// Backend that continued it.
    pub backend: String,
    /// Its adapter.
    pub adapter: String,
    /// Git revision at the resume.
    pub git_revision: String,
}

/// The provenance block of every output.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// quadcpg's crate version.
    pub version: String,
    /// `git rev-parse HEAD` of the tree the binary was built from (recorded at build time), or
    /// "unknown".
    pub git_revision: String,
    /// Whether `git status --porcelain` listed changes (null if unknown).
    pub git_dirty: Option<bool>,
    /// Backend name (cpu, gpu).
    pub backend: String,
    /// Device description.
    pub adapter: String,
    /// The campaign's master seed.
    pub master_seed: u64,
    /// Hash of the scenario distribution, seeds and set sizes.
    pub scenario_hash: String,
    /// The budget, in words.
    pub budget: String,
    /// The objective, in words.
    pub objective: String,
    /// UTC start time.
    pub started_at: String,
    /// UTC end time (null until done).
    pub finished_at: Option<String>,
    /// Resumes, in order.
    pub resumes: Vec<Resume>,
}

/// quadcpg's version (the workspace's).
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// The git revision and dirtiness (tracked files) of the tree this build came from, recorded at
/// build time by `build.rs`: "unknown" and `None` where git or the tree was missing.
pub fn build_git_info() -> (String, Option<bool>) {
    let rev = env!("QUADCPG_BUILD_GIT_REVISION").to_string();
    let dirty = match env!("QUADCPG_BUILD_GIT_DIRTY") {
        "true" => Some(true),
        "false" => Some(false),
        _ => None,
    };
    (rev, dirty)
}

/// The current UTC time as RFC 3339 (`2026-05-01T12:34:56Z`).
pub fn now_utc() -> String {
    let secs = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    rfc3339(secs)
}

/// RFC 3339 UTC of `secs` since the Unix epoch (Hinnant's civil-from-days).
pub fn rfc3339(secs: u64) -> String {
    let days = (secs / 86_400) as i64;
    let rem = secs % 86_400;
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let y = yoe + era * 400;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = if m <= 2 { y + 1 } else { y };
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        (rem / 60) % 60,
        rem % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rfc3339_of_known_instants() {
        assert_eq!(rfc3339(0), "1970-01-01T00:00:00Z");
        assert_eq!(rfc3339(951_782_400), "2000-02-29T00:00:00Z");
        assert_eq!(rfc3339(1_700_000_000), "2023-11-14T22:13:20Z");
    }
}
