//! Per-instance data: the plain `#[repr(C)]` structs that the CPU step mutates and that the GPU
//! kernels upload, step and read back unchanged. No behaviour lives here.
//!
//! Each struct is generic over the step's number type ([`Real`]): `StateOf<f32>` ([`State`]) is
//! one instance, as the kernels and every caller see it; `StateOf<Lanes<N>>` is a chunk of N
//! instances, word for word the same layout with every word widened to N lanes, so that
//! [`crate::lanes`] moves instances in and out of a chunk by a plain transposition of words.

use crate::model::{NDOF, NLEGS};
use crate::real::{LaneU32, Lanes, Real};

/// The `Pod`/`Zeroable` impls of a per-instance struct at width 1 and at every lane width.
macro_rules! pod_at_every_width {
    ($($ty:ident),*) => {$(
        // SAFETY: `repr(C)`, every field an `f32`/`u32` (or an array of them) at width 1, and a
        // `Lanes<N>`/`U32Lanes<N>` (`[f32; N]`/`[u32; N]`) at width N: no padding, any bit
        // pattern valid.
        unsafe impl bytemuck::Zeroable for $ty<f32> {}
        unsafe impl bytemuck::Pod for $ty<f32> {}
        unsafe impl<const N: usize> bytemuck::Zeroable for $ty<Lanes<N>> {}
        unsafe impl<const N: usize> bytemuck::Pod for $ty<Lanes<N>> {}
    )*};
}
pod_at_every_width!(StateOf, NeuralOf, MetricsOf, DisturbanceOf);
// SAFETY: as above, every field a `u32` or a `U32Lanes<N>`.
unsafe impl bytemuck::Zeroable for ParamsOf<u32> {}
unsafe impl bytemuck::Pod for ParamsOf<u32> {}
unsafe impl<const N: usize> bytemuck::Zeroable for ParamsOf<crate::real::U32Lanes<N>> {}
unsafe impl<const N: usize> bytemuck::Pod for ParamsOf<crate::real::U32Lanes<N>> {}

/// How many sensed signals there are ([`crate::senses`]).
pub const NSIGNALS: usize = 7;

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
/// Whether slot `s` is a shank's (its walk is over the terrain's corners, the others' over its
/// profile).
pub const fn is_shank_slot(s: usize) -> bool {
    s >= shank_slot(0) && s < shank_slot(4)
}
/// Slot of trunk corner `j` (0 front-bottom, 1 rear-bottom, 2 front-top, 3 rear-top).
pub const fn trunk_slot(corner: usize) -> usize {
    12 + corner
}
/// Contact bits of the four trunk corners.
pub const TRUNK_CONTACT_MASK: u32 = 0xF000;
/// Contact bits of the four knees.
pub const KNEE_CONTACT_MASK: u32 = 0x00F0;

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

/// The mechanical state of one instance (or of a chunk's lanes).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StateOf<R: Real, U: LaneU32 = <R as Real>::U32> {
    /// Generalised coordinates, in [`crate::model::COORDINATE_NAMES`] order.
    pub q: [R; NDOF],
    /// Generalised velocities, same order.
    pub qd: [R; NDOF],
    /// Tangential elastic displacement of each contact's stiction spring, m.
    pub slip: [R; NCONTACTS],
    /// s since the episode started.
    pub time: R,
    /// `STATUS_*` bits.
    pub status: U,
    /// Contact bits of the last step (bit = slot).
    pub contacts: U,
    /// Steps taken.
    pub steps: U,
}

/// The mechanical state of one instance.
pub type State = StateOf<f32, u32>;

/// The neural state of one instance.
pub type NeuralState = NeuralOf<f32>;

/// The neural controller's state of one instance or chunk (Matsuoka oscillators and reflex
/// timers).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct NeuralOf<R: Real> {
    /// Inner states u_e per leg (eq. 1).
    pub u_e: [R; NLEGS],
    /// Inner states u_f per leg.
    pub u_f: [R; NLEGS],
    /// Self-inhibition v_e per leg.
    pub v_e: [R; NLEGS],
    /// Self-inhibition v_f per leg.
    pub v_f: [R; NLEGS],
    /// s since the flexor response of each leg was triggered (eq. 9); negative when inactive.
    pub flexor_timer: [R; NLEGS],
    /// 1.0 while the leg's last stumble triggered the extensor response (eq. 8), else 0.
    pub extensor_active: [R; NLEGS],
    /// Each leg's phase for the knee PD of eq. (4), a `KNEE_*` code of the controller: supporting
    /// (after a touchdown, or armed for the next swing) or swinging (lifting off, or airborne).
    pub knee_phase: [R; NLEGS],
    /// The sensed signals, in [`crate::senses::SignalId`] order (the senses stage's filters).
    pub sensed: [R; NSIGNALS],
}

impl<R: Real> NeuralOf<R> {
    /// Every word of the state, in field order.
    #[inline(always)]
    pub fn words(&self) -> &[R] {
        // SAFETY: `repr(C)` with every field an array of `R`: the struct is `7·NLEGS + NSIGNALS`
        // values of `R` in a row, no padding (test `lane_structs_are_their_instances_widened`).
        unsafe {
            core::slice::from_raw_parts(
                (self as *const Self).cast::<R>(),
                size_of::<Self>() / size_of::<R>(),
            )
        }
    }
}

/// Episode metrics of one instance.
pub type Metrics = MetricsOf<f32, u32>;

/// Episode metrics of one instance or chunk, accumulated by the step.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MetricsOf<R: Real, U: LaneU32 = <R as Real>::U32> {
    /// m, trunk x at the start.
    pub x_start: R,
    /// m, trunk x now minus at the start.
    pub distance: R,
    /// s, time of the fall; negative if none.
    pub t_fall: R,
    /// s, time the goal line was crossed; negative if never.
    pub t_cross: R,
    /// J, Joule loss in the motor windings.
    pub joule: R,
    /// s stepped while not frozen.
    pub alive_time: R,
    /// m, the largest trunk x reached.
    pub x_max: R,
    /// s with a knee on the ground (any knee; a brush against an edge lasts a millisecond or two).
    pub knee_time: R,
    /// Touchdowns per leg.
    pub touchdowns: [U; NLEGS],
    /// s, time of each leg's first touchdown.
    pub first_touchdown: [R; NLEGS],
    /// s, time of each leg's last touchdown.
    pub last_touchdown: [R; NLEGS],
    /// s of foot contact per leg since its first touchdown.
    pub stance_time: [R; NLEGS],
    /// `stance_time` at the leg's last touchdown: the stance within the gait window.
    pub stance_window: [R; NLEGS],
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
            knee_time: 0.0,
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
/// `InstanceParams::flags` bit: a robot that has had a knee on the ground for more than
/// [`KNEE_FALL_TIME`] s has fallen, as one whose trunk touches has. A robot that walks on its
/// feet at most brushes a knee against an edge (Table 1: 1 ms on a 1 cm block, none on the
/// paper's terrains); one that kneels onto a high block, or crawls, has not walked over it (a
/// kneeling table: 2.3 s on an 8 cm block). Frontier campaigns set it (`scenarios.knee_is_fall`).
pub const FLAG_KNEE_FALLS: u32 = 4;

/// `InstanceParams::flags` bit: the instance's gains carry a schedule or a blend. The stepper derives it
/// from the gains when it loads an instance ([`crate::schedule::flags_for`]), whatever the
/// caller set, so that the schedule stage tests one bit per step, not 96 words.
pub const FLAG_SCHEDULED: u32 = 8;

/// `InstanceParams::flags` bit: the instance's gains carry a blend (some shift not zero); set,
/// with [`FLAG_SCHEDULED`], by the stepper from the gains ([`crate::schedule::flags_for`]).
pub const FLAG_BLENDED: u32 = 16;

/// The flags a run carries for "a knee on the ground is a fall" set or not.
pub const fn knee_fall_flag(on: bool) -> u32 {
    if on { FLAG_KNEE_FALLS } else { 0 }
}
/// s of knee contact (`MetricsOf::knee_time`) beyond which `FLAG_KNEE_FALLS` marks a fall: a
/// sixth of a gait cycle, a knee resting on the ground rather than brushing an edge.
pub const KNEE_FALL_TIME: f32 = 0.1;

/// What distinguishes one instance from another besides its state and gains.
pub type InstanceParams = ParamsOf<u32>;

/// What distinguishes one instance (or each lane of a chunk: `U` = [`crate::real::U32Lanes`])
/// from another besides its state and gains.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ParamsOf<U: LaneU32> {
    /// Index into the batch's terrain set.
    pub terrain: U,
    /// A [`ControllerKind`] code.
    pub controller: U,
    /// `FLAG_*` bits.
    pub flags: U,
    /// Reflex bits (`REFLEX_*` in the controller).
    pub reflexes: U,
}

/// The world's disturbances of one instance.
pub type Disturbance = DisturbanceOf<f32, u32>;

/// What the world does to one instance (or to each lane of a chunk) beyond its terrain: the
/// ground's friction, a payload on the trunk and a push. Per instance, so one batch mixes them.
/// All zero (`Default`) is the model's own ground and robot, undisturbed, bit for bit.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DisturbanceOf<R: Real, U: LaneU32 = <R as Real>::U32> {
    /// μ, the ground's Coulomb friction coefficient; 0: the model's `contact.friction`.
    pub friction: R,
    /// kg added at the trunk's centre of mass; the trunk's inertia grows in proportion, as if
    /// the load were spread like the trunk. 0 when none.
    pub payload: R,
    /// m/s², the push's Δv over its duration (positive forward): while it lasts, the trunk is
    /// pushed horizontally by the whole robot's mass (payload included) times this. 0: none.
    pub push_accel: R,
    /// Padding.
    pub _pad: R,
    /// The step (`State::steps`) at which the push starts.
    pub push_first_step: U,
    /// How many steps it lasts (0: no push).
    pub push_steps: U,
    /// Padding.
    pub _pad_u: [U; 2],
}
