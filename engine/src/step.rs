//! One time step of one instance: a fixed sequence of stage functions over the read-only model
//! and the instance's own state. The GPU kernels mirror each stage under the same name.
//!
//! 1. [`kinematics`](crate::kinematics::kinematics) — joint positions and link rates;
//! 2. [`contact_forces`](crate::contact::contact_forces) — penalty contact forces and sensors;
//! 3. [`controller`](crate::controller::controller) — commanded joint torques, neural update;
//! 4. [`actuators`](crate::actuator::actuators) — torque limits, Joule power;
//! 5. [`passive`](crate::actuator::passive) — motor damping, knee end stops;
//! 6. [`mass_matrix_and_bias`](crate::dynamics::mass_matrix_and_bias) and
//!    [`solve_accelerations`](crate::dynamics::solve_accelerations) — forward dynamics;
//! 7. [`integrate`] — semi-implicit (symplectic) Euler: `q̇ₙ₊₁ = q̇ₙ + dt·q̈ₙ`,
//!    `qₙ₊₁ = qₙ + dt·q̇ₙ₊₁`, with the motor damping implicit in q̇ₙ₊₁;
//! 8. [`check_status`] — divergence (the new state is discarded and the instance frozen), falls,
//!    the goal line;
//! 9. [`accumulate_metrics`] — the episode's metrics.

use crate::actuator::{JointTorques, actuators, passive};
use crate::contact::{ContactForces, TerrainView, contact_forces};
use crate::controller::{Feeds, controller};
use crate::dynamics::{mass_matrix_and_bias, solve_accelerations};
use crate::gains::Gains;
use crate::kinematics::kinematics;
use crate::model::{ModelConsts, NDOF, NLEGS, hip_index, knee_index};
use crate::state::{
    FLAG_FIX_BASE, FLAG_STOP_WHEN_DECIDED, InstanceParams, Metrics, NeuralState, STATUS_CROSSED,
    STATUS_DIVERGED, STATUS_FELL, STATUS_FROZEN, STATUS_STOOD, STATUS_STOPPED, State,
    TRUNK_CONTACT_MASK, foot_slot,
};

/// What a step measured, for traces and tests (the step itself keeps only the state).
#[derive(Clone, Copy, Debug, Default)]
pub struct StepReport {
    /// The contact stage's forces and bits.
    pub contact: ContactForces,
    /// Delivered joint torques `[hip, knee]` per leg, N·m.
    pub torque: JointTorques,
    /// The controller's feeds and N_Tr.
    pub feeds: Feeds,
    /// W, Joule power of the windings.
    pub joule_power: f32,
    /// The accelerations q̈.
    pub qdd: [f32; NDOF],
}

/// The number of steps of `dt` in an episode of `duration` s: the one rounding rule that
/// `simulate`, the experiments and the campaign share (to the nearest step, so that 8 s at 0.5 ms
/// is 16,000 steps, not 15,999). Callers bound the result.
pub fn steps_in(duration: f64, dt: f64) -> f64 {
    (duration / dt).round()
}

/// Touchdowns closer together than this (s) are one touchdown (contact chatter at landing).
pub const TOUCHDOWN_DEBOUNCE: f32 = 0.15;

/// Advances one instance by one step. A frozen instance (fell or diverged) is left untouched.
#[inline]
pub fn step(
    c: &ModelConsts,
    terrain: &TerrainView,
    params: &InstanceParams,
    gains: &Gains,
    state: &mut State,
    neural: &mut NeuralState,
    metrics: &mut Metrics,
) -> StepReport {
    let mut report = StepReport::default();
    if state.status & STATUS_FROZEN != 0 {
        return report;
    }
    if !state_is_sane(c, &state.q, &state.qd) {
        state.status |= STATUS_DIVERGED;
        return report;
    }
    let kin = kinematics(c, &state.q, &state.qd);
    let mut tau = [0.0f32; NDOF];
    let mut slip = state.slip;
    report.contact = contact_forces(c, terrain, &kin, &mut slip, &mut tau);
    let mut new_neural = *neural;
    let (command, feeds) = controller(
        c,
        params,
        gains,
        &state.q,
        &state.qd,
        &kin,
        &report.contact,
        &mut new_neural,
    );
    report.feeds = feeds;
    let (torque, power) = actuators(c, &command);
    report.torque = torque;
    report.joule_power = power;
    for i in 0..NLEGS {
        tau[hip_index(i)] += torque[i][0];
        tau[knee_index(i)] += torque[i][1];
    }
    passive(c, &state.q, &state.qd, &mut tau);
    let (mm, bias) = mass_matrix_and_bias(c, &kin);
    for (t, b) in tau.iter_mut().zip(bias.iter()) {
        *t -= b;
    }
    let fix_base = params.flags & FLAG_FIX_BASE != 0;
    let qdd = solve_accelerations(
        &mm,
        &tau,
        [c.dt * c.hip_damping, c.dt * c.knee_damping],
        fix_base,
    );
    report.qdd = qdd;
    let (q, qd) = integrate(c, &state.q, &state.qd, &qdd, fix_base);
    if !state_is_sane(c, &q, &qd) || !neural_is_finite(&new_neural) {
        state.status |= STATUS_DIVERGED;
        return report;
    }
    state.q = q;
    state.qd = qd;
    state.slip = slip;
    *neural = new_neural;
    state.time += c.dt;
    state.steps += 1;
    let prev_contacts = state.contacts;
    state.contacts = report.contact.contacts;
    check_status(c, terrain, params, state, metrics);
    accumulate_metrics(c, state, prev_contacts, metrics, power);
    report
}

/// Semi-implicit Euler (see the module doc). With `fix_base` the trunk does not move.
#[inline(always)]
pub fn integrate(
    c: &ModelConsts,
    q: &[f32; NDOF],
    qd: &[f32; NDOF],
    qdd: &[f32; NDOF],
    fix_base: bool,
) -> ([f32; NDOF], [f32; NDOF]) {
    let mut nq = *q;
    let mut nqd = *qd;
    for j in 0..NDOF {
        nqd[j] = qd[j] + c.dt * qdd[j];
    }
    if fix_base {
        nqd[0] = 0.0;
        nqd[1] = 0.0;
        nqd[2] = 0.0;
    }
    for j in 0..NDOF {
        nq[j] = q[j] + c.dt * nqd[j];
    }
    (nq, nqd)
}

/// Finite and within the blow-up bound, tested on the bit patterns (so that the GPU, whose
/// compilers may assume no NaN, can test the same way): an exponent field of all ones is NaN or
/// infinity.
#[inline(always)]
pub fn state_is_sane(c: &ModelConsts, q: &[f32; NDOF], qd: &[f32; NDOF]) -> bool {
    let mut ok = true;
    for j in 0..NDOF {
        ok &= is_finite_bits(q[j]) && is_finite_bits(qd[j]);
        ok &= q[j].abs() <= c.blowup && qd[j].abs() <= c.blowup;
    }
    ok
}

#[inline(always)]
fn is_finite_bits(x: f32) -> bool {
    x.to_bits() & 0x7f80_0000 != 0x7f80_0000
}

fn neural_is_finite(n: &NeuralState) -> bool {
    bytemuck::cast_slice::<NeuralState, f32>(std::slice::from_ref(n))
        .iter()
        .all(|&x| is_finite_bits(x))
}

/// Falls (trunk contact, or pitch beyond the limit), the goal line, and success: still standing
/// `success_hold` s after the goal line (then, under `FLAG_STOP_WHEN_DECIDED`, the episode stops).
#[inline(always)]
pub fn check_status(
    c: &ModelConsts,
    terrain: &TerrainView,
    params: &InstanceParams,
    state: &mut State,
    m: &mut Metrics,
) {
    let fell = state.contacts & TRUNK_CONTACT_MASK != 0 || state.q[2].abs() > c.pitch_limit;
    if fell {
        state.status |= STATUS_FELL;
        m.t_fall = state.time;
    } else if state.status & STATUS_CROSSED == 0 && state.q[0] >= terrain.goal_x {
        state.status |= STATUS_CROSSED;
        m.t_cross = state.time;
    } else if state.status & (STATUS_CROSSED | STATUS_STOOD | STATUS_FELL) == STATUS_CROSSED
        && state.time - m.t_cross >= c.success_hold
    {
        state.status |= STATUS_STOOD;
        if params.flags & FLAG_STOP_WHEN_DECIDED != 0 {
            state.status |= STATUS_STOPPED;
        }
    }
}

/// Touchdowns before this time (s) are not counted: the robot is still settling from its start.
pub const GAIT_SETTLE: f32 = 1.0;

/// The episode's running metrics: distance, Joule loss, and per-leg touchdowns for the gait
/// (period, duty factor). `prev_contacts` are the contact bits of the step before.
#[inline(always)]
pub fn accumulate_metrics(
    c: &ModelConsts,
    state: &State,
    prev_contacts: u32,
    m: &mut Metrics,
    joule_power: f32,
) {
    m.alive_time += c.dt;
    m.joule += joule_power * c.dt;
    m.distance = state.q[0] - m.x_start;
    m.x_max = m.x_max.max(state.q[0]);
    if state.time < GAIT_SETTLE {
        return;
    }
    for i in 0..NLEGS {
        let bit = 1 << foot_slot(i);
        let down = state.contacts & bit != 0;
        let landed = down && prev_contacts & bit == 0;
        if landed
            && (m.last_touchdown[i] < 0.0 || state.time - m.last_touchdown[i] > TOUCHDOWN_DEBOUNCE)
        {
            if m.touchdowns[i] == 0 {
                m.first_touchdown[i] = state.time;
            }
            m.touchdowns[i] += 1;
            m.last_touchdown[i] = state.time;
            m.stance_window[i] = m.stance_time[i];
        }
        if m.touchdowns[i] > 0 && down {
            m.stance_time[i] += c.dt;
        }
    }
}
