//! The user's inputs, read and checked into engine values for every front end: the model, the
//! gains, the reflexes, an initial state, the terrains, the lane path, a duration's step count,
//! the controller and the disturbances.
//!
//! Every failure is a [`BadInput`]: one line that names the file, field or argument, and says
//! what was expected. `what` is the argument as the front end spells it (`--gains` on the
//! command line, `gains` in Python), so both report the same line but for that name. Nothing
//! here writes anything.

use std::path::Path;

use crate::controller::parse_reflexes;
use crate::disturbance::{DisturbanceSpec, PushSpec};
use crate::gains::Gains;
use crate::lanes::LaneWidth;
use crate::model::{COORDINATE_NAMES, Model, ModelError, NDOF};
use crate::simd_pick;
use crate::state::{ControllerKind, NCONTACTS, State};
use terrains::BatchTerrains;

/// Bad input: one line saying what was wrong, where, and what was expected. The command line
/// exits 2 with it; Python raises `ValueError`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BadInput(pub String);

impl std::fmt::Display for BadInput {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for BadInput {}

/// This module's result.
pub type InputResult<T> = Result<T, BadInput>;

fn bad(m: impl Into<String>) -> BadInput {
    BadInput(m.into())
}

pub use crate::model::one_line;

/// `field: message`, or the message alone when the error names no field.
pub fn field_message(e: &ModelError) -> String {
    let field = e.field.trim();
    if field.is_empty() || field == "." {
        one_line(&e.message)
    } else {
        format!("{field}: {}", one_line(&e.message))
    }
}

/// The text of the file `path` given as `what`.
pub fn read_file(what: &str, path: &Path) -> InputResult<String> {
    std::fs::read_to_string(path).map_err(|e| {
        bad(format!(
            "{what} {}: cannot read the file: {e}",
            path.display()
        ))
    })
}

/// A TOML syntax error in `text` with its line number, if any (the model's parser reports the
/// message only).
pub fn toml_syntax_error(text: &str) -> Option<String> {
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

/// A time step that overrides the model's `sim.dt`, with the argument that gave it.
#[derive(Clone, Copy, Debug)]
pub struct DtOverride<'a> {
    /// The argument, as the front end spells it (`--dt`).
    pub what: &'a str,
    /// s.
    pub dt: f32,
}

/// The model: the built-in one, or the TOML file `path` (given as `what`), with `dt`
/// overriding `sim.dt`. The override goes into the file's table before it is checked, so that
/// a file that is only unstable at its own dt is accepted with a smaller dt, and an error names
/// the file and the override.
pub fn load_model(what: &str, path: Option<&Path>, dt: Option<DtOverride>) -> InputResult<Model> {
    let Some(p) = path else {
        let mut model = Model::default();
        if let Some(o) = dt {
            model.sim.dt = o.dt;
            model
                .validate()
                .map_err(|e| bad(format!("{} {}: {}", o.what, o.dt, field_message(&e))))?;
        }
        return Ok(model);
    };
    let text = read_file(what, p)?;
    let shown = p.display();
    if let Some(e) = toml_syntax_error(&text) {
        return Err(bad(format!(
            "{shown}: {e} (expected a TOML model; `quadcpg model --toml` prints a template)"
        )));
    }
    let with_dt = dt.map_or(String::new(), |o| format!(" (with {} {})", o.what, o.dt));
    let text = match dt {
        Some(o) => override_dt(&text, o.dt),
        None => text,
    };
    Model::from_toml_str(&text).map_err(|e| bad(format!("{shown}{with_dt}: {}", field_message(&e))))
}

/// The model from JSON text of its TOML tables (Python's dict form), given as `what`.
pub fn model_from_json(what: &str, json: &str) -> InputResult<Model> {
    let value: toml::Value = serde_json::from_str(json)
        .map_err(|e| bad(format!("{what}: {}", one_line(&e.to_string()))))?;
    let text = toml::to_string(&value)
        .map_err(|e| bad(format!("{what}: {}", one_line(&e.to_string()))))?;
    Model::from_toml_str(&text).map_err(|e| bad(format!("{what}: {}", field_message(&e))))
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

/// The gain table: Table 1, or the file `path` given as `what` (JSON if it ends in `.json`,
/// else TOML).
pub fn load_gains(what: &str, path: Option<&Path>) -> InputResult<Gains> {
    let Some(p) = path else {
        return Ok(Gains::default());
    };
    let text = read_file(what, p)?;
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

/// Refuses a table with a gain schedule or a blend for `tool`, which runs no sensed robot
/// (`why`): either would be ignored, so the table is refused, naming its first scheduled Δ or
/// blend word.
pub fn without_schedule(what: &str, g: &Gains, tool: &str, why: &str) -> InputResult<()> {
    let refuse = |field: String, section: &str| {
        Err(bad(format!(
            "{what}: {field}: {tool} cannot use a [{section}]: {why}; give it a table without one"
        )))
    };
    if let Some((gain, signal, _)) = g.schedule.deltas().next() {
        return refuse(format!("schedule.{gain}.{signal}"), "schedule");
    }
    if let Some(word) = crate::param::blend_words(&g.blend).next() {
        return refuse(word.to_string(), "blend");
    }
    Ok(())
}

/// A gain table from JSON text (Python's dict form), given as `what`.
pub fn gains_from_json(what: &str, json: &str) -> InputResult<Gains> {
    Gains::parse(json, true).map_err(|e| bad(format!("{what}: {}", field_message(&e))))
}

/// A reflex list (`all`, `none` or names joined by commas), given as `what`, as reflex bits.
pub fn reflexes(what: &str, list: &str) -> InputResult<u32> {
    parse_reflexes(list).map_err(|m| bad(format!("{what} {list:?}: {}", one_line(&m))))
}

/// A controller by name: `cpg`, `stand` or `none`.
pub fn controller(what: &str, name: &str) -> InputResult<ControllerKind> {
    match name {
        "cpg" => Ok(ControllerKind::Cpg),
        "stand" => Ok(ControllerKind::Stand),
        "none" => Ok(ControllerKind::None),
        other => Err(bad(format!(
            "{what} {other:?}: expected cpg, stand or none"
        ))),
    }
}

/// An initial state from the JSON file `path` (given as `what`): `{"q": [11 numbers], "qd":
/// [11 numbers]}` in the coordinate order (`qd` optional, zero). Every value must be finite and
/// within the model's `sim.blowup`.
pub fn load_init_state(what: &str, path: &Path, model: &Model) -> InputResult<State> {
    let text = read_file(what, path)?;
    let shown = path.display().to_string();
    let order = COORDINATE_NAMES.join(", ");
    let expected = format!(
        "expected {{\"q\": [{NDOF} numbers], \"qd\": [{NDOF} numbers]}} in the order {order}"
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
    let read = |key: &str| -> InputResult<Option<[f32; NDOF]>> {
        let Some(v) = obj.get(key) else {
            return Ok(None);
        };
        let Some(items) = v.as_array() else {
            return Err(bad(format!(
                "{shown}: {key}: expected an array of {NDOF} numbers ({order}), got {v}"
            )));
        };
        if items.len() != NDOF {
            return Err(bad(format!(
                "{shown}: {key}: expected {NDOF} numbers ({order}), got {}",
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

/// The terrains of `n` instances from the spec given as `what` (see [`BatchTerrains`]), each
/// checked against `model`'s leg ([`terrain_fits_leg`]).
pub fn terrains(what: &str, spec: &str, n: usize, model: &Model) -> InputResult<BatchTerrains> {
    let t = BatchTerrains::from_spec(spec, n).map_err(|e| bad(format!("{what}: {e}")))?;
    for p in &t.profiles {
        terrain_fits_leg(what, p, model)?;
    }
    Ok(t)
}

/// Refuses ground that rises or falls by more than the model's leg (thigh + shank) within a
/// leg's length of run: a face no foot can reach from the ground below it, so no gait's result
/// on it means anything.
pub fn terrain_fits_leg(what: &str, profile: &terrains::Profile, model: &Model) -> InputResult<()> {
    let leg = model.leg.thigh_length + model.leg.shank_length;
    let rise = profile.largest_rise(leg);
    if rise > leg {
        return Err(bad(format!(
            "{what}: terrain {}: rises or falls {rise} m within {leg} m of ground, more than the model's leg (thigh + shank, {leg} m); expected heights up to the leg's length",
            profile.name
        )));
    }
    Ok(())
}

/// The lane path of `auto`: `QUADCPG_SIMD`'s where it is set (bad input where it names no path
/// this CPU runs), else the one this machine runs fastest, timed once per process.
pub fn auto_lane_width() -> InputResult<LaneWidth> {
    match simd_pick::simd_from_env().map_err(bad)? {
        Some(w) => Ok(w),
        None => Ok(LaneWidth::auto()),
    }
}

/// The lane path given as `what`: `auto` (see [`auto_lane_width`]), `none` (the scalar path),
/// or `sse2`, `avx2`, `avx512` that this CPU runs.
pub fn lane_width(what: &str, text: &str) -> InputResult<LaneWidth> {
    match simd_pick::parse_simd(&format!("{what} "), text).map_err(bad)? {
        Some(w) => Ok(w),
        None => auto_lane_width(),
    }
}

/// round(duration / dt) steps of the duration given as `what`: at least one, fitting a u32.
pub fn steps_for<D>(what: &str, duration: D, dt: f32) -> InputResult<u32>
where
    D: Into<f64> + Copy + std::fmt::Display,
{
    let steps = crate::step::steps_in(duration.into(), f64::from(dt));
    if steps.is_nan() || steps < 1.0 {
        return Err(bad(format!(
            "{what} {duration}: shorter than one time step (dt = {dt} s)"
        )));
    }
    if steps > f64::from(u32::MAX) {
        return Err(bad(format!(
            "{what} {duration}: {steps} steps of dt = {dt} s is more than {} steps",
            u32::MAX
        )));
    }
    Ok(steps as u32)
}

/// The disturbances: a friction coefficient, a payload and a push `DV[@T]` given as
/// `push_what`, parsed (checked against the model and the duration by
/// [`DisturbanceSpec::check`]).
pub fn disturbances(
    friction: Option<f32>,
    payload: Option<f32>,
    push: Option<&str>,
    push_what: &str,
) -> InputResult<DisturbanceSpec> {
    let push = push
        .map(PushSpec::parse)
        .transpose()
        .map_err(|m| bad(format!("{push_what} {m}")))?;
    Ok(DisturbanceSpec {
        friction,
        payload,
        push,
    })
}

/// A count given as `what` that must be at least one (`unit` names what is counted, if
/// anything).
pub fn at_least_one(what: &str, n: usize, unit: &str) -> InputResult<usize> {
    if n == 0 {
        let unit = if unit.is_empty() {
            String::new()
        } else {
            format!(" {unit}")
        };
        return Err(bad(format!("{what}: expected at least 1{unit}")));
    }
    Ok(n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_random_spec_gives_each_instance_the_next_seed() {
        let t = terrains("--terrain", "random:5:0.3", 3, &Model::default()).unwrap();
        assert!(t.per_instance);
        let names: Vec<_> = t.profiles.iter().map(|p| p.name.as_str()).collect();
        assert_eq!(names, ["random:5:0.3", "random:6:0.3", "random:7:0.3"]);
        assert_eq!(
            t.profiles[2],
            terrains::Profile::from_spec("random:7:0.3").unwrap(),
            "instance 2's terrain is exactly what the spec random:7:0.3 builds"
        );
    }

    #[test]
    fn other_specs_are_shared_by_every_instance() {
        let t = terrains("--terrain", "step:0.03", 4, &Model::default()).unwrap();
        assert!(!t.per_instance);
        assert_eq!(t.profiles.len(), 1);
        assert_eq!(t.index_of(3), 0);
        let t = terrains("--terrain", "random:5+flat", 4, &Model::default()).unwrap();
        assert_eq!(t.profiles.len(), 1);
    }

    #[test]
    fn ground_that_rises_more_than_the_leg_within_a_legs_run_is_refused_naming_the_flag() {
        let mut short = Model::default();
        (short.leg.thigh_length, short.leg.shank_length) = (0.05, 0.05);
        let e = terrains("--terrain", "step:0.15", 1, &short).unwrap_err().0;
        assert!(
            e.starts_with("--terrain: terrain step:0.15: rises or falls 0.15"),
            "{e}"
        );
        assert!(e.contains("0.1 m") && !e.contains('\n'), "{e}");
        assert!(terrains("--terrain", "drop:0.12", 1, &short).is_err());
        assert!(terrains("--terrain", "step:0.09", 1, &short).is_ok());
        assert!(
            terrains("--terrain", "slope:30", 1, &short).is_ok(),
            "a slope rises less than its run"
        );
        assert!(terrains("--terrain", "step:0.15", 1, &Model::default()).is_ok());
    }

    #[test]
    fn a_random_seed_that_would_overflow_is_bad_input() {
        let spec = format!("random:{}", u64::MAX);
        assert!(terrains("--terrain", &spec, 2, &Model::default()).is_err());
        assert!(terrains("--terrain", &spec, 1, &Model::default()).is_ok());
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
        assert_eq!(steps_for("--duration", 1.0, 5e-4).unwrap(), 2000);
        assert_eq!(steps_for("--duration", 0.1, 5e-4).unwrap(), 200);
        let e = steps_for("duration", 1e-5, 5e-4).unwrap_err();
        assert_eq!(
            e.0,
            "duration 0.00001: shorter than one time step (dt = 0.0005 s)"
        );
        assert!(steps_for("--duration", f32::NAN, 5e-4).is_err());
        assert_eq!(steps_for("--duration", 0.1f32, 5e-4).unwrap(), 200);
    }

    #[test]
    fn a_message_names_the_argument_as_given() {
        assert_eq!(
            controller("controller", "walk").unwrap_err().0,
            "controller \"walk\": expected cpg, stand or none"
        );
        let e = reflexes("--reflexes", "tilt,nope").unwrap_err().0;
        assert!(e.starts_with("--reflexes \"tilt,nope\": "), "{e}");
        let e = read_file("--gains", Path::new("/no/such/file.toml"))
            .unwrap_err()
            .0;
        assert!(
            e.starts_with("--gains /no/such/file.toml: cannot read the file: "),
            "{e}"
        );
    }
}
