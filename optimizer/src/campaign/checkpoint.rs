//! Checkpoints: the whole [`RunState`] as JSON, with a format name, a version and a checksum
//! (FNV-1a of the state's JSON), written atomically (temporary file, fsync, rename, fsync of the
//! directory), so that a campaign killed at any moment — SIGKILL included — leaves either the
//! previous checkpoint or the new one, never a torn file.

use std::fs::{self, File};
use std::io::Write;
use std::path::Path;

use serde::Deserialize;

use crate::campaign::run::{
    Archive, CHECKPOINT_FORMAT, CHECKPOINT_VERSION, RunConfig, RunState, SolverState,
};
use crate::campaign::scenario::fnv1a_hex;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileIn {
    format: String,
    version: u32,
    checksum: String,
    state: RunState,
}

/// The checkpoint text of `state`: `{"format":..,"version":..,"checksum":..,"state":..}` on one
/// line, the state serialised once (its checksum is over those very bytes).
pub fn to_text(state: &RunState) -> String {
    let body = serde_json::to_string(state).expect("a run state always serialises");
    let format = serde_json::to_string(CHECKPOINT_FORMAT).expect("a string serialises");
    format!(
        "{{\"format\":{format},\"version\":{CHECKPOINT_VERSION},\"checksum\":\"{}\",\"state\":{body}}}\n",
        fnv1a_hex(body.as_bytes())
    )
}

/// Reads checkpoint text; the error says what is wrong with it (one line).
pub fn from_text(text: &str) -> Result<RunState, String> {
    let value: serde_json::Value = serde_json::from_str(text).map_err(|e| {
        format!(
            "not valid JSON (line {}, column {}: {e})",
            e.line(),
            e.column()
        )
    })?;
    match value.get("format").and_then(|f| f.as_str()) {
        Some(f) if f == CHECKPOINT_FORMAT => {}
        Some(f) => return Err(format!("format {f:?}; expected {CHECKPOINT_FORMAT:?}")),
        None => return Err(format!("no \"format\": {CHECKPOINT_FORMAT:?} field")),
    }
    let mut value = value;
    match value.get("version").and_then(|v| v.as_u64()) {
        Some(v) if v == u64::from(CHECKPOINT_VERSION) => {}
        Some(2) => from_version_2(&mut value),
        Some(v) => {
            return Err(format!(
                "format version {v}; this quadcpg reads versions 2 and {CHECKPOINT_VERSION}"
            ));
        }
        None => return Err("no \"version\" field".into()),
    }
    // A campaign written before a knee on the ground was a fall by default said nothing when it
    // was not one: such a checkpoint resumes under the rule it started with.
    if let Some(sc) = value
        .pointer_mut("/state/campaign/scenarios")
        .and_then(|v| v.as_object_mut())
    {
        sc.entry("knee_is_fall")
            .or_insert(serde_json::Value::Bool(false));
    }
    let file: FileIn = match serde_path_to_error::deserialize(&value) {
        Ok(f) => f,
        Err(e) => return Err(crate::error::one_line(&locate(&value, e))),
    };
    let _ = (&file.format, file.version);
    // The checksum is over the state's bytes in the file (the last field, as `to_text` writes
    // it); only where those differ (the file was re-formatted, say) is the state serialised again
    // to compare.
    let as_written = raw_state(text).map(|raw| fnv1a_hex(raw.as_bytes()));
    if as_written.as_deref() != Some(file.checksum.as_str()) {
        let body = serde_json::to_string(&file.state).expect("a run state always serialises");
        let sum = fnv1a_hex(body.as_bytes());
        if sum != file.checksum {
            return Err(format!(
                "checksum mismatch (file says {}, content hashes to {sum}): it was modified or \
                 damaged",
                engine::model::printable(&file.checksum)
            ));
        }
    }
    check_finite(&file.state)?;
    file.state.check()?;
    Ok(file.state)
}

/// The solvers' fields of a version-2 checkpoint, which wrote them flat beside the rest of the
/// state: CMA-ES's, refinement's and random search's, each in the stage it belongs to.
const VERSION_2_SOLVERS: [(&str, &[&str]); 3] = [
    (
        "cma",
        &[
            "ipop",
            "cma_batches",
            "cma_evaluations",
            "cma_episodes",
            "cma_per_candidate",
            "generations",
            "curriculum",
        ],
    ),
    (
        "refine",
        &[
            "trust",
            "refine_batches",
            "refine_evaluations",
            "refine_episodes",
        ],
    ),
    (
        "random",
        &["random_batches", "random_evaluations", "random_episodes"],
    ),
];

/// Reads a version-2 checkpoint as version 3: the flat solver fields move into `solvers`, one
/// object per stage the campaign runs (refinement only when enabled, random search only when
/// the report runs it), each as that solver serialises itself. The checksum stays over the
/// state as written.
fn from_version_2(value: &mut serde_json::Value) {
    let campaign = value.pointer("/state/campaign");
    let flag = |path: &str| {
        campaign
            .and_then(|c| c.pointer(path))
            .and_then(serde_json::Value::as_bool)
            .unwrap_or(false)
    };
    let runs = [true, flag("/refine/enabled"), flag("/report/random_search")];
    let Some(state) = value.get_mut("state").and_then(|s| s.as_object_mut()) else {
        return;
    };
    let mut solvers = serde_json::Map::new();
    for ((stage, fields), runs) in VERSION_2_SOLVERS.iter().zip(runs) {
        let mut own = serde_json::Map::new();
        for f in *fields {
            if let Some(v) = state.remove(*f) {
                own.insert((*f).to_string(), v);
            }
        }
        if runs {
            solvers.insert((*stage).to_string(), serde_json::Value::Object(own));
        }
    }
    state.insert("solvers".into(), serde_json::Value::Object(solvers));
}

/// Refuses a state with a number that is not finite. A number out of an f32's range (a gain of
/// 3.5e38, say) reads as infinity, which JSON writes as null: such a state would not read back
/// (so its JSON value, read as a state, fails), and a NaN or infinite gain would reach every
/// episode of the resumed run; the error names the field (one line).
fn check_finite(state: &RunState) -> Result<(), String> {
    let written = serde_json::to_value(state).expect("a run state always serialises");
    match serde_path_to_error::deserialize::<_, RunState>(&written) {
        Ok(_) => Ok(()),
        Err(e) => {
            let wrapped = serde_json::json!({ "state": written });
            Err(crate::error::one_line(&format!(
                "a number that is not finite (out of range, say): {}",
                locate(&wrapped, e)
            )))
        }
    }
}

/// The text of the checkpoint's `state` field as written: everything after the top-level
/// `"state":` key (the last field, and the first of the file's fields to contain that key: the
/// format, version and checksum before it are plain strings and numbers) up to the closing brace.
fn raw_state(text: &str) -> Option<&str> {
    let start = text.find("\"state\":")? + "\"state\":".len();
    text.trim_end()
        .strip_suffix('}')
        .and_then(|t| t.get(start..))
}

/// Where a checkpoint failed to read. The state's three parts are flattened into one JSON object,
/// through which serde cannot follow the path; so each part is read alone, and the first that
/// fails names the field (`state.candidates[0].gains`, say).
fn locate(
    value: &serde_json::Value,
    whole: serde_path_to_error::Error<serde_json::Error>,
) -> String {
    fn part<T: serde::de::DeserializeOwned>(state: &serde_json::Value) -> Option<String> {
        serde_path_to_error::deserialize::<_, T>(state)
            .err()
            .map(|e| format!("field state.{}: {}", e.path(), e.inner()))
    }
    value
        .get("state")
        .and_then(|state| {
            part::<RunConfig>(state)
                .or_else(|| part::<SolverState>(state))
                .or_else(|| part::<Archive>(state))
        })
        .unwrap_or_else(|| format!("field {}: {}", whole.path(), whole.inner()))
}

/// Writes `bytes` to `path` atomically: a temporary file beside it, fsync, rename over `path`,
/// fsync of the directory.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let tmp = dir.join(format!(".{name}.tmp"));
    {
        let mut f = File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
    }
    fs::rename(&tmp, path)?;
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::campaign::file::Campaign;

    /// The file as serde writes the struct: what every checkpoint before this one was.
    #[derive(Serialize)]
    struct FileOut<'a> {
        format: &'a str,
        version: u32,
        checksum: String,
        state: &'a RunState,
    }
    use serde::Serialize;

    #[test]
    fn the_text_is_the_structs_serialisation_byte_for_byte_and_reads_back() {
        let c = Campaign::default();
        let prov = crate::campaign::rundir::provenance(&c, "cpu", "test");
        let state = RunState::new(c, None, prov).unwrap();
        let body = serde_json::to_string(&state).unwrap();
        let out = FileOut {
            format: CHECKPOINT_FORMAT,
            version: CHECKPOINT_VERSION,
            checksum: fnv1a_hex(body.as_bytes()),
            state: &state,
        };
        let text = to_text(&state);
        assert_eq!(text, format!("{}\n", serde_json::to_string(&out).unwrap()));
        assert_eq!(from_text(&text).unwrap(), state);
    }
}
