//! Per-instance data: the plain `#[repr(C)]` structs that the CPU step mutates and that the GPU
//! kernels upload, step and read back unchanged. No behaviour lives here.

use crate::model::{NDOF, NLEGS};

/// Contact slots: one tangential-slip state and one contact bit each.
pub const NCONTACTS: usize = 16;
/// Slot of leg `i`'s foot.
pub const fn foot_slot(leg: usize) -> usize {
    leg
}
/// Slot of leg `i`'s knee.
pub const fn knee_slot(leg: usize) -> usize {
    4 + leg
}
/// Slot of leg `i`'s shank against a terrain corner.
pub const fn shank_slot(leg: usize) -> usize {
    8 + leg
}
/// Slot of trunk corner `j` (0 front-bottom, 1 rear-bottom, 2 front-top, 3 rear-top).
pub const fn trunk_slot(corner: usize) -> usize {
    12 + corner
}
/// Contact bits of the four trunk corners.
pub const TRUNK_CONTACT_MASK: u32 = 0xF000;

/// `State::status` bit: the trunk touched the ground or pitched past the limit.
pub const STATUS_FELL: u32 = 1;
/// `State::status` bit: the state became non-finite or blew up; the instance is frozen.
pub const STATUS_DIVERGED: u32 = 2;
/// `State::status` bit: the trunk reached the terrain's goal line before any fall.
pub const STATUS_CROSSED: u32 = 4;
/// `State::status` bit: the robot was still standing `sim.success_hold` s after its trunk reached
/// the goal line: the episode succeeded. Set whether or not the episode then stops; a later fall
/// (in a run that goes on) sets `STATUS_FELL` beside it but does not undo the success.
pub const STATUS_STOOD: u32 = 8;
/// `State::status` bit: the episode's outcome was decided (it stood, see [`STATUS_STOOD`]) and
/// its instance carries [`FLAG_STOP_WHEN_DECIDED`], so it is no longer stepped.
pub const STATUS_STOPPED: u32 = 16;
/// An instance with any of these bits set is no longer stepped.
pub const STATUS_FROZEN: u32 = STATUS_FELL | STATUS_DIVERGED | STATUS_STOPPED;

/// The mechanical state of one instance.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct State {
    /// Generalised coordinates, in [`crate::model::COORDINATE_NAMES`] order.
    pub q: [f32; NDOF],
    /// Generalised velocities, same order.
    pub qd: [f32; NDOF],
    /// Tangential elastic displacement of each contact's stiction spring, m.
    pub slip: [f32; NCONTACTS],
    /// s since the episode started.
    pub time: f32,
    /// `STATUS_*` bits.
    pub status: u32,
    /// Contact bits of the last step (bit = slot).
    pub contacts: u32,
    /// Steps taken.
    pub steps: u32,
}

/// The neural controller's state of one instance (Matsuoka oscillators and reflex timers).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct NeuralState {
    /// Inner states u_e per leg (eq. 1).
    pub u_e: [f32; NLEGS],
    /// Inner states u_f per leg.
    pub u_f: [f32; NLEGS],
    /// Self-inhibition v_e per leg.
    pub v_e: [f32; NLEGS],
    /// Self-inhibition v_f per leg.
    pub v_f: [f32; NLEGS],
    /// s since the flexor response of each leg was triggered (eq. 9); negative when inactive.
    pub flexor_timer: [f32; NLEGS],
    /// 1.0 while the leg's last stumble triggered the extensor response (eq. 8), else 0.
    pub extensor_active: [f32; NLEGS],
    /// Each leg's phase for the knee PD of eq. (4), a `KNEE_*` code of the controller: supporting
    /// (after a touchdown, or armed for the next swing) or swinging (lifting off, or airborne).
    pub knee_phase: [f32; NLEGS],
}

/// Episode metrics of one instance, accumulated by the step.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Metrics {
    /// m, trunk x at the start.
    pub x_start: f32,
    /// m, trunk x now minus at the start.
    pub distance: f32,
    /// s, time of the fall; negative if none.
    pub t_fall: f32,
    /// s, time the goal line was crossed; negative if never.
    pub t_cross: f32,
    /// J, Joule loss in the motor windings.
    pub joule: f32,
    /// s stepped while not frozen.
    pub alive_time: f32,
    /// m, the largest trunk x reached.
    pub x_max: f32,
    /// Padding.
    pub _pad: f32,
    /// Touchdowns per leg.
    pub touchdowns: [u32; NLEGS],
    /// s, time of each leg's first touchdown.
    pub first_touchdown: [f32; NLEGS],
    /// s, time of each leg's last touchdown.
    pub last_touchdown: [f32; NLEGS],
    /// s of foot contact per leg since its first touchdown.
    pub stance_time: [f32; NLEGS],
    /// `stance_time` at the leg's last touchdown: the stance within the gait window.
    pub stance_window: [f32; NLEGS],
}

impl Metrics {
    /// Fresh metrics for an instance that starts at trunk x = `x_start`.
    pub fn new(x_start: f32) -> Self {
        Self {
            x_start,
            distance: 0.0,
            t_fall: -1.0,
            t_cross: -1.0,
            joule: 0.0,
            alive_time: 0.0,
            x_max: x_start,
            _pad: 0.0,
            touchdowns: [0; NLEGS],
            first_touchdown: [-1.0; NLEGS],
            last_touchdown: [-1.0; NLEGS],
            stance_time: [0.0; NLEGS],
            stance_window: [0.0; NLEGS],
        }
    }
}

/// Which controller drives an instance.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ControllerKind {
    /// Zero joint torques: a passive mechanism.
    None = 0,
    /// Joint PD holding the standing posture.
    Stand = 1,
    /// The paper's CPG network with reflexes and the knee PD.
    Cpg = 2,
}

impl ControllerKind {
    /// From the `InstanceParams::controller` code.
    pub fn from_code(c: u32) -> Self {
        match c {
            1 => Self::Stand,
            2 => Self::Cpg,
            _ => Self::None,
        }
    }
}

/// `InstanceParams::flags` bit: the trunk is held fixed in the air.
pub const FLAG_FIX_BASE: u32 = 1;
/// `InstanceParams::flags` bit: stop stepping the instance once its outcome is decided, when it
/// has stood `sim.success_hold` s past the goal line (a fall always stops an instance). The
/// campaign, `evaluate` and the experiments set it, so that a batch spends no steps on walking
/// past the goal; `simulate` does not, so that its traces and gait metrics run the whole duration.
pub const FLAG_STOP_WHEN_DECIDED: u32 = 2;

/// What distinguishes one instance from another besides its state and gains.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct InstanceParams {
    /// Index into the batch's terrain set.
    pub terrain: u32,
    /// A [`ControllerKind`] code.
    pub controller: u32,
    /// `FLAG_*` bits.
    pub flags: u32,
    /// Reflex bits (`REFLEX_*` in the controller).
    pub reflexes: u32,
}
