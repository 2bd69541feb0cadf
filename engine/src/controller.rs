//! The controllers: `none` (passive), `stand` (a joint PD posture hold) and `cpg`, the paper's
//! neural system: a Matsuoka oscillator per hip (eqs. 1–2), reflexes fed into the oscillators
//! (eqs. 3, 5–10) and a PD knee (eq. 4).
//!
//! Sign conventions (the paper's Fig. 1b, see [`crate::kinematics`]): the hip angle θ is positive
//! with the leg swung forward (flexion); N_Tr > 0 is flexor torque (forward), N_Tr < 0 extensor
//! torque (backward, the supporting thrust). The paper's "body angle" in eq. (5) is positive
//! nose-down, so θ_vsr = θ − body angle = hip + pitch: the leg's angle from the vertical. The
//! paper's force sensor reads the force the leg exerts on the ground (f_z < 0 in the supporting
//! phase, f_x > 0 when a swinging leg is stopped by an obstacle ahead): the negative of the
//! ground reaction our contact stage reports.

use crate::actuator::JointTorquesOf;
use crate::contact::ContactForcesOf;
use crate::gains::{GainLanes, Gains};
use crate::kinematics::KinematicsOf;
use crate::model::{ModelConsts, NDOF, NLEGS, hip_index, knee_index};
use crate::real::{LaneMask, LaneU32, LaneVec2, Real};
use crate::state::{ControllerKind, NeuralOf, NeuralState, ParamsOf};

/// Reflex bit: tonic stretch reflex, eq. (3).
pub const REFLEX_TSR: u32 = 1;
/// Reflex bit: vestibulospinal response, eq. (5).
pub const REFLEX_VSR: u32 = 2;
/// Reflex bit: tendon response, eq. (6).
pub const REFLEX_TR: u32 = 4;
/// Reflex bit: extensor response, eq. (8).
pub const REFLEX_ER: u32 = 8;
/// Reflex bit: flexor response, eq. (9).
pub const REFLEX_FR: u32 = 16;
/// All five reflexes.
pub const REFLEX_ALL: u32 = 31;
/// Reflex names in bit order, as `--reflexes` takes them.
pub const REFLEX_NAMES: [&str; 5] = ["tsr", "vsr", "tr", "er", "fr"];

/// Parses `--reflexes`: `none`, `all`, or a comma list of `tsr,vsr,tr,er,fr`.
pub fn parse_reflexes(list: &str) -> Result<u32, String> {
    let list = list.trim();
    match list {
        "none" | "" => return Ok(0),
        "all" => return Ok(REFLEX_ALL),
        _ => {}
    }
    let mut bits = 0;
    for name in list.split(',') {
        let name = name.trim();
        match REFLEX_NAMES.iter().position(|n| *n == name) {
            Some(i) => bits |= 1 << i,
            None => {
                return Err(format!(
                    "unknown reflex \"{name}\": expected none, all, or a comma list of tsr,vsr,tr,er,fr"
                ));
            }
        }
    }
    Ok(bits)
}

/// The canonical comma list of a reflex mask (`none` or `all` where they apply).
pub fn reflex_list(bits: u32) -> String {
    if bits & REFLEX_ALL == 0 {
        return "none".into();
    }
    if bits & REFLEX_ALL == REFLEX_ALL {
        return "all".into();
    }
    REFLEX_NAMES
        .iter()
        .enumerate()
        .filter(|(i, _)| bits & (1 << i) != 0)
        .map(|(_, n)| *n)
        .collect::<Vec<_>>()
        .join(",")
}

/// The trot network's inter-leg links: each leg's extensor neuron is inhibited (w_ij) by the
/// extensor neurons of the two legs that move in antiphase with it (LF–RF, LH–RH, LF–LH, RF–RH);
/// the diagonals (LF–RH, RF–LH) are not linked and fall into phase through the others.
pub const TROT_NEIGHBOURS: [[usize; 2]; NLEGS] = [[1, 2], [0, 3], [3, 0], [2, 1]];

/// Support threshold, N: a leg whose lower link carries more vertical ground force than this is
/// in its supporting phase (the paper's f_z < 0).
pub const SUPPORT_FORCE: f32 = 1.0;

/// Knee phase code: supporting since a touchdown; the next swing waits for the extensor (N_Tr ≤ 0).
pub const KNEE_STANCE_LANDED: f32 = 0.0;
/// Knee phase code: supporting, armed: the next flexor onset (N_Tr > 0) starts a swing.
pub const KNEE_STANCE_ARMED: f32 = 1.0;
/// Knee phase code: swinging, the foot may still carry load (lift-off).
pub const KNEE_SWING_LIFTING: f32 = 2.0;
/// Knee phase code: swinging, the foot has left the ground; the next load is a touchdown.
pub const KNEE_SWING_AIRBORNE: f32 = 3.0;

/// The knee's supporting/swinging phase for eq. (4), advanced by one step. The swinging phase
/// starts at the flexor's onset (N_Tr turns positive, as the knee's phase followed N_Tr before) and
/// ends at the first touchdown after the foot has left the ground, or when the extensor takes over
/// (N_Tr ≤ 0), whichever comes first. A leg that lands while its flexor is still active therefore
/// supports on a straight knee (the paper's supporting phase, "f_z < 0" in Fig. 10) instead of
/// landing on a bent one, and a loaded leg still lifts off at the flexor's onset.
#[inline(always)]
pub fn knee_phase_step<R: Real>(phase: R, ntr: R, supporting: R::Mask) -> R {
    let k = R::splat;
    let extensor = ntr.le(k(0.0));
    let flexor = ntr.gt(k(0.0));
    let landed = R::select(extensor, k(KNEE_STANCE_ARMED), k(KNEE_STANCE_LANDED));
    let armed = R::select(flexor, k(KNEE_SWING_LIFTING), k(KNEE_STANCE_ARMED));
    let lifting = R::select(supporting, k(KNEE_SWING_LIFTING), k(KNEE_SWING_AIRBORNE));
    let airborne = R::select(supporting, k(KNEE_STANCE_LANDED), k(KNEE_SWING_AIRBORNE));
    let swinging = R::select(
        extensor,
        k(KNEE_STANCE_ARMED),
        R::select(phase.eq(k(KNEE_SWING_LIFTING)), lifting, airborne),
    );
    R::select(
        phase.eq(k(KNEE_STANCE_LANDED)),
        landed,
        R::select(phase.eq(k(KNEE_STANCE_ARMED)), armed, swinging),
    )
}

/// Whether a knee phase code is one of the swinging phases.
#[inline(always)]
pub fn knee_swinging<R: Real>(phase: R) -> R::Mask {
    phase.ge(R::splat(KNEE_SWING_LIFTING))
}

/// What the neural controller fed into each oscillator this step (for traces and tests).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FeedsOf<R: Real> {
    /// Feed_e per leg (eq. 10).
    pub extensor: [R; NLEGS],
    /// Feed_f per leg (eq. 10).
    pub flexor: [R; NLEGS],
    /// The tendon part Feed_e.tr (eq. 6).
    pub tendon: [R; NLEGS],
    /// The extensor-response part Feed_e.er (eq. 8).
    pub extensor_response: [R; NLEGS],
    /// The flexor-response part Feed_f.fr (eq. 9).
    pub flexor_response: [R; NLEGS],
    /// N_Tr per leg (eq. 2), N·m.
    pub ntr: [R; NLEGS],
}

/// One instance's feeds.
pub type Feeds = FeedsOf<f32>;

/// The neuron outputs y = max(0, u) (eq. 1).
#[inline(always)]
pub fn neuron_output<R: Real>(u: R) -> R {
    u.max(R::splat(0.0))
}

/// Eq. (2): N_Tr = −p_e·y_e + p_f·y_f.
#[inline(always)]
pub fn oscillator_torque<R: Real>(g: &GainLanes<R>, u_e: R, u_f: R) -> R {
    -g.p_e * neuron_output(u_e) + g.p_f * neuron_output(u_f)
}

/// Eq. (1) for one oscillator, one explicit Euler step of `dt`, with the external feeds and the
/// inter-leg sums already formed. Returns the new `(u_e, u_f, v_e, v_f)`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn matsuoka_step<R: Real>(
    g: &GainLanes<R>,
    dt: f32,
    u_e: R,
    u_f: R,
    v_e: R,
    v_f: R,
    input_e: R,
    input_f: R,
) -> (R, R, R, R) {
    let y_e = neuron_output(u_e);
    let y_f = neuron_output(u_f);
    let du_e = (-u_e + g.w_fe * y_f - g.beta * v_e + g.u0 + input_e) / g.tau;
    let du_f = (-u_f + g.w_fe * y_e - g.beta * v_f + g.u0 + input_f) / g.tau;
    let dv_e = (-v_e + y_e) / g.tau_prime;
    let dv_f = (-v_f + y_f) / g.tau_prime;
    let dt = R::splat(dt);
    (
        u_e + dt * du_e,
        u_f + dt * du_f,
        v_e + dt * dv_e,
        v_f + dt * dv_f,
    )
}

/// Eq. (3)/(5): the stretch-reflex angle. With the vestibulospinal response it is the leg's angle
/// from the vertical, θ_vsr = θ − body angle = hip + pitch; without it, the joint angle θ.
#[inline(always)]
pub fn stretch_angle<R: Real>(hip: R, pitch: R, vsr: R::Mask) -> R {
    R::select(vsr, hip + pitch, hip)
}

/// Eq. (6): the tendon response of a supporting leg, from its hip rate θ̇ (rad/s).
#[inline(always)]
pub fn tendon_response<R: Real>(k_tr: R, hip_rate: R) -> R {
    R::select(
        hip_rate.ge(R::splat(-1.0)),
        k_tr * (hip_rate + R::splat(1.0)),
        R::splat(0.0),
    )
}

/// Eq. (8): the extensor response after a stumble while the extensor is active.
#[inline(always)]
pub fn extensor_response<R: Real>(k_er: R, theta_vsr: R) -> R {
    R::select(theta_vsr.ge(R::splat(0.0)), k_er * theta_vsr, R::splat(0.0))
}

/// Eq. (9), with the paper's 0.12 s as `duration`: the flexor response `t` s after the stumble.
#[inline(always)]
pub fn flexor_response<R: Real>(k_fr: R, duration: R, t: R) -> R {
    let on = t.ge(R::splat(0.0)) & t.le(duration);
    R::select(on, k_fr / duration * (duration - t), R::splat(0.0))
}

/// Whether the leg's lower link is stopped by something ahead (§4.4): the force sensor's f_x, in
/// the paper's sign (the force the leg exerts: the negative of the ground reaction), beyond the
/// threshold (1.5 kgf), and larger than its vertical force. The second condition is not in the
/// paper: it tells an obstacle's face (whose push is horizontal) from the braking friction of a
/// foot landing on flat ground, which in this model's hard landings reaches 35 N at 110 N of
/// vertical load — enough to pass the paper's threshold alone and fire the flexor response on
/// every step. On ground with friction below 1, friction alone never passes it. The gain
/// `stumble_literal = 1` drops the second condition (the paper's test as written).
#[inline(always)]
pub fn stumbled<R: Real>(g: &GainLanes<R>, contact: &ContactForcesOf<R>, leg: usize) -> R::Mask {
    let f = contact.leg_force(leg);
    let fx = -f.x();
    let literal = g.stumble_literal.gt(R::splat(0.5));
    fx.gt(g.stumble_threshold) & (fx.gt(f.y().abs()) | literal)
}

/// Lanes whose `bits` word has any of `flag`.
#[inline(always)]
fn has<R: Real>(bits: R::U32, flag: u32) -> R::Mask {
    (bits & R::U32::splat(flag)).nonzero()
}

/// The controller stage: commanded joint torques `[hip, knee]` per leg, and into `next` (every
/// word of it) the neural state after `neural`: advanced by `dt` in the lanes that run the `cpg`
/// controller, `neural`'s own in the others. (Two states, not one updated in place, so that the
/// step keeps the state before without copying it.)
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn controller<R: Real>(
    c: &ModelConsts,
    params: &ParamsOf<R::U32>,
    g: &GainLanes<R>,
    q: &[R; NDOF],
    qd: &[R; NDOF],
    kin: &KinematicsOf<R>,
    contact: &ContactForcesOf<R>,
    neural: &NeuralOf<R>,
    next: &mut NeuralOf<R>,
) -> (JointTorquesOf<R>, FeedsOf<R>) {
    let zero = R::splat(0.0);
    let mut tau = [[zero; 2]; NLEGS];
    let mut feeds = FeedsOf::<R>::default();
    let cpg = params
        .controller
        .eq(R::U32::splat(ControllerKind::Cpg as u32));
    let stand = params
        .controller
        .eq(R::U32::splat(ControllerKind::Stand as u32));
    if cpg.all() {
        // Every lane runs the CPG (a campaign's chunks): what the selects below would give,
        // without the neural state's copy.
        return cpg_controller(c, params.reflexes, g, q, qd, kin, contact, neural, next);
    }
    if cpg.any() {
        let (t, f) = cpg_controller(c, params.reflexes, g, q, qd, kin, contact, neural, next);
        tau = t;
        feeds = f;
        // The lanes that do not run the CPG keep their neural state.
        select_neural(!cpg, neural, next);
        for t in tau.iter_mut().flatten() {
            *t = R::select(cpg, *t, zero);
        }
    } else {
        *next = *neural;
    }
    if stand.any() {
        for (i, t) in tau.iter_mut().enumerate() {
            let (h, k) = (hip_index(i), knee_index(i));
            let hip = -g.stand_hip_kp * q[h] - g.stand_hip_kd * qd[h];
            // The posture hold's own PD at the knee too: the CPG's knee PD (eq. 4) is soft
            // by design and does not hold a standing robot up on its own.
            let knee = g.stand_hip_kp * (g.knee_stance - q[k]) - g.stand_hip_kd * qd[k];
            t[0] = R::select(stand, hip, t[0]);
            t[1] = R::select(stand, knee, t[1]);
        }
    }
    (tau, feeds)
}

/// `neural = next` in the lanes of `m`.
#[inline(always)]
pub fn select_neural<R: Real>(m: R::Mask, next: &NeuralOf<R>, neural: &mut NeuralOf<R>) {
    for i in 0..NLEGS {
        neural.u_e[i] = R::select(m, next.u_e[i], neural.u_e[i]);
        neural.u_f[i] = R::select(m, next.u_f[i], neural.u_f[i]);
        neural.v_e[i] = R::select(m, next.v_e[i], neural.v_e[i]);
        neural.v_f[i] = R::select(m, next.v_f[i], neural.v_f[i]);
        neural.flexor_timer[i] = R::select(m, next.flexor_timer[i], neural.flexor_timer[i]);
        neural.extensor_active[i] =
            R::select(m, next.extensor_active[i], neural.extensor_active[i]);
        neural.knee_phase[i] = R::select(m, next.knee_phase[i], neural.knee_phase[i]);
    }
    for (n, x) in neural.sensed.iter_mut().zip(&next.sensed) {
        *n = R::select(m, *x, *n);
    }
}

/// The paper's neural controller (Fig. 9): the oscillators' torques at the hips, the knee PD of
/// eq. (4), and the reflexes of eq. (10) fed into the oscillators, which then advance by `dt`
/// from `neural` into `next` (every word of it). `reflexes` holds each lane's `REFLEX_*` bits.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn cpg_controller<R: Real>(
    c: &ModelConsts,
    reflexes: R::U32,
    g: &GainLanes<R>,
    q: &[R; NDOF],
    qd: &[R; NDOF],
    kin: &KinematicsOf<R>,
    contact: &ContactForcesOf<R>,
    neural: &NeuralOf<R>,
    next: &mut NeuralOf<R>,
) -> (JointTorquesOf<R>, FeedsOf<R>) {
    let k = R::splat;
    let zero = k(0.0);
    let mut tau = [[zero; 2]; NLEGS];
    let mut feeds = FeedsOf::<R>::default();
    let stretch = has::<R>(reflexes, REFLEX_TSR | REFLEX_VSR);
    let vsr = has::<R>(reflexes, REFLEX_VSR);
    let tr_on = has::<R>(reflexes, REFLEX_TR);
    let er_on = has::<R>(reflexes, REFLEX_ER);
    let fr_on = has::<R>(reflexes, REFLEX_FR);
    let touchdown_rule = g.knee_touchdown.gt(k(0.5));
    let mut y_e = [zero; NLEGS];
    for (i, y) in y_e.iter_mut().enumerate() {
        *y = neuron_output(neural.u_e[i]);
    }
    for i in 0..NLEGS {
        let (h, kn) = (hip_index(i), knee_index(i));
        let ntr = oscillator_torque(g, neural.u_e[i], neural.u_f[i]);
        feeds.ntr[i] = ntr;
        let supporting = contact.leg_force(i).y().gt(k(SUPPORT_FORCE));
        let extensor = ntr.lt(zero);
        let flexor = ntr.gt(zero);
        // Eq. (4): the knee PD. The knee is in its swinging phase while the oscillator's flexor
        // dominates (N_Tr > 0) and in its supporting phase otherwise. (Deciding by the force
        // sensor instead, a loaded leg never flexes its knee and so never lifts off: all four feet
        // stay planted and the robot collapses within a second.)
        let phase = knee_phase_step(neural.knee_phase[i], ntr, supporting);
        next.knee_phase[i] = phase;
        let swinging = (touchdown_rule & knee_swinging(phase)) | (!touchdown_rule & flexor);
        let knee_target = R::select(
            swinging,
            (g.knee_swing_gain * ntr + g.knee_swing_offset).clamp(k(c.knee_min), k(c.knee_max)),
            g.knee_stance,
        );
        tau[i][0] = g.torque_gain * ntr;
        tau[i][1] = g.knee_kp * (knee_target - q[kn]) - g.knee_kd * qd[kn];
        // Eqs. (3), (5): tonic stretch reflex, vestibulospinal response.
        let theta_vsr = stretch_angle(q[h], kin.pitch, vsr);
        let stretch_feed = R::select(stretch, g.k_tsr * theta_vsr, zero);
        let mut feed_e = zero + stretch_feed;
        let mut feed_f = zero - stretch_feed;
        // Eq. (6): tendon response on the supporting leg: one that is loaded (the tendon organ
        // senses load) while its extensor is active, as the paper's Fig. 10 shows it.
        let tendon = tr_on & supporting & extensor;
        let tr = R::select(tendon, tendon_response(g.k_tr, qd[h]), zero);
        feeds.tendon[i] = tr;
        feed_e = R::select(tendon, feed_e + tr, feed_e);
        // Eqs. (8), (9): the stumble responses, switched by which neuron is active.
        let stumble = stumbled(g, contact, i);
        let er_fires = stumble & extensor & er_on;
        let er = R::select(er_fires, extensor_response(g.k_er, q[h] + kin.pitch), zero);
        feeds.extensor_response[i] = er;
        next.extensor_active[i] = R::select(er_fires, k(1.0), zero);
        feed_e = R::select(er_fires, feed_e + er, feed_e);
        // The flexor response answers a stumble of a swinging leg: one whose flexor is active
        // (N_Tr > 0) and that has not touched down since its swing began. A leg that has landed
        // (while its flexor is still active) is supporting; a push on it is not a stumble, and
        // lifting it threw the robot on the bumps (ablation, all reflexes, seeds 5 / 0: bumps
        // 88% / 88% → 100% / 100%, the course 81% / 88% → 75% / 100%, the rest unchanged).
        let timer = neural.flexor_timer[i];
        let starts = fr_on & stumble & flexor & !phase.eq(k(KNEE_STANCE_LANDED)) & timer.lt(zero);
        let timer = R::select(starts, zero, timer);
        let running = fr_on & timer.ge(zero);
        let fr = R::select(
            running,
            flexor_response(g.k_fr, g.flexor_duration, timer),
            zero,
        );
        feeds.flexor_response[i] = fr;
        feed_f = R::select(running, feed_f + fr, feed_f);
        let advanced = timer + k(c.dt);
        let advanced = R::select(advanced.gt(g.flexor_duration), k(-1.0), advanced);
        next.flexor_timer[i] = R::select(running, advanced, timer);
        feeds.extensor[i] = feed_e;
        feeds.flexor[i] = feed_f;
        // Eq. (1) with the trot network's extensor links.
        let [a, b] = TROT_NEIGHBOURS[i];
        let network = g.w_ij * (y_e[a] + y_e[b]);
        let (ue, uf, ve, vf) = matsuoka_step(
            g,
            c.dt,
            neural.u_e[i],
            neural.u_f[i],
            neural.v_e[i],
            neural.v_f[i],
            feed_e + network,
            feed_f,
        );
        next.u_e[i] = ue;
        next.u_f[i] = uf;
        next.v_e[i] = ve;
        next.v_f[i] = vf;
    }
    (tau, feeds)
}

/// A neural state that starts the trot: LF and RH with the extensor active, RF and LH with the
/// flexor active. `phase` in [0, 1) shifts where in the cycle it starts (a pair's activities
/// blend from one neuron to the other).
pub fn trot_initial_neural(g: &Gains, phase: f32) -> NeuralState {
    let mut n = NeuralState {
        flexor_timer: [-1.0; NLEGS],
        knee_phase: [KNEE_STANCE_ARMED; NLEGS],
        ..Default::default()
    };
    let a = g.u0 / (1.0 + g.beta);
    let s = (std::f32::consts::TAU * phase).cos();
    for i in 0..NLEGS {
        let sign = if i == 0 || i == 3 { 1.0 } else { -1.0 };
        let e = 0.5 * (1.0 + sign * s);
        n.u_e[i] = a * e;
        n.u_f[i] = a * (1.0 - e);
        n.v_e[i] = 0.5 * a * e;
        n.v_f[i] = 0.5 * a * (1.0 - e);
    }
    n
}

/// The free oscillator's limit cycle (`quadcpg cpg`): one Matsuoka pair, no feeds, no network.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct FreeOscillation {
    /// Whether it settles on a limit cycle (rather than a fixed point).
    pub oscillates: bool,
    /// s, the limit cycle's period (null when it does not oscillate).
    pub period_s: Option<f32>,
    /// Largest neuron output on the limit cycle (at the fixed point when it does not oscillate).
    pub y_max: f32,
    /// Smallest N_Tr on the limit cycle, N·m.
    pub ntr_min: f32,
    /// Largest N_Tr on the limit cycle, N·m.
    pub ntr_max: f32,
    /// Final (y_e, y_f): the fixed point's outputs when it does not oscillate.
    pub y_final: [f32; 2],
}

/// Integrates one free oscillator (eq. 1 without feeds or network) from an asymmetric start for
/// `duration` s at step `dt`, and measures its limit cycle over the second half.
pub fn free_oscillator(g: &Gains, duration: f32, dt: f32) -> FreeOscillation {
    let steps = crate::model::steps_in(f64::from(duration), f64::from(dt)).max(4.0) as usize;
    let gl = g.lanes();
    let (mut ue, mut uf, mut ve, mut vf) = (1.0f32, 0.0f32, 0.0f32, 0.0f32);
    let mut cycle = CycleMeter::new(steps, ue - uf);
    let (mut y_max, mut ntr_min, mut ntr_max) = (0.0f32, f32::INFINITY, f32::NEG_INFINITY);
    for n in 0..steps {
        (ue, uf, ve, vf) = matsuoka_step(&gl, dt, ue, uf, ve, vf, 0.0, 0.0);
        if cycle.push(n, ue - uf, dt) {
            y_max = y_max.max(neuron_output(ue)).max(neuron_output(uf));
            let ntr = oscillator_torque(&gl, ue, uf);
            ntr_min = ntr_min.min(ntr);
            ntr_max = ntr_max.max(ntr);
        }
    }
    let period_s = cycle.period(g);
    FreeOscillation {
        oscillates: period_s.is_some(),
        period_s,
        y_max,
        ntr_min,
        ntr_max,
        y_final: [neuron_output(ue), neuron_output(uf)],
    }
}

/// s integrated by `quadcpg cpg`, and by [`cpg_oscillates`], before the limit cycle is judged.
pub const CPG_CHECK_DURATION: f32 = 20.0;
/// s, the Euler step of `quadcpg cpg` and [`cpg_oscillates`].
pub const CPG_CHECK_DT: f32 = 1e-4;

/// Whether gain table `g` gives a CPG that walks at all: one free oscillator and the coupled
/// trot network both settle on a limit cycle (what `quadcpg cpg` reports, at its default
/// duration and step). A campaign scores a candidate that fails this as failing every episode,
/// without simulating it: a silent oscillator leaves the hips without a rhythm.
pub fn cpg_oscillates(g: &Gains) -> bool {
    let dt = CPG_CHECK_DT.min(0.1 * g.tau.min(g.tau_prime));
    free_oscillator(g, CPG_CHECK_DURATION, dt).oscillates
        && free_network_period(g, CPG_CHECK_DURATION, dt).is_some()
}

/// The period of an oscillator pair's `u_e − u_f` from its upward zero crossings over the second
/// half of a run of `steps` steps, for [`free_oscillator`] and [`free_network_period`].
struct CycleMeter {
    half: usize,
    prev: f32,
    crossings: Vec<f32>,
    lo: f32,
    hi: f32,
}

impl CycleMeter {
    fn new(steps: usize, first: f32) -> Self {
        Self {
            half: steps / 2,
            prev: first,
            crossings: Vec::new(),
            lo: f32::INFINITY,
            hi: f32::NEG_INFINITY,
        }
    }

    /// Takes the difference `d` after step `n`; true when the step is in the measured half.
    fn push(&mut self, n: usize, d: f32, dt: f32) -> bool {
        let measured = n >= self.half;
        if measured {
            if self.prev < 0.0 && d >= 0.0 {
                self.crossings
                    .push((n as f32 + self.prev / (self.prev - d)) * dt);
            }
            self.lo = self.lo.min(d);
            self.hi = self.hi.max(d);
        }
        self.prev = d;
        measured
    }

    /// The period, or None at a fixed point: a limit cycle swings the pair's difference through
    /// zero with an amplitude that does not vanish; at a fixed point (or a decaying spiral) the
    /// late swing is tiny.
    fn period(&self, g: &Gains) -> Option<f32> {
        let c = &self.crossings;
        let oscillates = c.len() >= 2 && self.hi - self.lo > 1e-3 * g.u0.abs().max(1e-3);
        oscillates.then(|| (c[c.len() - 1] - c[0]) / (c.len() - 1) as f32)
    }
}

/// The free trot network (`quadcpg cpg`, `network_period_s`): the four oscillators coupled by
/// [`TROT_NEIGHBOURS`] with w_ij as in [`cpg_controller`], no feeds, from the trot's start state
/// ([`trot_initial_neural`] at phase 0), integrated for `duration` s at `dt`. Returns the period
/// of LF's `u_e − u_f` over the second half (None when it does not oscillate). The extensor links
/// inhibit each neuron further, so the coupled network runs at another period than one free
/// oscillator ([`free_oscillator`]).
pub fn free_network_period(g: &Gains, duration: f32, dt: f32) -> Option<f32> {
    let steps = crate::model::steps_in(f64::from(duration), f64::from(dt)).max(4.0) as usize;
    let gl = g.lanes();
    let mut n = trot_initial_neural(g, 0.0);
    let mut cycle = CycleMeter::new(steps, n.u_e[0] - n.u_f[0]);
    for step in 0..steps {
        let y_e = n.u_e.map(neuron_output);
        let mut next = n;
        for (i, &[a, b]) in TROT_NEIGHBOURS.iter().enumerate() {
            let network = g.w_ij * (y_e[a] + y_e[b]);
            let (ue, uf, ve, vf) = matsuoka_step(
                &gl, dt, n.u_e[i], n.u_f[i], n.v_e[i], n.v_f[i], network, 0.0,
            );
            next.u_e[i] = ue;
            next.u_f[i] = uf;
            next.v_e[i] = ve;
            next.v_f[i] = vf;
        }
        n = next;
        cycle.push(step, n.u_e[0] - n.u_f[0], dt);
    }
    cycle.period(g)
}
