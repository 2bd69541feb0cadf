//! One [`Target`] per parser: its corpus (the repository's own files), its run, and the checks
//! that an accepted value holds only finite numbers.

use super::*;

// ---------------------------------------------------------------------------------------------
// Finiteness checks of accepted values.

/// Whether every float in a TOML value is finite.
fn toml_finite(v: &toml::Value) -> bool {
    match v {
        toml::Value::Float(f) => f.is_finite(),
        toml::Value::Array(a) => a.iter().all(toml_finite),
        toml::Value::Table(t) => t.values().all(toml_finite),
        _ => true,
    }
}

/// Whether every number of the gain table (gains, padding, schedule) is finite.
pub fn gains_finite(g: &Gains) -> bool {
    bytemuck::cast_slice::<Gains, f32>(std::slice::from_ref(g))
        .iter()
        .all(|v| v.is_finite())
}

/// Whether every value of the model is finite (through its TOML form, which keeps NaN).
pub fn model_finite(m: &Model) -> bool {
    toml::Value::try_from(m).is_ok_and(|v| toml_finite(&v))
}

/// Whether every vertex and the goal of a profile are finite.
pub fn profile_finite(p: &Profile) -> bool {
    p.goal_x.is_finite()
        && p.vertices
            .iter()
            .all(|v| v.x.is_finite() && v.z.is_finite())
}

/// Whether a work batch is finite: its gains and model, and it reads back as itself from its
/// JSON (JSON writes NaN and infinity as null, which would not read back).
pub fn work_finite(w: &WorkBatch) -> bool {
    w.gains.iter().all(gains_finite)
        && model_finite(w.base_model())
        && w.duration_s.is_finite()
        && serde_json::to_string(w)
            .ok()
            .and_then(|t| serde_json::from_str::<WorkBatch>(&t).ok())
            .is_some_and(|back| back == *w)
}

/// Whether a run state is finite: its checkpoint text reads back as the same state (a NaN or an
/// infinity is written as null and does not), and its model and pending batch are finite.
pub fn state_finite(s: &RunState) -> bool {
    model_finite(s.config.model.model())
        && s.pending.as_ref().is_none_or(work_finite)
        && checkpoint::from_text(&checkpoint::to_text(s)).is_ok_and(|back| back == *s)
}

/// Whether every number of a campaign is finite: through its TOML form, which keeps NaN, or
/// where TOML cannot hold it (an integer over i64's range), by reading its JSON back as itself.
pub fn campaign_finite(c: &Campaign) -> bool {
    match toml::Value::try_from(c) {
        Ok(v) => toml_finite(&v),
        Err(_) => serde_json::to_string(c)
            .ok()
            .and_then(|t| serde_json::from_str::<Campaign>(&t).ok())
            .is_some_and(|back| back == *c),
    }
}

// ---------------------------------------------------------------------------------------------
// The parsers.

/// The repo's root (the tests crate's parent).
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("the tests crate sits in the workspace")
        .to_path_buf()
}

/// The text of every file in `dir` (relative to the repo root) whose name ends in `ext` and
/// passes `keep`, sorted by name.
fn files(dir: &str, ext: &str, keep: impl Fn(&str) -> bool) -> Vec<String> {
    let Ok(entries) = std::fs::read_dir(repo_root().join(dir)) else {
        return Vec::new();
    };
    let mut paths: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.ends_with(ext) && keep(n))
        })
        .collect();
    paths.sort();
    paths
        .iter()
        .filter_map(|p| std::fs::read_to_string(p).ok())
        .collect()
}

/// The repo's gain tables (TOML): docs' tuned tables and the specialists'.
fn gain_files() -> Vec<String> {
    let mut v = files("docs", ".toml", |n| {
        !n.contains("model") && n != "book.toml"
    });
    v.extend(files("docs/specialists", ".toml", |_| true));
    v.push(toml::to_string(&Gains::default()).expect("gains serialise"));
    v.push(String::new());
    v
}

/// The repo's model files, the built-in models' TOML and a partial table.
fn model_files() -> Vec<String> {
    let mut v = files("docs", ".toml", |n| n.contains("model"));
    v.push(Model::default().to_toml_string());
    v.push(Model::before_ankle().to_toml_string());
    v.push("[knee_motor]\ndamping = 0.05\n\n[sim]\ndt = 0.0005\n".into());
    v.push(String::new());
    v
}

/// TOML text as JSON (the Python dict form); None when it does not parse.
fn toml_to_json(text: &str) -> Option<String> {
    let v: toml::Value = toml::from_str(text).ok()?;
    serde_json::to_string(&v).ok()
}

/// The terrain SPECs the docs and tests use.
pub const TERRAIN_SPECS: &[&str] = &[
    "flat",
    "slope:12",
    "slope:-20",
    "step:0.03",
    "step:-0.03",
    "drop:0.05",
    "bumps:0.03",
    "rough:7:0.02",
    "course",
    "random:7",
    "random:7:0.5",
    "random:0:1",
    "slope:12+step:0.03",
    "flat+bumps:0.02+drop:0.04",
];

/// The campaign files: the presets and the test fixture.
fn campaign_files() -> Vec<String> {
    let mut v = files("optimizer/src/campaign/presets", ".toml", |_| true);
    v.extend(files("optimizer/tests/fixtures", ".toml", |_| true));
    v.push(String::new());
    v
}

/// The tiny campaign (the checkpoint fixture's) the checkpoint and work-batch corpora come from.
fn tiny_campaign() -> Campaign {
    let text = std::fs::read_to_string(repo_root().join("optimizer/tests/fixtures/codesign.toml"))
        .expect("the checkpoint fixture's campaign is in the repo");
    Campaign::from_toml(&text).expect("the fixture campaign is valid")
}

/// A fresh run state of a campaign, with a fixed provenance.
fn fresh_state(c: Campaign) -> Result<RunState, optimizer::OptimizerError> {
    let provenance = optimizer::rundir::provenance(&c, "cpu", "fuzz");
    RunState::new(c, None, provenance)
}

/// The checkpoints: the fixtures, and the tiny campaign's fresh and asked states.
fn checkpoint_files() -> Vec<String> {
    let mut v = files("optimizer/tests/fixtures", ".json", |_| true);
    let mut s = fresh_state(tiny_campaign()).expect("the tiny campaign starts");
    v.push(checkpoint::to_text(&s));
    if s.ask().is_ok() {
        v.push(checkpoint::to_text(&s));
    }
    v
}

/// Work batches as JSON: the tiny campaign's first and the fixture checkpoint's pending one.
fn work_files() -> Vec<String> {
    let mut v = Vec::new();
    let mut s = fresh_state(tiny_campaign()).expect("the tiny campaign starts");
    if let Ok(Some(w)) = s.ask() {
        v.push(serde_json::to_string(&w).expect("a batch serialises"));
    }
    for text in files("optimizer/tests/fixtures", ".json", |_| true) {
        if let Some(w) = checkpoint::from_text(&text).ok().and_then(|s| s.pending) {
            v.push(serde_json::to_string(&w).expect("a batch serialises"));
        }
    }
    v
}

/// Model TOML as `--model FILE` reads it: the syntax check (which must be one line too), then
/// [`Model::from_toml_str`].
fn run_model_toml(text: &str) -> Verdict {
    if let Some(e) = engine::inputs::toml_syntax_error(text)
        && e.contains('\n')
    {
        return Verdict::rejected(e);
    }
    match Model::from_toml_str(text) {
        Ok(m) => Verdict::Accepted {
            finite: model_finite(&m),
        },
        Err(e) => Verdict::rejected(engine::inputs::field_message(&e)),
    }
}

/// A model from JSON, as Python's `model=` dict reads it.
fn run_model_json(text: &str) -> Verdict {
    match engine::inputs::model_from_json("model", text) {
        Ok(m) => Verdict::Accepted {
            finite: model_finite(&m),
        },
        Err(e) => Verdict::rejected(e),
    }
}

/// A gain table from TOML or JSON.
fn run_gains(text: &str, json: bool) -> Verdict {
    match Gains::parse(text, json) {
        Ok(g) => Verdict::Accepted {
            finite: gains_finite(&g),
        },
        Err(e) => Verdict::rejected(engine::inputs::field_message(&e)),
    }
}

/// A campaign file, then a run state made of it, then its first work batch (validation happens
/// in all three).
fn run_campaign(text: &str) -> Verdict {
    let c = match Campaign::from_toml(text) {
        Ok(c) => c,
        Err(e) => return Verdict::rejected(e),
    };
    let finite = campaign_finite(&c);
    let mut s = match fresh_state(c) {
        Ok(s) => s,
        Err(e) => return Verdict::rejected(e),
    };
    match s.ask() {
        Ok(w) => Verdict::Accepted {
            finite: finite && w.as_ref().is_none_or(work_finite),
        },
        Err(e) => Verdict::rejected(e),
    }
}

/// A terrain SPEC, as one profile and as a batch of three instances.
fn run_terrain_spec(text: &str) -> Verdict {
    let one = match Profile::from_spec(text) {
        Ok(p) => p,
        Err(e) => return Verdict::rejected(e),
    };
    match BatchTerrains::from_spec(text, 3) {
        Ok(b) => Verdict::Accepted {
            finite: profile_finite(&one) && b.profiles.iter().all(profile_finite),
        },
        Err(e) => Verdict::rejected(e),
    }
}

/// A terrain profile from JSON.
fn run_terrain_json(text: &str) -> Verdict {
    match Profile::from_json(text) {
        Ok(p) => Verdict::Accepted {
            finite: profile_finite(&p),
        },
        Err(e) => Verdict::rejected(e),
    }
}

/// A checkpoint's text.
fn run_checkpoint(text: &str) -> Verdict {
    match checkpoint::from_text(text) {
        Ok(s) => Verdict::Accepted {
            finite: state_finite(&s),
        },
        Err(e) => Verdict::rejected(e),
    }
}

/// `text` with its checkpoint checksum rewritten to match its state, so that mutations reach past
/// the checksum into the state's own checks (an edited checkpoint whose sum was fixed by hand).
pub fn resum_checkpoint(text: &str) -> String {
    let key = "\"checksum\":\"";
    let Some(at) = text.find(key).map(|i| i + key.len()) else {
        return text.to_string();
    };
    let Some(len) = text[at..].find('"') else {
        return text.to_string();
    };
    let Some(start) = text.find("\"state\":").map(|i| i + "\"state\":".len()) else {
        return text.to_string();
    };
    let Some(raw) = text
        .trim_end()
        .strip_suffix('}')
        .and_then(|t| t.get(start..))
    else {
        return text.to_string();
    };
    let sum = optimizer::scenario::fnv1a_hex(raw.as_bytes());
    format!("{}{sum}{}", &text[..at], &text[at + len..])
}

/// A checkpoint's text with its checksum made to match ([`resum_checkpoint`]).
fn run_checkpoint_state(text: &str) -> Verdict {
    run_checkpoint(&resum_checkpoint(text))
}

/// A work batch's JSON, as Python's `WorkBatch.from_json` reads it.
fn run_work_batch(text: &str) -> Verdict {
    match serde_json::from_str::<WorkBatch>(text) {
        Ok(w) => Verdict::Accepted {
            finite: work_finite(&w),
        },
        Err(e) => Verdict::rejected(format!(
            "work batch: not valid JSON: {}",
            engine::inputs::one_line(&e.to_string())
        )),
    }
}

/// A push `DV[@T]` as `--push` reads it, then checked against the built-in model over a 10 s
/// episode.
fn run_push(text: &str) -> Verdict {
    let spec = match engine::inputs::disturbances(None, None, Some(text), "--push") {
        Ok(s) => s,
        Err(e) => return Verdict::rejected(e),
    };
    if let Err(e) = spec.check(
        &Model::default(),
        10.0,
        ["--friction", "--payload", "--push"],
    ) {
        return Verdict::rejected(engine::inputs::field_message(&e));
    }
    let p = spec.push.expect("a push was given");
    Verdict::Accepted {
        finite: p.dv.is_finite() && p.at.is_none_or(f32::is_finite) && p.duration.is_finite(),
    }
}

/// A reflex list.
fn run_reflexes(text: &str) -> Verdict {
    match engine::inputs::reflexes("--reflexes", text) {
        Ok(bits) => Verdict::Accepted {
            finite: bits <= engine::controller::REFLEX_ALL,
        },
        Err(e) => Verdict::rejected(e),
    }
}

/// Every target, with its corpus read from the repo.
pub fn targets() -> Vec<Target> {
    let gains = gain_files();
    let gains_json: Vec<String> = gains.iter().filter_map(|t| toml_to_json(t)).collect();
    let models = model_files();
    let models_json: Vec<String> = models.iter().filter_map(|t| toml_to_json(t)).collect();
    let specs: Vec<String> = TERRAIN_SPECS.iter().map(|s| s.to_string()).collect();
    let profiles: Vec<String> = TERRAIN_SPECS
        .iter()
        .filter_map(|s| Profile::from_spec(s).ok().map(|p| p.to_json()))
        .collect();
    let checkpoints = checkpoint_files();
    vec![
        Target {
            name: "model-toml",
            corpus: models,
            run: run_model_toml,
        },
        Target {
            name: "model-json",
            corpus: models_json,
            run: run_model_json,
        },
        Target {
            name: "gains-toml",
            corpus: gains,
            run: |t| run_gains(t, false),
        },
        Target {
            name: "gains-json",
            corpus: gains_json,
            run: |t| run_gains(t, true),
        },
        Target {
            name: "campaign",
            corpus: campaign_files(),
            run: run_campaign,
        },
        Target {
            name: "terrain-spec",
            corpus: specs,
            run: run_terrain_spec,
        },
        Target {
            name: "terrain-json",
            corpus: profiles,
            run: run_terrain_json,
        },
        Target {
            name: "checkpoint",
            corpus: checkpoints.clone(),
            run: run_checkpoint,
        },
        Target {
            name: "checkpoint-state",
            corpus: checkpoints,
            run: run_checkpoint_state,
        },
        Target {
            name: "work-batch",
            corpus: work_files(),
            run: run_work_batch,
        },
        Target {
            name: "push",
            corpus: ["0.5", "-0.8@2.5", "1@0", "0", "-1.5@10", " 0.25 @ 3 "]
                .map(String::from)
                .to_vec(),
            run: run_push,
        },
        Target {
            name: "reflexes",
            corpus: [
                "none",
                "all",
                "tsr,vsr",
                "tsr,vsr,tr,er,fr",
                "",
                "tr",
                " er , fr ",
            ]
            .map(String::from)
            .to_vec(),
            run: run_reflexes,
        },
    ]
}

/// The target named `name`.
pub fn target(name: &str) -> Option<Target> {
    targets().into_iter().find(|t| t.name == name)
}
