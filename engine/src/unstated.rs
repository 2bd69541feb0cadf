//! The model's unstated values: every number of the model and of the gain table that the paper
//! does not give, addressed by one name (`hip_motor.damping`, `gains.knee_kp`), so that a sweep,
//! a fit or a campaign can vary it.
//!
//! The paper gives the robot's length (36 cm), mass (5.2 kg), gear ratio (40), its legs of about
//! 0.2 m, Table 1, the 4° stance knee, eq. (4)'s 1.7 and 0.26, the 1.5 kgf stumble threshold and the
//! 0.12 s flexor response. Everything in [`UNSTATED`] is an assumption with its reason written
//! where its default is defined (`model.rs`, `gains/mod.rs`). A leg link's mass is varied with the
//! trunk's adjusted by the opposite amount, so the robot keeps the paper's 5.2 kg.

use crate::gains::{GainId, Gains};
use crate::model::Model;
use crate::model_values::ModelValueId;
use crate::param::ParamId;

/// One unstated value: its name, and where it lives.
#[derive(Clone, Copy, PartialEq, Eq)]
pub struct Unstated {
    /// Dotted name: a model field path (`contact.friction`) or `gains.NAME`.
    pub name: &'static str,
    /// The model value or gain it is.
    pub value: ParamId,
}

impl Unstated {
    /// The value in a model and gain table.
    pub fn get(&self, m: &Model, g: &Gains) -> f32 {
        self.value.get(m, g)
    }

    /// Sets the value (a leg mass moves the trunk's by the opposite amount).
    pub fn set(&self, m: &mut Model, g: &mut Gains, v: f32) {
        self.value.set(m, g, v)
    }
}

impl std::fmt::Debug for Unstated {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name)
    }
}

macro_rules! model_value {
    ($name:literal) => {
        Unstated {
            name: $name,
            value: ParamId::Model(ModelValueId::of($name)),
        }
    };
}

macro_rules! gain_value {
    ($field:ident) => {
        Unstated {
            name: concat!("gains.", stringify!($field)),
            value: ParamId::Gain(GainId::$field),
        }
    };
}

/// Every unstated value of the model and of the controller's gain table (not Table 1's).
pub const UNSTATED: &[Unstated] = &[
    model_value!("trunk.height"),
    model_value!("trunk.hip_x_fore"),
    model_value!("trunk.hip_x_hind"),
    model_value!("leg.thigh_length"),
    model_value!("leg.shank_length"),
    model_value!("leg.thigh_mass"),
    model_value!("leg.shank_mass"),
    model_value!("leg.foot_mass"),
    model_value!("leg.foot_radius"),
    model_value!("leg.knee_radius"),
    model_value!("hip_motor.rotor_inertia"),
    model_value!("hip_motor.damping"),
    model_value!("hip_motor.torque_limit"),
    model_value!("knee_motor.rotor_inertia"),
    model_value!("knee_motor.damping"),
    model_value!("knee_motor.torque_limit"),
    model_value!("hip_limits.min"),
    model_value!("hip_limits.max"),
    model_value!("knee_limits.stiffness"),
    model_value!("contact.stiffness"),
    model_value!("contact.damping"),
    model_value!("contact.friction"),
    model_value!("contact.tangential_stiffness"),
    model_value!("contact.tangential_damping"),
    model_value!("ankle.stiffness"),
    model_value!("ankle.damping"),
    model_value!("ankle.heel"),
    model_value!("ankle.toe"),
    gain_value!(knee_kp),
    gain_value!(knee_kd),
    gain_value!(torque_gain),
];

/// The unstated value of this name, if there is one.
pub fn unstated(name: &str) -> Option<&'static Unstated> {
    UNSTATED.iter().find(|u| u.name == name)
}

/// The names of every unstated value, comma-separated (for error messages).
pub fn unstated_names() -> String {
    UNSTATED
        .iter()
        .map(|u| u.name)
        .collect::<Vec<_>>()
        .join(", ")
}

/// `model` and `gains` with unstated value `u` scaled by `factor` (1.0 leaves it as it is).
pub fn scaled(u: &Unstated, model: &Model, gains: &Gains, factor: f32) -> (Model, Gains) {
    let (mut m, mut g) = (model.clone(), *gains);
    let v = u.get(&m, &g);
    u.set(&mut m, &mut g, v * factor);
    (m, g)
}
