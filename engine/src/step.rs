//! One time step of one instance (or of a chunk of instances in SIMD lanes, the same code): a
//! fixed sequence of stage functions over the read-only model and the instances' own state. The GPU
//! kernels mirror each stage under the same name.
//!
//! 1. [`kinematics`] — joint positions and link rates;
//! 2. [`contact_forces`] — penalty contact forces and sensors;
//! 3. [`push`] — the push on the trunk, while it lasts;
//! 4. [`schedule_gains`] — the gain table moved by the sensed signals (the table itself where it
//!    has no schedule);
//! 5. [`controller`] — commanded joint torques, neural update;
//! 6. [`senses`] — the sensed signals, filtered;
//! 7. [`actuators`] — torque limits, Joule power;
//! 8. [`passive`] — motor damping, knee end stops;
//! 9. [`mass_matrix_and_bias`] (with the payload) and
//!    [`solve_accelerations`] — forward dynamics;
//! 10. [`integrate`] — semi-implicit (symplectic) Euler: `q̇ₙ₊₁ = q̇ₙ + dt·q̈ₙ`,
//!     `qₙ₊₁ = qₙ + dt·q̇ₙ₊₁`, with the motor damping implicit in q̇ₙ₊₁;
//! 11. [`check_status`] — divergence (the new state is discarded and the instance frozen), falls,
//!     the goal line;
//! 12. [`accumulate_metrics`] — the episode's metrics.
//!
//! The world's per-instance disturbances ([`crate::state::Disturbance`]: friction, payload,
//! push) are the stages' inputs beside the model.

use crate::actuator::{JointTorquesOf, actuators, passive};
use crate::contact::{
    ContactForcesOf, ContactHints, TerrainLanes, TerrainView, contact_forces_into,
};
use crate::controller::{FeedsOf, controller};
use crate::dynamics::{mass_matrix_and_bias, solve_accelerations};
use crate::gains::{GainLanes, Gains};
use crate::kinematics::kinematics;
use crate::model::{ModelConsts, NDOF, NLEGS, hip_index, knee_index};
use crate::real::{LaneMask, LaneU32, Real};
use crate::schedule::schedule_gains;
use crate::senses::senses;
use crate::state::{
    Disturbance, DisturbanceOf, FLAG_FIX_BASE, FLAG_KNEE_FALLS, FLAG_STOP_WHEN_DECIDED,
    InstanceParams, KNEE_CONTACT_MASK, KNEE_FALL_TIME, Metrics, MetricsOf, NeuralOf, NeuralState,
    ParamsOf, STATUS_CROSSED, STATUS_DIVERGED, STATUS_FELL, STATUS_FROZEN, STATUS_STOOD,
    STATUS_STOPPED, State, StateOf, TRUNK_CONTACT_MASK, foot_slot,
};

/// What a step measured, for traces and tests (the step itself keeps only the state).
#[derive(Clone, Copy, Debug, Default)]
pub struct StepReportOf<R: Real> {
    /// The contact stage's forces and bits.
    pub contact: ContactForcesOf<R>,
    /// Delivered joint torques `[hip, knee]` per leg, N·m.
    pub torque: JointTorquesOf<R>,
    /// The controller's feeds and N_Tr.
    pub feeds: FeedsOf<R>,
    /// W, Joule power of the windings.
    pub joule_power: R,
    /// The accelerations q̈.
    pub qdd: [R; NDOF],
    /// N, the push's horizontal force on the trunk in this step (0 outside its window).
    pub push_force: R,
    /// The neural state the controller advanced to (what the lanes that committed now hold).
    pub neural: NeuralOf<R>,
    /// The gains the controller ran on: the table scheduled by the sensed signals. With
    /// `TRACE`, every lane's; without, the schedule stage's scratch (written only where a lane
    /// has a schedule).
    pub gains: GainLanes<R>,
}

/// What one instance's step measured.
pub type StepReport = StepReportOf<f32>;

pub use crate::model::steps_in;

/// Touchdowns closer together than this (s) are one touchdown (contact chatter at landing).
pub const TOUCHDOWN_DEBOUNCE: f32 = 0.15;

/// One instance's data for the step, or a chunk's in SIMD lanes: MuJoCo's `mjData` beside the
/// read-only model ([`ModelConsts`]). The step reads what the world and the table give it
/// (terrain, flags, disturbances, gains) and advances what it carries from step to step (the
/// mechanical state, the neural state, the episode's metrics).
#[derive(Clone, Copy, Debug)]
pub struct DataOf<'t, R: Real> {
    /// The ground under each lane.
    pub terrain: TerrainLanes<'t, R>,
    /// Terrain index, controller, flags (with [`crate::state::FLAG_SCHEDULED`] derived from
    /// the gains' schedule), reflexes.
    pub params: ParamsOf<R::U32>,
    /// The world's disturbances: friction, payload, push.
    pub disturbance: DisturbanceOf<R>,
    /// The gain table, with its schedule.
    pub gains: GainLanes<R>,
    /// Which of the table's Δ and blend shifts are non-zero in some lane
    /// ([`crate::schedule::schedule_terms`] of `gains`, or of words that have since left: a
    /// word zero in every lane adds nothing, named or not).
    pub terms: crate::schedule::ScheduleTerms,
    /// The mechanical state.
    pub state: StateOf<R>,
    /// The CPGs' state and the sensed signals.
    pub neural: NeuralOf<R>,
    /// The episode's metrics so far.
    pub metrics: MetricsOf<R>,
}

/// One instance's data.
pub type Data<'t> = DataOf<'t, f32>;

impl<'t> Data<'t> {
    /// One instance's data on `terrain`, its inputs in the step's form: the gain table as the
    /// stages read it, and the schedule flag derived from it once.
    pub fn new(
        terrain: &TerrainView<'t>,
        params: &InstanceParams,
        disturbance: &Disturbance,
        gains: &Gains,
        state: State,
        neural: NeuralState,
        metrics: Metrics,
    ) -> Self {
        Self {
            terrain: TerrainLanes::one(terrain),
            params: InstanceParams {
                flags: crate::schedule::flags_for(params.flags, gains),
                ..*params
            },
            disturbance: *disturbance,
            gains: gains.lanes(),
            terms: crate::schedule::schedule_terms(&gains.lanes()),
            state,
            neural,
            metrics,
        }
    }
}

/// Advances one instance by one step. A frozen instance (fell or diverged) is left untouched.
/// This is [`step_lanes`] at width 1.
#[inline]
pub fn step(c: &ModelConsts, d: &mut Data) -> StepReport {
    let mut report = StepReport::default();
    step_lanes::<f32, true>(c, d, None, &mut report);
    report
}

/// Lanes whose `bits` word has any of `flag`.
#[inline(always)]
fn has<R: Real>(bits: R::U32, flag: u32) -> R::Mask {
    (bits & R::U32::splat(flag)).nonzero()
}

/// `bits | flag` in the lanes of `m`.
#[inline(always)]
fn set_bits<R: Real>(m: R::Mask, bits: R::U32, flag: u32) -> R::U32 {
    R::U32::select(m, bits | R::U32::splat(flag), bits)
}

/// Advances every lane of a chunk (one instance per lane, on its lane of `d.terrain`) by one
/// step. Lanes that are frozen (fell, diverged or stopped) are left untouched. With `TRACE`,
/// `report` receives the stages' outputs (of the lanes that stepped; it is left as it was when no
/// lane steps); without, only its contact forces and neural state are written (the stages'
/// scratch); `hints` speeds up the contact stage's terrain walks (see
/// [`crate::contact::ContactHints`]) without changing its result.
#[inline(always)]
pub fn step_lanes<R: Real, const TRACE: bool>(
    c: &ModelConsts,
    d: &mut DataOf<R>,
    hints: Option<&mut ContactHints<R>>,
    report: &mut StepReportOf<R>,
) {
    let DataOf {
        terrain,
        params,
        disturbance,
        gains,
        terms,
        state,
        neural,
        metrics,
    } = d;
    let (terrain, params, disturbance, gains) = (&*terrain, &*params, &*disturbance, &*gains);
    let live = !has::<R>(state.status, STATUS_FROZEN);
    if !live.any() {
        return;
    }
    let sane = state_is_sane(c, &state.q, &state.qd);
    state.status = set_bits::<R>(live & !sane, state.status, STATUS_DIVERGED);
    let live = live & sane;
    if !live.any() {
        return;
    }
    let kin = kinematics(c, &state.q, &state.qd);
    let mut tau = [R::splat(0.0); NDOF];
    let mut slip = state.slip;
    let mu = friction(c, disturbance);
    // The contact stage writes its forces into the report in every step (its scratch, with or
    // without TRACE), so that a chunk's 2 KB of them are neither cleared nor copied.
    contact_forces_into(
        c,
        mu,
        terrain,
        &kin,
        &mut slip,
        &mut tau,
        hints,
        &mut report.contact,
    );
    let contact = &report.contact;
    let pushed = push(c, disturbance, state.steps, &mut tau);
    // The report is the controller's scratch too: the neural state before stays where it is,
    // with no copy, for the lanes that will not commit.
    let g = schedule_gains(
        gains,
        params.flags,
        terms,
        &neural.sensed,
        &mut report.gains,
    );
    let (command, feeds) = controller(
        c,
        params,
        g,
        &state.q,
        &state.qd,
        &kin,
        contact,
        neural,
        &mut report.neural,
    );
    if TRACE && std::ptr::eq(g, gains) {
        report.gains = *gains;
    }
    senses(
        c,
        terrain,
        state.steps,
        &kin,
        contact,
        neural,
        &mut report.neural,
    );
    let new_neural = &report.neural;
    let (torque, power) = actuators(c, &command);
    if TRACE {
        report.push_force = pushed;
        report.feeds = feeds;
        report.torque = torque;
        report.joule_power = power;
    }
    for i in 0..NLEGS {
        tau[hip_index(i)] += torque[i][0];
        tau[knee_index(i)] += torque[i][1];
    }
    passive(c, &state.q, &state.qd, &mut tau);
    let (mm, bias) = mass_matrix_and_bias(c, disturbance.payload, &kin);
    for (t, b) in tau.iter_mut().zip(bias.iter()) {
        *t -= *b;
    }
    let fix_base = has::<R>(params.flags, FLAG_FIX_BASE);
    let qdd = solve_accelerations(
        &mm,
        &tau,
        [c.dt * c.hip_damping, c.dt * c.knee_damping],
        fix_base,
    );
    if TRACE {
        report.qdd = qdd;
    }
    let (q, qd) = integrate(c, &state.q, &state.qd, &qdd, fix_base);
    let ok = state_is_sane(c, &q, &qd) & neural_is_finite(new_neural);
    state.status = set_bits::<R>(live & !ok, state.status, STATUS_DIVERGED);
    let commit = live & ok;
    if !commit.any() {
        return;
    }
    let next = Committed {
        q: &q,
        qd: &qd,
        slip: &slip,
        neural: new_neural,
        contacts: contact.contacts,
    };
    // Most steps every lane commits: the same selects with a constant mask fold to plain stores.
    let prev_contacts = if commit.all() {
        commit_step(c, R::Mask::splat(true), &next, state, neural)
    } else {
        commit_step(c, commit, &next, state, neural)
    };
    check_status(c, terrain.goal_x, params, state, metrics, commit);
    accumulate_metrics(c, state, prev_contacts, metrics, power, commit);
}

/// A step's new state, before it is committed.
struct Committed<'a, R: Real> {
    q: &'a [R; NDOF],
    qd: &'a [R; NDOF],
    slip: &'a [R; crate::state::NCONTACTS],
    neural: &'a NeuralOf<R>,
    contacts: R::U32,
}

/// Takes the step's new state in the lanes of `commit`, and the clock and step count with it;
/// returns the contact bits of the step before.
#[inline(always)]
fn commit_step<R: Real>(
    c: &ModelConsts,
    commit: R::Mask,
    next: &Committed<'_, R>,
    state: &mut StateOf<R>,
    neural: &mut NeuralOf<R>,
) -> R::U32 {
    for j in 0..NDOF {
        state.q[j] = R::select(commit, next.q[j], state.q[j]);
        state.qd[j] = R::select(commit, next.qd[j], state.qd[j]);
    }
    for (s, n) in state.slip.iter_mut().zip(next.slip) {
        *s = R::select(commit, *n, *s);
    }
    crate::controller::select_neural(commit, next.neural, neural);
    state.time = R::select(commit, state.time + R::splat(c.dt), state.time);
    state.steps = R::U32::select(commit, state.steps + R::U32::splat(1), state.steps);
    let prev_contacts = state.contacts;
    state.contacts = R::U32::select(commit, next.contacts, state.contacts);
    prev_contacts
}

/// The push stage: during the push's window of steps (`steps` counts the steps taken before this
/// one), its horizontal force on the trunk's centre of mass, the whole robot's mass (payload
/// included) times the push's Δv rate; its generalised force is on x alone. Outside the window,
/// and without a push, `tau` is left as it is. Returns the force applied.
#[inline(always)]
pub fn push<R: Real>(
    c: &ModelConsts,
    d: &DisturbanceOf<R>,
    steps: R::U32,
    tau: &mut [R; NDOF],
) -> R {
    let on = steps.wrapping_sub(d.push_first_step).lt(d.push_steps);
    if !on.any() {
        return R::splat(0.0);
    }
    let force = (R::splat(c.total_mass) + d.payload) * d.push_accel;
    tau[0] = R::select(on, tau[0] + force, tau[0]);
    R::select(on, force, R::splat(0.0))
}

/// The ground's μ of each lane: its disturbance's, or the model's where that is 0.
#[inline(always)]
pub fn friction<R: Real>(c: &ModelConsts, d: &DisturbanceOf<R>) -> R {
    R::select(
        d.friction.gt(R::splat(0.0)),
        d.friction,
        R::splat(c.friction),
    )
}

/// Semi-implicit Euler (see the module doc). In the lanes of `fix_base` the trunk does not move.
#[inline(always)]
pub fn integrate<R: Real>(
    c: &ModelConsts,
    q: &[R; NDOF],
    qd: &[R; NDOF],
    qdd: &[R; NDOF],
    fix_base: R::Mask,
) -> ([R; NDOF], [R; NDOF]) {
    let dt = R::splat(c.dt);
    let mut nq = *q;
    let mut nqd = *qd;
    for j in 0..NDOF {
        nqd[j] = qd[j] + dt * qdd[j];
    }
    for v in nqd.iter_mut().take(3) {
        *v = R::select(fix_base, R::splat(0.0), *v);
    }
    for j in 0..NDOF {
        nq[j] = q[j] + dt * nqd[j];
    }
    (nq, nqd)
}

/// Finite and within the blow-up bound, tested on the bit patterns (so that the GPU, whose
/// compilers may assume no NaN, can test the same way): the magnitude bits of a float order as
/// its magnitude, and NaN and infinity lie above every finite one. So for a positive bound `b`,
/// every `|x| ≤ b` and finite is the largest `bits(|x|)` `≤ min(bits(b), bits(f32::MAX))`: one
/// unsigned maximum a word, one compare in all.
#[inline(always)]
pub fn state_is_sane<R: Real>(c: &ModelConsts, q: &[R; NDOF], qd: &[R; NDOF]) -> R::Mask {
    let bound = R::U32::splat(blowup_bits(c.blowup));
    let magnitude = R::U32::splat(0x7fff_ffff);
    let mut top = R::U32::splat(0);
    for j in 0..NDOF {
        top = top
            .max(q[j].to_bits() & magnitude)
            .max(qd[j].to_bits() & magnitude);
    }
    !bound.lt(top)
}

/// The bit pattern [`state_is_sane`] compares magnitudes with: the blow-up bound's, or the
/// largest finite float's where that is smaller (an infinite bound still rejects infinity).
#[inline(always)]
pub fn blowup_bits(blowup: f32) -> u32 {
    blowup.to_bits().min(f32::MAX.to_bits())
}

/// Every word finite: the largest magnitude's bits below infinity's (as [`state_is_sane`]).
#[inline(always)]
fn neural_is_finite<R: Real>(n: &NeuralOf<R>) -> R::Mask {
    let magnitude = R::U32::splat(0x7fff_ffff);
    let mut top = R::U32::splat(0);
    for x in n.words() {
        top = top.max(x.to_bits() & magnitude);
    }
    top.lt(R::U32::splat(0x7f80_0000))
}

/// Falls (trunk contact, a knee's beyond `KNEE_FALL_TIME` under `FLAG_KNEE_FALLS`, or pitch
/// beyond the limit), the goal line (`goal_x` per lane), and
/// success: still standing `success_hold` s after the goal line (then, under
/// `FLAG_STOP_WHEN_DECIDED`, the episode stops). Only the lanes of `live` are judged.
#[inline(always)]
pub fn check_status<R: Real>(
    c: &ModelConsts,
    goal_x: R,
    params: &ParamsOf<R::U32>,
    state: &mut StateOf<R>,
    m: &mut MetricsOf<R>,
    live: R::Mask,
) {
    let knee_down =
        has::<R>(params.flags, FLAG_KNEE_FALLS) & m.knee_time.gt(R::splat(KNEE_FALL_TIME));
    let fell = live
        & (has::<R>(state.contacts, TRUNK_CONTACT_MASK)
            | knee_down
            | state.q[2].abs().gt(R::splat(c.pitch_limit)));
    let crosses = live & !fell & !has::<R>(state.status, STATUS_CROSSED) & state.q[0].ge(goal_x);
    let decided = state.status & R::U32::splat(STATUS_CROSSED | STATUS_STOOD | STATUS_FELL);
    let stands = live
        & !fell
        & !crosses
        & decided.eq(R::U32::splat(STATUS_CROSSED))
        & (state.time - m.t_cross).ge(R::splat(c.success_hold));
    let stops = stands & has::<R>(params.flags, FLAG_STOP_WHEN_DECIDED);
    state.status = set_bits::<R>(fell, state.status, STATUS_FELL);
    m.t_fall = R::select(fell, state.time, m.t_fall);
    state.status = set_bits::<R>(crosses, state.status, STATUS_CROSSED);
    m.t_cross = R::select(crosses, state.time, m.t_cross);
    state.status = set_bits::<R>(stands, state.status, STATUS_STOOD);
    state.status = set_bits::<R>(stops, state.status, STATUS_STOPPED);
}

/// Touchdowns before this time (s) are not counted: the robot is still settling from its start.
pub const GAIT_SETTLE: f32 = 1.0;

/// The episode's running metrics: distance, Joule loss, and per-leg touchdowns for the gait
/// (period, duty factor). `prev_contacts` are the contact bits of the step before. Only the lanes
/// of `live` accumulate.
#[inline(always)]
pub fn accumulate_metrics<R: Real>(
    c: &ModelConsts,
    state: &StateOf<R>,
    prev_contacts: R::U32,
    m: &mut MetricsOf<R>,
    joule_power: R,
    live: R::Mask,
) {
    let dt = R::splat(c.dt);
    m.alive_time = R::select(live, m.alive_time + dt, m.alive_time);
    m.joule = R::select(live, m.joule + joule_power * dt, m.joule);
    m.distance = R::select(live, state.q[0] - m.x_start, m.distance);
    m.x_max = R::select(live, m.x_max.max(state.q[0]), m.x_max);
    let knee = live & has::<R>(state.contacts, KNEE_CONTACT_MASK);
    m.knee_time = R::select(knee, m.knee_time + dt, m.knee_time);
    let settled = live & state.time.ge(R::splat(GAIT_SETTLE));
    if !settled.any() {
        return;
    }
    let zero_u = R::U32::splat(0);
    for i in 0..NLEGS {
        let bit = 1 << foot_slot(i);
        let down = has::<R>(state.contacts, bit);
        let landed = down & !has::<R>(prev_contacts, bit);
        let last = m.last_touchdown[i];
        let apart = last.lt(R::splat(0.0)) | (state.time - last).gt(R::splat(TOUCHDOWN_DEBOUNCE));
        let touchdown = settled & landed & apart;
        let first = touchdown & m.touchdowns[i].eq(zero_u);
        m.first_touchdown[i] = R::select(first, state.time, m.first_touchdown[i]);
        m.touchdowns[i] = R::U32::select(
            touchdown,
            m.touchdowns[i] + R::U32::splat(1),
            m.touchdowns[i],
        );
        m.last_touchdown[i] = R::select(touchdown, state.time, last);
        m.stance_window[i] = R::select(touchdown, m.stance_time[i], m.stance_window[i]);
        let stance = settled & !m.touchdowns[i].eq(zero_u) & down;
        m.stance_time[i] = R::select(stance, m.stance_time[i] + dt, m.stance_time[i]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::real::Lanes;

    /// The old two-part test: finite (exponent not all ones) and `|x| ≤ blowup`.
    fn finite_and_within(x: f32, blowup: f32) -> bool {
        x.to_bits() & 0x7f80_0000 != 0x7f80_0000 && x.abs() <= blowup
    }

    #[test]
    fn the_one_bit_test_of_sanity_is_finite_and_within_the_bound_for_every_kind_of_float() {
        let mut c = crate::compile::compile(&crate::Model::default()).unwrap();
        let specials = [
            0.0,
            -0.0,
            f32::from_bits(1),
            -f32::from_bits(1),
            f32::MIN_POSITIVE,
            1.0,
            -1.0,
            f32::MAX,
            f32::MIN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
            -f32::NAN,
            f32::from_bits(0x7f80_0001),
            f32::from_bits(0xff80_0001),
            f32::from_bits(0x7fff_ffff),
        ];
        let mut values = specials.to_vec();
        let mut rng = crate::starts::SplitMix64::new(7);
        for _ in 0..20_000 {
            values.push(f32::from_bits(rng.next_u64() as u32));
        }
        for blowup in [1e3, 1.0, 1e-30, f32::MAX, f32::INFINITY] {
            c.blowup = blowup;
            let mut edge = vec![blowup, -blowup];
            if blowup.is_finite() {
                let up = f32::from_bits(blowup.to_bits() + 1);
                let down = f32::from_bits(blowup.to_bits() - 1);
                edge.extend([up, -up, down, -down]);
            }
            for &x in values.iter().chain(&edge) {
                // One word at a time, in each of q and qd, the rest zero; and in a 16-lane chunk.
                for j in [0, NDOF - 1] {
                    let (mut q, mut qd) = ([0.0f32; NDOF], [0.0f32; NDOF]);
                    q[j] = x;
                    assert_eq!(
                        state_is_sane(&c, &q, &qd),
                        finite_and_within(x, blowup),
                        "q[{j}] = {x:e} ({:#010x}), blowup {blowup:e}",
                        x.to_bits()
                    );
                    (q[j], qd[j]) = (0.0, x);
                    assert_eq!(state_is_sane(&c, &q, &qd), finite_and_within(x, blowup));
                }
                let mut q = [Lanes::<16>([0.0; 16]); NDOF];
                let qd = q;
                q[3].0[5] = x;
                let sane = state_is_sane::<Lanes<16>>(&c, &q, &qd);
                assert_eq!(sane.lane(5), finite_and_within(x, blowup));
                assert!(sane.lane(4) && sane.lane(6), "the other lanes stay sane");
            }
        }
    }

    #[test]
    fn the_neural_state_is_finite_unless_one_of_its_words_is_nan_or_infinite() {
        let words = size_of::<NeuralState>() / 4;
        for w in 0..words {
            for (x, finite) in [
                (f32::MAX, true),
                (-f32::MAX, true),
                (-0.0, true),
                (f32::from_bits(1), true),
                (f32::INFINITY, false),
                (f32::NEG_INFINITY, false),
                (f32::NAN, false),
                (f32::from_bits(0xff80_0001), false),
            ] {
                let mut n = NeuralState::default();
                bytemuck::cast_slice_mut::<NeuralState, f32>(std::slice::from_mut(&mut n))[w] = x;
                assert_eq!(neural_is_finite(&n), finite, "word {w} = {x:e}");
            }
        }
    }
}
