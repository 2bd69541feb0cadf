//! Reading and checking the user's inputs (model, gains, reflexes, initial state, terrain,
//! backend, duration) into engine values. Every failure is bad input naming the file, field or
//! flag; nothing here writes anything.

use std::path::Path;

use engine::controller::parse_reflexes;
use engine::model::COORDINATE_NAMES;
use engine::state::NCONTACTS;
use engine::terrains::{BatchTerrains, TerrainSet};
use engine::{
    Backend, CpuBackend, EpisodeSetup, Gains, InstanceParams, Model, ModelConsts, ModelError, NDOF,
    State,
};

use crate::args::BackendChoice;
use crate::error::{CliResult, bad, one_line};
use crate::output::{note, read_input};
use engine::starts::Start;

/// `field: message`, or just the message when the error names no field.
fn field_message(e: &ModelError) -> String {
    let field = e.field.trim();
    if field.is_empty() || field == "." {
        one_line(&e.message)
    } else {
        format!("{field}: {}", one_line(&e.message))
    }
}

/// A TOML syntax error in `text` with its line number, if any (the engine's parser reports the
/// message only).
fn toml_syntax_error(text: &str) -> Option<String> {
    let e = text.parse::<toml::Table>().err()?;
    let message = one_line(e.message());
    Some(match e.span() {
        Some(span) => {
            let end = span.start.min(text.len());
            let line = text.as_bytes()[..end]
                .iter()
                .filter(|&&b| b == b'\n')
                .count()
                + 1;
            format!("line {line}: {message}")
        }
        None => message,
    })
}

/// The model: the built-in one or `--model FILE`, with `--dt` overriding `sim.dt`. The override
/// goes into the file's table before it is checked, so that a file that is only unstable at its
/// own dt is accepted with a smaller `--dt`, and an error names the file and the flag.
pub fn load_model(path: Option<&Path>, dt: Option<f32>) -> CliResult<Model> {
    let with_dt = dt.map_or(String::new(), |dt| format!(" (with --dt {dt})"));
    let Some(p) = path else {
        let mut model = Model::default();
        if let Some(dt) = dt {
            model.sim.dt = dt;
            model
                .validate()
                .map_err(|e| bad(format!("--dt {dt}: {}", field_message(&e))))?;
        }
        return Ok(model);
    };
    let text = read_input("--model", p)?;
    let shown = p.display();
    if let Some(e) = toml_syntax_error(&text) {
        return Err(bad(format!(
            "{shown}: {e} (expected a TOML model; `quadcpg model --toml` prints a template)"
        )));
    }
    let text = match dt {
        Some(dt) => override_dt(&text, dt),
        None => text,
    };
    Model::from_toml_str(&text).map_err(|e| bad(format!("{shown}{with_dt}: {}", field_message(&e))))
}

/// The TOML model text with `sim.dt` set to `dt` (unchanged if `sim` is not a table: the
/// model's own parser then reports it).
fn override_dt(text: &str, dt: f32) -> String {
    let Ok(mut table) = text.parse::<toml::Table>() else {
        return text.to_string();
    };
    let sim = table
        .entry("sim")
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    let Some(sim) = sim.as_table_mut() else {
        return text.to_string();
    };
    sim.insert("dt".into(), toml::Value::Float(f64::from(dt)));
    toml::to_string(&table).unwrap_or_else(|_| text.to_string())
}

/// The gain table: Table 1 or `--gains FILE` (JSON if it ends in `.json`, else TOML).
pub fn load_gains(path: Option<&Path>) -> CliResult<Gains> {
    let Some(p) = path else {
        return Ok(Gains::default());
    };
    let text = read_input("--gains", p)?;
    let shown = p.display();
    let json = p
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("json"));
    let syntax = if json { None } else { toml_syntax_error(&text) };
    if let Some(e) = syntax {
        return Err(bad(format!(
            "{shown}: {e} (expected a TOML gain table; name the file .json for JSON)"
        )));
    }
    Gains::parse(&text, json).map_err(|e| bad(format!("{shown}: {}", field_message(&e))))
}

/// `--reflexes LIST` as reflex bits.
pub fn parse_reflex_flag(list: &str) -> CliResult<u32> {
    parse_reflexes(list).map_err(|m| bad(format!("--reflexes {list:?}: {m}")))
}

/// `--init-state FILE`: `{"q": [11 numbers], "qd": [11 numbers]}` in the coordinate order
/// (`qd` optional, zero). Every value must be finite and within the model's `sim.blowup`.
pub fn load_init_state(path: &Path, model: &Model) -> CliResult<State> {
    let text = read_input("--init-state", path)?;
    let shown = path.display().to_string();
    let expected = format!(
        "expected {{\"q\": [{NDOF} numbers], \"qd\": [{NDOF} numbers]}} in the order {}",
        COORDINATE_NAMES.join(", ")
    );
    let value: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| bad(format!("{shown}: not valid JSON ({e}); {expected}")))?;
    let Some(obj) = value.as_object() else {
        return Err(bad(format!("{shown}: not a JSON object; {expected}")));
    };
    if let Some(key) = obj.keys().find(|k| *k != "q" && *k != "qd") {
        return Err(bad(format!(
            "{shown}: unknown key {key:?}; expected only \"q\" and \"qd\""
        )));
    }
    let read = |key: &str| -> CliResult<Option<[f32; NDOF]>> {
        let Some(v) = obj.get(key) else {
            return Ok(None);
        };
        let Some(items) = v.as_array() else {
            return Err(bad(format!(
                "{shown}: {key}: expected an array of {NDOF} numbers ({}), got {v}",
                COORDINATE_NAMES.join(", ")
            )));
        };
        if items.len() != NDOF {
            return Err(bad(format!(
                "{shown}: {key}: expected {NDOF} numbers ({}), got {}",
                COORDINATE_NAMES.join(", "),
                items.len()
            )));
        }
        let mut out = [0.0f32; NDOF];
        for (i, item) in items.iter().enumerate() {
            let name = COORDINATE_NAMES[i];
            let x = item.as_f64().ok_or_else(|| {
                bad(format!(
                    "{shown}: {key}[{i}] ({name}): expected a number, got {item}"
                ))
            })?;
            let x32 = x as f32;
            if !x32.is_finite() {
                return Err(bad(format!(
                    "{shown}: {key}[{i}] ({name}): {x} is not a finite 32-bit number"
                )));
            }
            if x32.abs() > model.sim.blowup {
                return Err(bad(format!(
                    "{shown}: {key}[{i}] ({name}): |{x}| is beyond the model's sim.blowup = {}",
                    model.sim.blowup
                )));
            }
            out[i] = x32;
        }
        Ok(Some(out))
    };
    let q = read("q")?.ok_or_else(|| bad(format!("{shown}: q: missing; {expected}")))?;
    let qd = read("qd")?.unwrap_or([0.0; NDOF]);
    Ok(State {
        q,
        qd,
        slip: [0.0; NCONTACTS],
        time: 0.0,
        status: 0,
        contacts: 0,
        steps: 0,
    })
}

/// The terrains of a batch (see [`BatchTerrains`]).
pub type Terrains = BatchTerrains;

/// Builds the terrains for `n` instances from `--terrain SPEC` (given with `flag`).
pub fn build_terrains(flag: &str, spec: &str, n: usize) -> CliResult<Terrains> {
    BatchTerrains::from_spec(spec, n).map_err(|e| bad(format!("{flag}: {e}")))
}

/// Checks `--backend`: `gpu` needs a GPU adapter (bad input when there is none); `cpu` and
/// `auto` always pass (`auto` falls back to the CPU in [`start_backend`]).
pub fn check_backend(choice: BackendChoice) -> CliResult<()> {
    match choice {
        BackendChoice::Gpu => kernels::probe_adapter()
            .map(|_| ())
            .map_err(|why| bad(format!("--backend gpu: no GPU adapter found: {why}"))),
        BackendChoice::Cpu | BackendChoice::Auto => Ok(()),
    }
}

/// The backend to run on, once every input is checked, and how many CPU threads it uses: `gpu`
/// the GPU backend (one host thread drives it); `cpu` the CPU backend (with `--threads`, its
/// own pool); `auto` the GPU when an adapter exists, else the CPU, saying so in one line on
/// stderr.
pub fn start_backend(
    choice: BackendChoice,
    threads: Option<u64>,
) -> CliResult<(Box<dyn Backend>, usize)> {
    check_backend(choice)?;
    if choice != BackendChoice::Cpu {
        match kernels::GpuBackend::new() {
            // `auto` takes a real GPU only: on a software adapter (Mesa's llvmpipe, say) the
            // rayon CPU backend is faster and is the reference, so `auto` stays on the CPU.
            Ok(gpu) if choice == BackendChoice::Auto && gpu.is_software() => {
                note(&format!(
                    "--backend auto: the only GPU adapter is a software one ({}), so this runs on the CPU; --backend gpu uses it anyway",
                    gpu.adapter()
                ));
            }
            Ok(gpu) => return Ok((Box::new(gpu), 1)),
            Err(e) if choice == BackendChoice::Gpu => {
                return Err(match e {
                    engine::BackendError::Unavailable(_, why) => {
                        bad(format!("--backend gpu: no GPU adapter found: {why}"))
                    }
                    e => anyhow::Error::new(e)
                        .context("starting the GPU backend")
                        .into(),
                });
            }
            Err(e) => {
                let why = match e {
                    engine::BackendError::Unavailable(_, why) => why,
                    e => e.to_string(),
                };
                note(&format!(
                    "--backend auto: no usable GPU ({}), so this runs on the CPU",
                    one_line(&why)
                ));
            }
        }
    }
    let (backend, threads) = start_cpu(threads, auto_simd()?)?;
    Ok((Box::new(backend), threads))
}

/// The CPU backend on `threads` threads (default: all cores) stepping `lanes` instances side by
/// side; returns it with its thread count.
pub fn start_cpu(threads: Option<u64>, lanes: engine::LaneWidth) -> CliResult<(CpuBackend, usize)> {
    let backend = match threads {
        Some(n) => CpuBackend::with_threads(n as usize).map_err(anyhow::Error::new)?,
        None => CpuBackend::new(),
    };
    let threads = threads.map_or_else(rayon::current_num_threads, |n| n as usize);
    Ok((backend.with_lanes(lanes), threads))
}

/// `--simd auto`'s path: `QUADCPG_SIMD`'s where it is set (an error where it names no path this
/// CPU runs), else the one this machine runs fastest, timed once per process.
pub fn auto_simd() -> CliResult<engine::LaneWidth> {
    if let Some(w) = engine::simd_pick::simd_from_env().map_err(bad)? {
        return Ok(w);
    }
    Ok(engine::LaneWidth::auto())
}

/// Parses `--simd`: `auto`, `none` (the scalar path), or `sse2`, `avx2`, `avx512` that this CPU
/// runs.
pub fn parse_simd(text: &str) -> CliResult<engine::LaneWidth> {
    match engine::simd_pick::parse_simd("--simd ", text).map_err(bad)? {
        Some(w) => Ok(w),
        None => auto_simd(),
    }
}

/// round(duration / dt) steps, at least one, fitting a u32.
pub fn steps_for(duration: f32, dt: f32) -> CliResult<u32> {
    let steps = engine::step::steps_in(f64::from(duration), f64::from(dt));
    if steps < 1.0 {
        return Err(bad(format!(
            "--duration {duration}: shorter than one time step (dt = {dt} s)"
        )));
    }
    if steps > f64::from(u32::MAX) {
        return Err(bad(format!(
            "--duration {duration}: {steps} steps of dt = {dt} s is more than {} steps",
            u32::MAX
        )));
    }
    Ok(steps as u32)
}

/// The disturbances of `--friction`, `--payload` and `--push DV[@T]`, parsed (checked against the
/// model and the duration by [`engine::disturbance::DisturbanceSpec::check`]).
pub fn parse_disturbances(
    friction: Option<f32>,
    payload: Option<f32>,
    push: Option<&str>,
) -> CliResult<engine::disturbance::DisturbanceSpec> {
    let push = push
        .map(engine::disturbance::PushSpec::parse)
        .transpose()
        .map_err(|m| crate::error::bad(format!("--push {m}")))?;
    Ok(engine::disturbance::DisturbanceSpec {
        friction,
        payload,
        push,
    })
}

/// The episode setups of a batch: instance i standing at `starts[i]` on its terrain, with the
/// shared parameters and gains; `init` replaces every instance's mechanical state.
pub fn build_setups(
    c: &ModelConsts,
    terrains: &Terrains,
    set: &TerrainSet,
    base: InstanceParams,
    gains: Gains,
    starts: &[Start],
    init: Option<&State>,
) -> Vec<EpisodeSetup> {
    let mut setups = engine::episode::standing_setups(c, set, base, gains, starts, |i| {
        terrains.index_of(i) as u32
    });
    if let Some(state) = init {
        for setup in &mut setups {
            setup.state = *state;
        }
    }
    setups
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_random_spec_gives_each_instance_the_next_seed() {
        let t = build_terrains("--terrain", "random:5:0.3", 3).unwrap();
        assert!(t.per_instance);
        let names: Vec<_> = t.profiles.iter().map(|p| p.name.as_str()).collect();
        assert_eq!(names, ["random:5:0.3", "random:6:0.3", "random:7:0.3"]);
        assert_eq!(
            t.profiles[2],
            engine::terrains::Profile::from_spec("random:7:0.3").unwrap(),
            "instance 2's terrain is exactly what the spec random:7:0.3 builds"
        );
    }

    #[test]
    fn other_specs_are_shared_by_every_instance() {
        let t = build_terrains("--terrain", "step:0.03", 4).unwrap();
        assert!(!t.per_instance);
        assert_eq!(t.profiles.len(), 1);
        assert_eq!(t.index_of(3), 0);
        let t = build_terrains("--terrain", "random:5+flat", 4).unwrap();
        assert_eq!(t.profiles.len(), 1);
    }

    #[test]
    fn a_random_seed_that_would_overflow_is_bad_input() {
        let spec = format!("random:{}", u64::MAX);
        assert!(build_terrains("--terrain", &spec, 2).is_err());
        assert!(build_terrains("--terrain", &spec, 1).is_ok());
    }

    #[test]
    fn toml_syntax_errors_name_the_line() {
        let e = toml_syntax_error("[trunk]\nmass = = 3\n").unwrap();
        assert!(e.starts_with("line 2:"), "{e}");
        assert!(toml_syntax_error("[trunk]\nmass = 3\n").is_none());
    }

    #[test]
    fn dt_overrides_the_file_before_it_is_checked() {
        let text = "[sim]\ndt = 0.002\n[contact]\nstiffness = 1e6\n";
        assert!(Model::from_toml_str(text).is_err());
        let m = Model::from_toml_str(&override_dt(text, 1e-4)).unwrap();
        assert_eq!(m.sim.dt, 1e-4);
        assert_eq!(m.contact.stiffness, 1e6);
        let m = Model::from_toml_str(&override_dt("[trunk]\nmass = 3.0\n", 2e-4)).unwrap();
        assert_eq!((m.sim.dt, m.trunk.mass), (2e-4, 3.0));
    }

    #[test]
    fn steps_are_the_rounded_ratio() {
        assert_eq!(steps_for(1.0, 5e-4).unwrap(), 2000);
        assert_eq!(steps_for(0.1, 5e-4).unwrap(), 200);
        assert!(steps_for(1e-5, 5e-4).is_err());
    }
}
