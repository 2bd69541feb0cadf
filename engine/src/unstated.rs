//! The model's unstated values: every number of the model and of the gain table that the paper
//! does not give, addressed by one name (`hip_motor.damping`, `gains.knee_kp`), so that a sweep,
//! a fit or a campaign can vary it.
//!
//! The paper gives the robot's length (36 cm), mass (5.2 kg), gear ratio (40), its legs of about
//! 0.2 m, Table 1, the 4° stance knee, eq. (4)'s 1.7 and 0.26, the 1.5 kgf stumble threshold and the
//! 0.12 s flexor response. Everything in [`UNSTATED`] is an assumption with its reason written
//! where its default is defined (`model.rs`, `gains.rs`). A leg link's mass is varied with the
//! trunk's adjusted by the opposite amount, so the robot keeps the paper's 5.2 kg.

use crate::gains::Gains;
use crate::model::{Model, NLEGS};

/// One unstated value: its name, and how to read and set it on a model and gain table.
#[derive(Clone, Copy)]
pub struct Unstated {
    /// Dotted name: a model field path (`contact.friction`) or `gains.NAME`.
    pub name: &'static str,
    /// The value in a model and gain table.
    pub get: fn(&Model, &Gains) -> f32,
    /// Sets the value (a leg mass moves the trunk's by the opposite amount).
    pub set: fn(&mut Model, &mut Gains, f32),
}

impl std::fmt::Debug for Unstated {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name)
    }
}

macro_rules! model_value {
    ($name:literal, $($field:ident).+) => {
        Unstated {
            name: $name,
            get: |m, _| m.$($field).+,
            set: |m, _, v| m.$($field).+ = v,
        }
    };
}

macro_rules! leg_mass {
    ($name:literal, $field:ident) => {
        Unstated {
            name: $name,
            get: |m, _| m.leg.$field,
            set: |m, _, v| {
                m.trunk.mass -= NLEGS as f32 * (v - m.leg.$field);
                m.leg.$field = v;
            },
        }
    };
}

macro_rules! gain_value {
    ($name:literal, $field:ident) => {
        Unstated {
            name: $name,
            get: |_, g| g.$field,
            set: |_, g, v| g.$field = v,
        }
    };
}

/// Every unstated value of the model and of the controller's gain table (not Table 1's).
pub const UNSTATED: &[Unstated] = &[
    model_value!("trunk.height", trunk.height),
    model_value!("trunk.hip_x_fore", trunk.hip_x_fore),
    model_value!("trunk.hip_x_hind", trunk.hip_x_hind),
    model_value!("leg.thigh_length", leg.thigh_length),
    model_value!("leg.shank_length", leg.shank_length),
    leg_mass!("leg.thigh_mass", thigh_mass),
    leg_mass!("leg.shank_mass", shank_mass),
    leg_mass!("leg.foot_mass", foot_mass),
    model_value!("leg.foot_radius", leg.foot_radius),
    model_value!("leg.knee_radius", leg.knee_radius),
    model_value!("hip_motor.rotor_inertia", hip_motor.rotor_inertia),
    model_value!("hip_motor.damping", hip_motor.damping),
    model_value!("hip_motor.torque_limit", hip_motor.torque_limit),
    model_value!("knee_motor.rotor_inertia", knee_motor.rotor_inertia),
    model_value!("knee_motor.damping", knee_motor.damping),
    model_value!("knee_motor.torque_limit", knee_motor.torque_limit),
    model_value!("hip_limits.min", hip_limits.min),
    model_value!("hip_limits.max", hip_limits.max),
    model_value!("knee_limits.stiffness", knee_limits.stiffness),
    model_value!("contact.stiffness", contact.stiffness),
    model_value!("contact.damping", contact.damping),
    model_value!("contact.friction", contact.friction),
    model_value!("contact.tangential_stiffness", contact.tangential_stiffness),
    model_value!("contact.tangential_damping", contact.tangential_damping),
    gain_value!("gains.knee_kp", knee_kp),
    gain_value!("gains.knee_kd", knee_kd),
    gain_value!("gains.torque_gain", torque_gain),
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
    let v = (u.get)(&m, &g);
    (u.set)(&mut m, &mut g, v * factor);
    (m, g)
}
