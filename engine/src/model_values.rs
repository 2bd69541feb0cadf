//! Every number of the model, addressed by a typed id ([`ModelValueId`]) instead of a string: what
//! a campaign searches (`model.<path>` in `[search.bounds]`), randomises (`randomize_model`) and
//! writes into its candidates, and what `engine::unstated` names.
//!
//! [`MODEL_VALUES`] is the one list of the model's numbers. Its paths are those of the model's
//! TOML form (`hip_motor.damping`); a test walks that form and fails if a number of [`Model`] is
//! missing from the list, named wrongly, or read or set through the wrong field.
//!
//! A leg link's mass is set with the trunk's moved by the opposite amount (four legs' worth), so
//! that the robot keeps the paper's 5.2 kg: varying a leg mass is a question about where the mass
//! sits, not about how heavy the robot is. `trunk.mass` itself is set alone.

use crate::model::{Model, ModelError, NLEGS};
use serde::{Deserialize, Serialize};

/// The range a model value must lie in, whatever the others are (the checks between values, such
/// as a joint's stops being in order, are the model's own: `Model::check_relations`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Range {
    /// A finite number > 0 (masses, lengths, gear ratios, limits, the time step).
    Positive,
    /// A finite number ≥ 0 (dampings, inertias that may vanish, friction).
    NonNegative,
    /// Any finite number (positions and joint angles).
    Finite,
}

impl Range {
    /// Whether `v` lies in the range.
    pub fn holds(self, v: f32) -> bool {
        v.is_finite()
            && match self {
                Self::Positive => v > 0.0,
                Self::NonNegative => v >= 0.0,
                Self::Finite => true,
            }
    }

    /// What the range is, for a message.
    pub fn expected(self) -> &'static str {
        match self {
            Self::Positive => "a finite number > 0",
            Self::NonNegative => "a finite number >= 0",
            Self::Finite => "a finite number",
        }
    }
}

/// How one number of the model is read and set.
#[derive(Clone, Copy)]
pub struct ModelValue {
    /// The field's dotted path in the model's TOML form (`contact.friction`).
    pub path: &'static str,
    /// Reads it.
    pub get: fn(&Model) -> f32,
    /// Sets it (a leg mass moves the trunk's by the opposite amount).
    pub set: fn(&mut Model, f32),
    /// The range it must lie in.
    pub range: Range,
}

impl std::fmt::Debug for ModelValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.path)
    }
}

macro_rules! field {
    ($range:ident, $path:literal, $($field:ident).+) => {
        ModelValue {
            path: $path,
            get: |m| m.$($field).+,
            set: |m, v| m.$($field).+ = v,
            range: Range::$range,
        }
    };
}

macro_rules! leg_mass {
    ($range:ident, $path:literal, $field:ident) => {
        ModelValue {
            path: $path,
            range: Range::$range,
            get: |m| m.leg.$field,
            set: |m, v| {
                m.trunk.mass -= NLEGS as f32 * (v - m.leg.$field);
                m.leg.$field = v;
            },
        }
    };
}

/// Every number of the model, in the order of its TOML form.
pub const MODEL_VALUES: &[ModelValue] = &[
    field!(Positive, "trunk.mass", trunk.mass),
    field!(Positive, "trunk.length", trunk.length),
    field!(Positive, "trunk.height", trunk.height),
    field!(Finite, "trunk.hip_x_fore", trunk.hip_x_fore),
    field!(Finite, "trunk.hip_x_hind", trunk.hip_x_hind),
    field!(Positive, "leg.thigh_length", leg.thigh_length),
    leg_mass!(Positive, "leg.thigh_mass", thigh_mass),
    field!(Positive, "leg.shank_length", leg.shank_length),
    leg_mass!(Positive, "leg.shank_mass", shank_mass),
    leg_mass!(NonNegative, "leg.foot_mass", foot_mass),
    field!(Positive, "leg.foot_radius", leg.foot_radius),
    field!(Positive, "leg.knee_radius", leg.knee_radius),
    field!(Positive, "leg.shank_radius", leg.shank_radius),
    field!(Positive, "hip_motor.gear_ratio", hip_motor.gear_ratio),
    field!(
        NonNegative,
        "hip_motor.rotor_inertia",
        hip_motor.rotor_inertia
    ),
    field!(
        Positive,
        "hip_motor.torque_constant",
        hip_motor.torque_constant
    ),
    field!(
        NonNegative,
        "hip_motor.winding_resistance",
        hip_motor.winding_resistance
    ),
    field!(NonNegative, "hip_motor.damping", hip_motor.damping),
    field!(Positive, "hip_motor.torque_limit", hip_motor.torque_limit),
    field!(Positive, "knee_motor.gear_ratio", knee_motor.gear_ratio),
    field!(
        NonNegative,
        "knee_motor.rotor_inertia",
        knee_motor.rotor_inertia
    ),
    field!(
        Positive,
        "knee_motor.torque_constant",
        knee_motor.torque_constant
    ),
    field!(
        NonNegative,
        "knee_motor.winding_resistance",
        knee_motor.winding_resistance
    ),
    field!(NonNegative, "knee_motor.damping", knee_motor.damping),
    field!(Positive, "knee_motor.torque_limit", knee_motor.torque_limit),
    field!(Finite, "hip_limits.min", hip_limits.min),
    field!(Finite, "hip_limits.max", hip_limits.max),
    field!(NonNegative, "hip_limits.stiffness", hip_limits.stiffness),
    field!(NonNegative, "hip_limits.damping", hip_limits.damping),
    field!(Finite, "knee_limits.min", knee_limits.min),
    field!(Finite, "knee_limits.max", knee_limits.max),
    field!(NonNegative, "knee_limits.stiffness", knee_limits.stiffness),
    field!(NonNegative, "knee_limits.damping", knee_limits.damping),
    field!(Positive, "contact.stiffness", contact.stiffness),
    field!(NonNegative, "contact.damping", contact.damping),
    field!(NonNegative, "contact.friction", contact.friction),
    field!(
        Positive,
        "contact.tangential_stiffness",
        contact.tangential_stiffness
    ),
    field!(
        NonNegative,
        "contact.tangential_damping",
        contact.tangential_damping
    ),
    field!(NonNegative, "ankle.stiffness", ankle.stiffness),
    field!(NonNegative, "ankle.damping", ankle.damping),
    field!(NonNegative, "ankle.heel", ankle.heel),
    field!(NonNegative, "ankle.toe", ankle.toe),
    field!(Positive, "sim.dt", sim.dt),
    field!(Positive, "sim.gravity", sim.gravity),
    field!(Positive, "sim.pitch_limit", sim.pitch_limit),
    field!(Positive, "sim.blowup", sim.blowup),
    field!(Positive, "sim.success_hold", sim.success_hold),
];

impl Model {
    /// Checks every value's range ([`MODEL_VALUES`]: each number's own [`Range`]), then the
    /// checks between values (hips on the trunk, stops in order, the time step's bound). The
    /// numerical stability at `sim.dt`, which needs the dynamics, is [`crate::compile`]'s
    /// ([`Model::validate`]). The first value that fails is named by its path.
    pub fn check_fields(&self) -> Result<(), ModelError> {
        for v in MODEL_VALUES {
            let x = (v.get)(self);
            if !v.range.holds(x) {
                return Err(ModelError::new(
                    v.path,
                    format!("{x} must be {}", v.range.expected()),
                ));
            }
        }
        self.check_relations()
    }
}

/// A number of the model, by a typed id: an index into [`MODEL_VALUES`], made only from a path
/// that is in it. Written as its path (`hip_motor.damping`) wherever it is serialised.
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ModelValueId(u16);

const fn same(a: &str, b: &str) -> bool {
    let (a, b) = (a.as_bytes(), b.as_bytes());
    if a.len() != b.len() {
        return false;
    }
    let mut i = 0;
    while i < a.len() {
        if a[i] != b[i] {
            return false;
        }
        i += 1;
    }
    true
}

impl ModelValueId {
    /// The id of `path`, for a path written in the source: evaluated in a `const`, a path that
    /// names no number of the model is a compile error.
    pub const fn of(path: &str) -> Self {
        let mut i = 0;
        while i < MODEL_VALUES.len() {
            if same(MODEL_VALUES[i].path, path) {
                return Self(i as u16);
            }
            i += 1;
        }
        panic!("no number of the model has this path")
    }

    /// The id of `path` (`hip_motor.damping`), if the model has a number there.
    pub fn parse(path: &str) -> Option<Self> {
        MODEL_VALUES
            .iter()
            .position(|v| v.path == path)
            .map(|i| Self(i as u16))
    }

    /// Every model value, in [`MODEL_VALUES`] order.
    pub fn all() -> impl Iterator<Item = Self> {
        (0..MODEL_VALUES.len()).map(|i| Self(i as u16))
    }

    fn entry(self) -> &'static ModelValue {
        &MODEL_VALUES[usize::from(self.0)]
    }

    /// Its dotted path in the model's TOML form.
    pub fn path(self) -> &'static str {
        self.entry().path
    }

    /// Its value in `m`.
    pub fn get(self, m: &Model) -> f32 {
        (self.entry().get)(m)
    }

    /// Sets it in `m` to `v` (a leg mass moves the trunk's by the opposite amount), without
    /// validating the result.
    pub fn set(self, m: &mut Model, v: f32) {
        (self.entry().set)(m, v)
    }

    /// `m` with this value set to `v`, not validated.
    pub fn with(self, m: &Model, v: f32) -> Model {
        let mut m = m.clone();
        self.set(&mut m, v);
        m
    }

    /// True for the integration and episode settings (`sim.*`): part of the model's TOML, but
    /// not a property of the robot.
    pub fn is_sim(self) -> bool {
        self.path().starts_with("sim.")
    }

    /// Every path, comma-separated (for error messages).
    pub fn paths() -> String {
        MODEL_VALUES
            .iter()
            .map(|v| v.path)
            .collect::<Vec<_>>()
            .join(", ")
    }
}

impl std::fmt::Debug for ModelValueId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.path())
    }
}

impl std::fmt::Display for ModelValueId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.path())
    }
}

impl Serialize for ModelValueId {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.path())
    }
}

impl<'de> Deserialize<'de> for ModelValueId {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let path = std::borrow::Cow::<'de, str>::deserialize(d)?;
        Self::parse(&path)
            .ok_or_else(|| serde::de::Error::custom(format!("the model has no number at {path:?}")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every float leaf of a TOML value, as `(dotted path, value)`, in document order.
    fn leaves(v: &toml::Value, at: &str, out: &mut Vec<(String, f64)>) {
        match v {
            toml::Value::Table(t) => {
                for (k, v) in t {
                    let p = if at.is_empty() {
                        k.clone()
                    } else {
                        format!("{at}.{k}")
                    };
                    leaves(v, &p, out);
                }
            }
            toml::Value::Float(f) => out.push((at.to_string(), *f)),
            other => panic!("{at}: a model field that is not a number: {other:?}"),
        }
    }

    fn toml_leaves(m: &Model) -> Vec<(String, f64)> {
        let mut out = Vec::new();
        leaves(&toml::Value::try_from(m).unwrap(), "", &mut out);
        out
    }

    #[test]
    fn every_number_of_the_model_has_one_id_and_its_path_is_the_toml_path() {
        let m = Model::default();
        let toml = toml_leaves(&m);
        let mut paths: Vec<&str> = MODEL_VALUES.iter().map(|v| v.path).collect();
        let mut in_toml: Vec<&str> = toml.iter().map(|(p, _)| p.as_str()).collect();
        paths.sort_unstable();
        in_toml.sort_unstable();
        assert_eq!(paths, in_toml, "MODEL_VALUES against the model's TOML form");
        for (path, v) in &toml {
            let id = ModelValueId::parse(path).unwrap();
            assert_eq!(id.path(), path);
            assert_eq!(f64::from(id.get(&m)), *v, "{path} reads another field");
        }
        assert_eq!(ModelValueId::parse("hip_motor.dampng"), None);
        assert_eq!(ModelValueId::parse("hip_motor"), None);
    }

    #[test]
    fn setting_a_value_moves_its_own_field_only_and_a_leg_mass_keeps_the_robots_mass() {
        let base = Model::default();
        let before = toml_leaves(&base);
        for id in ModelValueId::all() {
            let v = id.get(&base) * 1.25 + 0.5;
            let m = id.with(&base, v);
            assert_eq!(id.get(&m), v, "{id}");
            let after = toml_leaves(&m);
            let mut moved: Vec<&str> = before
                .iter()
                .zip(&after)
                .filter(|(a, b)| a.1 != b.1)
                .map(|(a, _)| a.0.as_str())
                .collect();
            moved.sort_unstable();
            if id.path().starts_with("leg.") && id.path().ends_with("_mass") {
                assert_eq!(moved, [id.path(), "trunk.mass"], "{id}");
                assert!((m.total_mass() - base.total_mass()).abs() < 1e-4, "{id}");
            } else {
                assert_eq!(moved, [id.path()], "{id} sets another field");
            }
        }
    }

    #[test]
    fn each_value_is_checked_against_its_own_range_and_named_by_its_path() {
        let d = Model::default();
        d.check_fields().unwrap();
        for v in MODEL_VALUES {
            let id = ModelValueId::parse(v.path).unwrap();
            // Only this value moved (a leg mass's setter also moves the trunk's: undone here).
            let with = |x: f32| {
                let mut m = id.with(&d, x);
                if v.path != "trunk.mass" {
                    m.trunk.mass = d.trunk.mass;
                }
                m
            };
            let refused = |x: f32| {
                let e = with(x).check_fields().unwrap_err();
                assert_eq!(e.field, v.path, "{x}: {e}");
                assert!(e.message.contains(v.range.expected()), "{e}");
            };
            refused(f32::NAN);
            refused(f32::INFINITY);
            match v.range {
                Range::Positive => refused(0.0),
                Range::NonNegative => {
                    refused(-1e-3);
                    // Zero is in range (another check between values may still refuse it).
                    if let Err(e) = with(0.0).check_fields() {
                        assert!(!e.message.contains("finite number"), "{e}");
                    }
                }
                Range::Finite => {
                    if let Err(e) = with(-1e3).check_fields() {
                        assert!(!e.message.contains("finite number"), "{e}");
                    }
                }
            }
        }
    }

    #[test]
    fn ids_are_made_at_compile_time_and_serialised_as_paths() {
        const DAMPING: ModelValueId = ModelValueId::of("hip_motor.damping");
        assert_eq!(DAMPING.path(), "hip_motor.damping");
        assert!(!DAMPING.is_sim() && ModelValueId::of("sim.dt").is_sim());
        let json = serde_json::to_string(&[DAMPING]).unwrap();
        assert_eq!(json, r#"["hip_motor.damping"]"#);
        let back: Vec<ModelValueId> = serde_json::from_str(&json).unwrap();
        assert_eq!(back, [DAMPING]);
        let e = serde_json::from_str::<ModelValueId>(r#""hip_motor.dampng""#).unwrap_err();
        assert!(e.to_string().contains("no number"), "{e}");
    }
}
