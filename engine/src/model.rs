//! The mechanical model of the planar Patrush-I analogue: every physical value in one serde struct.
//!
//! The paper (Kimura, Fukuoka, Konaga 2001, §2.1) gives: 36 cm long, 24 cm wide, 33 cm high, 5.2 kg,
//! three pitch joints per leg (hip and knee driven by DC motors through a gear ratio of 40, ankle
//! passive), a force sensor on the lower link, a rate gyro on the body. Everything else here is a
//! named assumption, and its doc comment says why it has the value it has. The starting point
//! matches `shared/peers/mujoco/quad2d.xml` so the two engines can be held against each other.
//!
//! [`Model`] is what users write (TOML, `--model FILE`); [`ModelConsts`] is the flat `#[repr(C)]`
//! block of derived constants that the step reads (and that the GPU kernels upload as-is).

use serde::{Deserialize, Serialize};

/// Legs in the order used everywhere: state, sensors, gains, CSV columns.
pub const LEG_NAMES: [&str; 4] = ["LF", "RF", "LH", "RH"];
/// Number of legs.
pub const NLEGS: usize = 4;
/// Degrees of freedom: x, z, pitch, then (hip, knee) per leg in [`LEG_NAMES`] order.
pub const NDOF: usize = 3 + 2 * NLEGS;

/// The generalised coordinates, in order, with their sign conventions (as `model --json` lists them).
pub const COORDINATE_NAMES: [&str; NDOF] = [
    "x", "z", "pitch", "LF_hip", "LF_knee", "RF_hip", "RF_knee", "LH_hip", "LH_knee", "RH_hip",
    "RH_knee",
];

/// Index of leg `leg`'s hip coordinate in `q`.
pub const fn hip_index(leg: usize) -> usize {
    3 + 2 * leg
}
/// Index of leg `leg`'s knee coordinate in `q`.
pub const fn knee_index(leg: usize) -> usize {
    4 + 2 * leg
}

/// The whole mechanical model. Every field is in SI units.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Model {
    /// The body (trunk) box.
    pub trunk: Trunk,
    /// Link geometry and masses, the same for all four legs.
    pub leg: Leg,
    /// Hip actuators.
    pub hip_motor: Motor,
    /// Knee actuators.
    pub knee_motor: Motor,
    /// Mechanical end stops of the hips.
    pub hip_limits: JointLimits,
    /// Mechanical end stops of the knees.
    pub knee_limits: JointLimits,
    /// Penalty contact between the robot and the terrain.
    pub contact: Contact,
    /// The passive ankle and its short foot.
    pub ankle: Ankle,
    /// Integration and episode settings.
    pub sim: Sim,
}

/// The trunk: a uniform box in the sagittal plane.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Trunk {
    /// kg. Assumption: 3.3248 kg, so that with 0.4688 kg per leg the robot weighs the paper's
    /// 5.2 kg.
    pub mass: f32,
    /// m, along x. The paper: the robot is 36 cm long.
    pub length: f32,
    /// m, along z. Assumption: 6 cm (the MuJoCo peer's box); only the trunk's inertia and its
    /// corners' contact (which marks a fall) depend on it.
    pub height: f32,
    /// m, hip position of the fore legs ahead of the trunk's centre of mass. Assumption: 0.1799 m,
    /// at the ends of the 36 cm body, from the refit (`docs/src/paper.md`, "Walking"; `scripts/refit/`).
    pub hip_x_fore: f32,
    /// m, hip position of the hind legs (negative: behind the centre of mass).
    pub hip_x_hind: f32,
}

/// One leg: thigh (hip to knee), shank (knee to the centre of the round foot), foot.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Leg {
    /// m. Assumption: 0.15 m, with the shank the same: the paper's Patrush-I is 33 cm high, which
    /// 0.30 m legs, the foot and half the trunk make (34.4 cm). The "0.2 m" legs are Patrush-II's
    /// in §3; on 0.2 m legs no refit crossed the step or ±12° (`docs/src/paper.md`, "Walking"; `scripts/refit/`).
    pub thigh_length: f32,
    /// kg, a uniform rod. Assumption: 0.3188 kg, from the refit (`docs/src/paper.md`, "Walking"; `scripts/refit/`). Patrush's knee motors
    /// ride on its thighs, so its thighs are heavier than its shanks; the MuJoCo peer's 0.15 kg is
    /// the bare-link starting point.
    pub thigh_mass: f32,
    /// m, knee to foot centre.
    pub shank_length: f32,
    /// kg. Assumption (MuJoCo peer): 0.14 kg, a uniform rod.
    pub shank_mass: f32,
    /// kg, lumped at the foot centre. Assumption (MuJoCo peer): 0.01 kg.
    pub foot_mass: f32,
    /// m. The passive ankle is modelled as a round foot of this radius rigid with the shank
    /// (a rolling contact, so a passive ankle's free rotation costs nothing). Assumption: 1.431 cm,
    /// from the refit.
    pub foot_radius: f32,
    /// m, contact radius of the knee. Assumption: 1.5 cm (a motor housing).
    pub knee_radius: f32,
    /// m, half-thickness of the shank for its contact with terrain corners. Assumption: 1 cm.
    pub shank_radius: f32,
}

/// A geared DC motor on a joint. All torques are joint-side (after the gearbox).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Motor {
    /// The paper: 40 at the hips and knees.
    pub gear_ratio: f32,
    /// kg·m², motor side. Assumption: 2.962e-6 (about 30 g·cm²: a 25 mm class DC motor with its
    /// gear train), so the reflected inertia `gear_ratio² · rotor_inertia` is 4.7e-3 kg·m²: from
    /// the refit (`docs/src/paper.md`, "Walking"; `scripts/refit/`), at its search bound of 3e-6.
    pub rotor_inertia: f32,
    /// N·m/A, motor side. Assumption: 0.0235 (25 mm class DC motor). Used for the Joule loss.
    pub torque_constant: f32,
    /// Ω. Assumption: 2.3 Ω (25 mm class DC motor). Used for the Joule loss.
    pub winding_resistance: f32,
    /// N·m·s/rad, joint side: gearbox viscous friction plus whatever back-EMF damping the motor
    /// driver leaves (the paper does not say how its motors are driven, so this is one lumped value,
    /// not derived from `torque_constant` and `winding_resistance`). Assumption: 0.2971 at the hips,
    /// 0.03591 at the knees, from the refit (`docs/src/paper.md`, "Walking"; `scripts/refit/`). The hip's value is close to the back-EMF damping of a
    /// voltage drive, (G·K_t)²/R = 0.38. Integrated implicitly.
    pub damping: f32,
    /// N·m, joint side; commanded torques are clipped to ±this. Assumption: 2.0 N·m, the peak
    /// torque of a 25 mm class motor through a 40:1 gearbox, well above the CPG's |N_Tr| < 1 N·m.
    pub torque_limit: f32,
}

/// A joint's mechanical end stops, a one-sided spring-damper outside [min, max].
///
/// Knees (the default): −0.05 rad (a little hyperextension) to 2.0 rad (a folded leg). Hips
/// ([`JointLimits::hip`]): see there.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct JointLimits {
    /// rad, the joint angle's lower stop.
    pub min: f32,
    /// rad, the upper stop.
    pub max: f32,
    /// N·m/rad. Assumption: 50.
    pub stiffness: f32,
    /// N·m·s/rad. Assumption: 0.5.
    pub damping: f32,
}

/// Penalty contact: normal spring-damper (no pull), Coulomb friction with stiction through a
/// tangential spring (elastic slip displacement), as in common legged-robot simulators.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Contact {
    /// N/m. Assumption: 2e4 (about 1 mm sinkage per foot under the robot's weight on two feet).
    pub stiffness: f32,
    /// N·s/m. Assumption: 160.4 (well damped landings, as on a rubber-soled foot), from the refit.
    pub damping: f32,
    /// Coulomb coefficient. Assumption: 0.9795 (rubber on a floor), from the refit. Keep
    /// it below 1: the stumble detection relies on flat-ground friction staying below the load.
    pub friction: f32,
    /// N/m, the stiction spring along the surface. Assumption: 1e4.
    pub tangential_stiffness: f32,
    /// N·s/m. Assumption: 40.
    pub tangential_damping: f32,
}

/// The passive ankle (§2.1: "the ankle joint is passive") with a short flat foot, as a massless
/// foot: the foot has no mass of its own (its 10 g are lumped in the shank, `leg.foot_mass`) and
/// lies flat on the ground whenever it is loaded, so the ankle's spring-damper acts on the shank as
/// a couple, `−stiffness·sin δ − damping·ω`, δ the shank's angle from the ground's normal (0 with
/// the shank perpendicular to the ground: the foot's rest angle) and ω the shank's absolute rate.
/// The ground can return that couple only while the sole's centre of pressure stays on the foot:
/// at most `toe · f_n` forward and `heel · f_n` back of the round foot's contact point, `f_n` the
/// normal force; past that the foot rolls on its toe or heel and the couple stays at the bound.
/// The round foot (`leg.foot_radius`) stays the contact, so the ankle adds only the couple. Off
/// the ground, or on a surface steeper than 45° (a step's face), the foot gives no couple.
///
/// The paper gives no values. The defaults (1.0 N·m/rad, 0.06 N·m·s/rad, a 6 cm sole from 2 cm
/// behind to 4 cm in front of the contact point) are the middle of the region where the paper's
/// terrains hold (`docs/src/paper.md`, "The passive ankle"; `docs/src/results/ablation.md` has the
/// rates with and without it). All four at zero (`heel + toe = 0`) give the round foot alone, bit
/// for bit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Ankle {
    /// N·m/rad, the ankle spring.
    pub stiffness: f32,
    /// N·m·s/rad, the ankle damper.
    pub damping: f32,
    /// m, the sole's reach behind the round foot's contact point.
    pub heel: f32,
    /// m, the sole's reach in front of it.
    pub toe: f32,
}

impl Ankle {
    /// No ankle couple: the round foot alone (`heel = toe = 0`).
    pub const fn none() -> Self {
        Self {
            stiffness: 0.0,
            damping: 0.0,
            heel: 0.0,
            toe: 0.0,
        }
    }
}

impl Default for Ankle {
    fn default() -> Self {
        Self {
            stiffness: 1.0,
            damping: 0.06,
            heel: 0.02,
            toe: 0.04,
        }
    }
}

/// Integration and episode settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Sim {
    /// s, the fixed time step. 0.5 ms, as the MuJoCo peer.
    pub dt: f32,
    /// m/s².
    pub gravity: f32,
    /// rad: |pitch| beyond this marks a fall. Assumption: 1.0 rad (57°).
    pub pitch_limit: f32,
    /// A state with |q| or |qd| beyond this (SI units) is "diverged": numerically blown up.
    pub blowup: f32,
    /// s: an episode succeeds when the robot is still standing this long after its trunk reached
    /// the goal line (a robot that crosses and then falls has not crossed the terrain). 2 s: a
    /// full gait cycle and more on the level ground after the goal, where a fall provoked by the
    /// last feature shows.
    pub success_hold: f32,
}

impl Default for Trunk {
    fn default() -> Self {
        Self {
            mass: 3.3248,
            length: 0.36,
            height: 0.06,
            hip_x_fore: 0.1799,
            hip_x_hind: -0.1799,
        }
    }
}
impl Default for Leg {
    fn default() -> Self {
        Self {
            thigh_length: 0.15,
            thigh_mass: 0.3188,
            shank_length: 0.15,
            shank_mass: 0.14,
            foot_mass: 0.01,
            foot_radius: 0.01431,
            knee_radius: 0.015,
            shank_radius: 0.01,
        }
    }
}
impl Motor {
    /// The hip motor: see the field docs for each value's reason.
    pub fn hip() -> Self {
        Self {
            gear_ratio: 40.0,
            rotor_inertia: 2.962e-6,
            torque_constant: 0.0235,
            winding_resistance: 2.3,
            damping: 0.2971,
            torque_limit: 2.0,
        }
    }

    /// The knee motor: the hip's, with its own (lower) damping (see `damping`).
    pub fn knee() -> Self {
        Self {
            damping: 0.03591,
            ..Self::hip()
        }
    }
}

impl Default for Motor {
    fn default() -> Self {
        Self::hip()
    }
}
impl Default for JointLimits {
    fn default() -> Self {
        Self {
            min: -0.05,
            max: 2.0,
            stiffness: 50.0,
            damping: 0.5,
        }
    }
}
impl JointLimits {
    /// The hips' stops: ±[`HIP_RANGE`] rad. Assumption: the paper gives no hip range, but a real
    /// leg has stops. Flat walking swings the hips within about ±0.6 rad; without stops, a flexor
    /// response (eq. 9) at the torque limit swung a hip to 2.1 rad (120°) on the bumps and threw
    /// the trunk nose-down. The refit (`docs/src/paper.md`, "Walking"; `scripts/refit/`) set the
    /// range to ±0.9695 rad.
    pub fn hip() -> Self {
        Self {
            min: -HIP_RANGE,
            max: HIP_RANGE,
            ..Self::default()
        }
    }
}

/// rad, the hips' symmetric range (see [`JointLimits::hip`]).
pub const HIP_RANGE: f32 = 0.9695;
impl Default for Contact {
    fn default() -> Self {
        Self {
            stiffness: 2.0e4,
            damping: 160.4,
            friction: 0.9795,
            tangential_stiffness: 1.0e4,
            tangential_damping: 40.0,
        }
    }
}
impl Default for Sim {
    fn default() -> Self {
        Self {
            dt: 5.0e-4,
            gravity: 9.81,
            pitch_limit: 1.0,
            blowup: 1.0e3,
            success_hold: 2.0,
        }
    }
}
impl Default for Model {
    fn default() -> Self {
        Self {
            trunk: Trunk::default(),
            leg: Leg::default(),
            hip_motor: Motor::hip(),
            knee_motor: Motor::knee(),
            hip_limits: JointLimits::hip(),
            knee_limits: JointLimits::default(),
            contact: Contact::default(),
            ankle: Ankle::default(),
            sim: Sim::default(),
        }
    }
}

/// A model value that is out of its range, or a file that does not parse.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field}: {message}")]
pub struct ModelError {
    /// The dotted field path (`contact.stiffness`), or `line N` for a syntax error.
    pub field: String,
    /// What was wrong and what was expected.
    pub message: String,
}

impl ModelError {
    pub(crate) fn new(field: &str, message: impl Into<String>) -> Self {
        Self {
            field: field.to_string(),
            message: message.into(),
        }
    }
}

/// The bound `(k/m)·dt² + 2·(c/m)·dt` must stay under: half of semi-implicit Euler's limit of 4.
pub const STABILITY_LIMIT: f32 = 2.0;

/// Joins a message's lines (trimmed, empty ones dropped) with spaces, so it prints as one line
/// (a TOML/serde error that names its field, say). A lone carriage return breaks a line too: it
/// would overwrite the line on a terminal.
pub fn one_line(s: &str) -> String {
    s.split(['\n', '\r'])
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join(" ")
}

/// A field path or a key as the user typed it, with its control characters (a newline in a
/// quoted key, say) escaped as `\n`, so that an error naming it stays one line and still names it.
pub fn printable(s: &str) -> String {
    if !s.chars().any(char::is_control) {
        return s.to_string();
    }
    s.chars()
        .map(|c| {
            if c.is_control() {
                c.escape_default().to_string()
            } else {
                c.to_string()
            }
        })
        .collect()
}

/// Lays `given` over `base`: a table into a table field by field, anything else in place of what
/// was there (so a wrong type or an unknown field still reaches the deserialiser, which names it).
fn overlay(base: &mut toml::Table, given: toml::Table) {
    for (k, v) in given {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(g)) => overlay(b, g),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

/// The number of steps of `dt` in an episode of `duration` s: the one rounding rule that
/// `simulate`, the experiments and the campaign share (to the nearest step, so that 8 s at 0.5 ms
/// is 16,000 steps, not 15,999). Callers bound the result.
pub fn steps_in(duration: f64, dt: f64) -> f64 {
    (duration / dt).round()
}

impl Model {
    /// Parses a TOML model (any field may be left out: it keeps the default model's value),
    /// without checking it: [`Model::from_toml_str`] parses and checks (ranges, then stability).
    ///
    /// The text is laid over the default model's TOML form, field by field, before it is read: a
    /// table given in part keeps the default model's values of the fields it leaves out. (Read
    /// directly, a partial `[knee_motor]` would fill its gaps from `Motor::default()`, the
    /// hip's: a knee damping of 0.2971 instead of 0.03591, which stops the robot walking; and a
    /// partial `[hip_limits]` the knee's stops, −0.05 … 2 rad.)
    pub fn parse_toml(text: &str) -> Result<Self, ModelError> {
        let given: toml::Table =
            toml::from_str(text).map_err(|e| ModelError::new("toml", one_line(e.message())))?;
        let mut full = toml::Table::try_from(Model::default()).expect("a model always serialises");
        overlay(&mut full, given);
        let model: Model =
            serde_path_to_error::deserialize(toml::Value::Table(full)).map_err(|e| {
                let path = printable(&e.path().to_string());
                ModelError::new(&path, one_line(e.inner().message()))
            })?;
        Ok(model)
    }

    /// The model as TOML text (round-trips through [`Model::from_toml_str`]).
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).expect("a model always serialises")
    }

    /// The checks between fields (hips on the trunk, stops in order) and the time step's bound;
    /// each field's own range is checked first, from [`crate::model_values::MODEL_VALUES`]
    /// ([`Model::check_fields`]).
    pub(crate) fn check_relations(&self) -> Result<(), ModelError> {
        let half = 0.5 * self.trunk.length;
        if !(self.trunk.hip_x_fore > 0.0 && self.trunk.hip_x_fore <= half) {
            return Err(ModelError::new(
                "trunk.hip_x_fore",
                format!(
                    "{} m must lie in (0, trunk.length/2 = {half}] m",
                    self.trunk.hip_x_fore
                ),
            ));
        }
        if !(self.trunk.hip_x_hind < 0.0 && self.trunk.hip_x_hind >= -half) {
            return Err(ModelError::new(
                "trunk.hip_x_hind",
                format!(
                    "{} m must lie in [-trunk.length/2 = {}, 0) m",
                    self.trunk.hip_x_hind, -half
                ),
            ));
        }
        if self.hip_limits.min >= self.hip_limits.max {
            return Err(ModelError::new(
                "hip_limits.min",
                format!(
                    "{} rad must be below hip_limits.max = {} rad",
                    self.hip_limits.min, self.hip_limits.max
                ),
            ));
        }
        if self.knee_limits.min >= self.knee_limits.max {
            return Err(ModelError::new(
                "knee_limits.min",
                format!(
                    "{} rad must be below knee_limits.max = {} rad",
                    self.knee_limits.min, self.knee_limits.max
                ),
            ));
        }
        if self.sim.dt > 2.0e-3 {
            return Err(ModelError::new(
                "sim.dt",
                format!(
                    "{} s is above the 2 ms the contact model is built for",
                    self.sim.dt
                ),
            ));
        }
        Ok(())
    }

    /// The default model as it was before the passive ankle: the same with [`Ankle::none`], the
    /// round foot alone. What a campaign checkpoint that names no model ran on (builds before the
    /// ankle stored no model for a campaign on the built-in one).
    pub fn before_ankle() -> Self {
        Self {
            ankle: Ankle::none(),
            ..Self::default()
        }
    }

    /// Total mass, kg.
    pub fn total_mass(&self) -> f32 {
        self.trunk.mass
            + NLEGS as f32 * (self.leg.thigh_mass + self.leg.shank_mass + self.leg.foot_mass)
    }

    /// m, hip to the bottom of the foot with the leg straight.
    pub fn leg_length(&self) -> f32 {
        self.leg.thigh_length + self.leg.shank_length + self.leg.foot_radius
    }

    /// s: the natural period of the whole leg swinging freely from a fixed hip as a rigid compound
    /// pendulum (knee straight), including the hip motor's reflected inertia: the T_sw of the paper's
    /// §3.2.2, the period the CPG's free period is matched to.
    pub fn leg_natural_period(&self) -> f32 {
        let c = ModelConsts::from_model(self);
        let (i_pivot, mgl) = c.rigid_leg_pendulum();
        2.0 * std::f32::consts::PI * ((i_pivot + c.hip_armature) / mgl).sqrt()
    }
}

/// The derived constants the step reads: flat and `#[repr(C)]` (4-byte aligned), its size padded
/// to a multiple of 16 bytes, as a GPU uniform block needs (a test holds it to that).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct ModelConsts {
    /// kg.
    pub trunk_mass: f32,
    /// kg·m² about the trunk's centre of mass.
    pub trunk_inertia: f32,
    /// m.
    pub trunk_half_length: f32,
    /// m.
    pub trunk_half_height: f32,
    /// m, hip x in the trunk frame per leg.
    pub hip_x: [f32; 4],
    /// m.
    pub thigh_length: f32,
    /// kg.
    pub thigh_mass: f32,
    /// m, hip to the thigh's centre of mass.
    pub thigh_com: f32,
    /// kg·m² about the thigh's centre of mass.
    pub thigh_inertia: f32,
    /// m.
    pub shank_length: f32,
    /// kg, shank rod plus foot.
    pub shank_mass: f32,
    /// m, knee to the centre of mass of shank plus foot.
    pub shank_com: f32,
    /// kg·m² of shank plus foot about their common centre of mass.
    pub shank_inertia: f32,
    /// m.
    pub foot_radius: f32,
    /// m.
    pub knee_radius: f32,
    /// m.
    pub shank_radius: f32,
    /// kg·m², reflected rotor inertia at the hip.
    pub hip_armature: f32,
    /// kg·m², reflected rotor inertia at the knee.
    pub knee_armature: f32,
    /// N·m·s/rad.
    pub hip_damping: f32,
    /// N·m·s/rad.
    pub knee_damping: f32,
    /// N·m.
    pub hip_torque_limit: f32,
    /// N·m.
    pub knee_torque_limit: f32,
    /// Ω/(N·m)²: Joule power per squared joint torque at the hip, R/(G·Kt)².
    pub hip_joule_per_torque2: f32,
    /// Ω/(N·m)² at the knee.
    pub knee_joule_per_torque2: f32,
    /// rad.
    pub hip_min: f32,
    /// rad.
    pub hip_max: f32,
    /// N·m/rad.
    pub hip_limit_stiffness: f32,
    /// N·m·s/rad.
    pub hip_limit_damping: f32,
    /// rad.
    pub knee_min: f32,
    /// rad.
    pub knee_max: f32,
    /// N·m/rad.
    pub knee_limit_stiffness: f32,
    /// N·m·s/rad.
    pub knee_limit_damping: f32,
    /// N/m.
    pub contact_stiffness: f32,
    /// N·s/m.
    pub contact_damping: f32,
    /// Coulomb coefficient.
    pub friction: f32,
    /// N/m.
    pub tangential_stiffness: f32,
    /// N·s/m.
    pub tangential_damping: f32,
    /// N·m/rad, `ankle.stiffness`.
    pub ankle_stiffness: f32,
    /// N·m·s/rad, `ankle.damping`.
    pub ankle_damping: f32,
    /// m, `ankle.heel`.
    pub heel_length: f32,
    /// m, `ankle.toe`.
    pub toe_length: f32,
    /// s.
    pub dt: f32,
    /// m/s².
    pub gravity: f32,
    /// rad.
    pub pitch_limit: f32,
    /// SI.
    pub blowup: f32,
    /// kg.
    pub total_mass: f32,
    /// s, `sim.success_hold`.
    pub success_hold: f32,
    /// Padding to a multiple of 16 bytes.
    pub _pad: [f32; 2],
}

impl ModelConsts {
    /// Derives the flat constants from a (validated) model.
    pub fn from_model(m: &Model) -> Self {
        let l1 = m.leg.thigh_length;
        let l2 = m.leg.shank_length;
        let m2 = m.leg.shank_mass;
        let mf = m.leg.foot_mass;
        let ms = m2 + mf;
        // Shank rod (COM at l2/2) plus point foot at l2: combined COM and inertia about it.
        let shank_com = if ms > 0.0 {
            (m2 * 0.5 * l2 + mf * l2) / ms
        } else {
            0.5 * l2
        };
        let shank_inertia = m2 * l2 * l2 / 12.0
            + m2 * (0.5 * l2 - shank_com).powi(2)
            + mf * (l2 - shank_com).powi(2);
        let joule = |mot: &Motor| {
            let kt = mot.gear_ratio * mot.torque_constant;
            mot.winding_resistance / (kt * kt)
        };
        Self {
            trunk_mass: m.trunk.mass,
            trunk_inertia: m.trunk.mass * (m.trunk.length.powi(2) + m.trunk.height.powi(2)) / 12.0,
            trunk_half_length: 0.5 * m.trunk.length,
            trunk_half_height: 0.5 * m.trunk.height,
            hip_x: [
                m.trunk.hip_x_fore,
                m.trunk.hip_x_fore,
                m.trunk.hip_x_hind,
                m.trunk.hip_x_hind,
            ],
            thigh_length: l1,
            thigh_mass: m.leg.thigh_mass,
            thigh_com: 0.5 * l1,
            thigh_inertia: m.leg.thigh_mass * l1 * l1 / 12.0,
            shank_length: l2,
            shank_mass: ms,
            shank_com,
            shank_inertia,
            foot_radius: m.leg.foot_radius,
            knee_radius: m.leg.knee_radius,
            shank_radius: m.leg.shank_radius,
            hip_armature: m.hip_motor.gear_ratio.powi(2) * m.hip_motor.rotor_inertia,
            knee_armature: m.knee_motor.gear_ratio.powi(2) * m.knee_motor.rotor_inertia,
            hip_damping: m.hip_motor.damping,
            knee_damping: m.knee_motor.damping,
            hip_torque_limit: m.hip_motor.torque_limit,
            knee_torque_limit: m.knee_motor.torque_limit,
            hip_joule_per_torque2: joule(&m.hip_motor),
            knee_joule_per_torque2: joule(&m.knee_motor),
            hip_min: m.hip_limits.min,
            hip_max: m.hip_limits.max,
            hip_limit_stiffness: m.hip_limits.stiffness,
            hip_limit_damping: m.hip_limits.damping,
            knee_min: m.knee_limits.min,
            knee_max: m.knee_limits.max,
            knee_limit_stiffness: m.knee_limits.stiffness,
            knee_limit_damping: m.knee_limits.damping,
            contact_stiffness: m.contact.stiffness,
            contact_damping: m.contact.damping,
            friction: m.contact.friction,
            tangential_stiffness: m.contact.tangential_stiffness,
            tangential_damping: m.contact.tangential_damping,
            ankle_stiffness: m.ankle.stiffness,
            ankle_damping: m.ankle.damping,
            heel_length: m.ankle.heel,
            toe_length: m.ankle.toe,
            dt: m.sim.dt,
            gravity: m.sim.gravity,
            pitch_limit: m.sim.pitch_limit,
            blowup: m.sim.blowup,
            total_mass: m.total_mass(),
            success_hold: m.sim.success_hold,
            _pad: [0.0; 2],
        }
    }

    /// The whole leg as one rigid body hinged at the hip (knee straight): its moment of inertia
    /// about the hip (kg·m², without armature) and `m·g·d` (N·m/rad), d the hip-to-COM distance.
    pub fn rigid_leg_pendulum(&self) -> (f32, f32) {
        let l1 = self.thigh_length;
        let i_thigh = self.thigh_inertia + self.thigh_mass * self.thigh_com.powi(2);
        let d_shank = l1 + self.shank_com;
        let i_shank = self.shank_inertia + self.shank_mass * d_shank.powi(2);
        let mgd = self.gravity * (self.thigh_mass * self.thigh_com + self.shank_mass * d_shank);
        (i_thigh + i_shank, mgd)
    }

    /// m: the height of the trunk's centre of mass above flat ground when standing with straight,
    /// vertical legs, feet just touching.
    pub fn standing_height(&self) -> f32 {
        self.thigh_length + self.shank_length + self.foot_radius
    }
}
