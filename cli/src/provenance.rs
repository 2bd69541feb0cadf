//! Where a result came from: git revision and dirtiness of the working tree, crate version, and
//! UTC timestamps, for the metadata of recordings and reports.

use std::collections::BTreeMap;
use std::process::Command;
use std::time::{SystemTime, UNIX_EPOCH};

/// The git revision of the current directory's repository and whether its tree is dirty, or
/// `("unknown", "unknown")` outside a repository or without git.
pub fn git_revision() -> (String, String) {
    let run = |args: &[&str]| {
        Command::new("git")
            .args(args)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
    };
    match run(&["rev-parse", "HEAD"]) {
        Some(rev) => {
            let dirty = run(&["status", "--porcelain"])
                .map_or("unknown".into(), |s| (!s.is_empty()).to_string());
            (rev, dirty)
        }
        None => ("unknown".into(), "unknown".into()),
    }
}

/// Now as `YYYY-MM-DDTHH:MM:SSZ`.
pub fn utc_now() -> String {
    let secs = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    utc_from_unix(secs)
}

/// Seconds since 1970 as `YYYY-MM-DDTHH:MM:SSZ` (proleptic Gregorian calendar).
pub fn utc_from_unix(secs: u64) -> String {
    let days = (secs / 86_400) as i64;
    let rem = secs % 86_400;
    // Howard Hinnant's civil-from-days.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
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
        rem % 3600 / 60,
        rem % 60
    )
}

/// The provenance every output carries, plus `extra` entries.
pub fn provenance(extra: &[(&str, String)]) -> BTreeMap<String, String> {
    let (rev, dirty) = git_revision();
    let mut m = BTreeMap::new();
    m.insert("git_revision".into(), rev);
    m.insert("git_dirty".into(), dirty);
    m.insert("crate_version".into(), env!("CARGO_PKG_VERSION").into());
    m.insert("created_utc".into(), utc_now());
    for (k, v) in extra {
        m.insert((*k).into(), v.clone());
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unix_time_formats_as_utc() {
        assert_eq!(utc_from_unix(0), "1970-01-01T00:00:00Z");
        assert_eq!(utc_from_unix(951_782_400), "2000-02-29T00:00:00Z");
        assert_eq!(utc_from_unix(1_796_999_999), "2026-12-11T14:39:59Z");
    }
}
