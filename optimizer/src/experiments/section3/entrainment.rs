//! Fig. 4 of the paper's Section 3: the robot's legs, knees held, swinging from a trunk held in
//! the air, each driven by its own Matsuoka oscillator (the trot network's links cut) whose only
//! feedback is the tonic stretch reflex (eq. 3), stepped by a [`Backend`]. τ and τ' are scaled
//! (their ratio kept) so that the free oscillator's period equals the leg's natural period T_sw
//! (§3.2.2); the entrained half period is measured against k_tsr. [`pendulum_entrainment`] is
//! the same experiment on a one-degree-of-freedom compound pendulum with its own integrator:
//! the independent reference the backend's run is tested against.

use engine::actuator::end_stop;
use engine::controller::{free_oscillator, matsuoka_step, oscillator_torque};
use engine::episode::EpisodeSetup;
use engine::state::{ControllerKind, InstanceParams};
use engine::terrains::{Profile, TerrainSet};
use engine::{Backend, BackendError, Gains, Model, ModelConsts};

/// k_tsr values of Fig. 4, 1/rad.
pub const ENTRAINMENT_K: [f32; 9] = [0.0, 1.0, 2.0, 4.0, 6.0, 8.0, 12.0, 16.0, 24.0];

/// Step of the pendulum and oscillator integration in [`entrainment`], s.
pub const PENDULUM_DT: f32 = 1e-4;

/// The free oscillator's period with these gains, s (measured over 30 s at 1e-4 s).
pub fn free_cpg_period(g: &Gains) -> Option<f32> {
    free_oscillator(g, 30.0, 1e-4).period_s
}

/// `g` with τ and τ' scaled by one factor (their ratio kept) so that the free oscillator's
/// period is `period` s. The period of a Matsuoka oscillator is proportional to its time
/// constants when both scale together.
pub fn with_free_period(g: &Gains, period: f32) -> Option<Gains> {
    let p0 = free_cpg_period(g)?;
    let k = period / p0;
    Some(Gains {
        tau: g.tau * k,
        tau_prime: g.tau_prime * k,
        ..*g
    })
}

/// s: the natural period of the rigid leg swinging from a fixed hip, with the hip motor's
/// reflected inertia (T_sw of §3.2.2).
pub fn leg_swing_period(model: &Model) -> f32 {
    model.leg_natural_period()
}

/// One point of Fig. 4.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct EntrainmentRow {
    /// 1/rad.
    pub k_tsr: f32,
    /// Half of the entrained swing period, s (null if the pendulum does not oscillate).
    pub half_period_s: Option<f32>,
    /// Half of the pendulum's natural period T_sw, s.
    pub natural_half_period_s: f32,
    /// Half of the free oscillator's period (matched to T_sw), s.
    pub free_cpg_half_period_s: f32,
    /// Swing amplitude on the limit cycle, rad.
    pub amplitude_rad: f32,
}

/// m: how high the trunk is held above flat ground in [`entrainment`], beyond the legs' reach.
pub const ENTRAINMENT_TRUNK_HEIGHT: f32 = 1.0;
/// Knee PD of [`entrainment`]'s held knee, N·m/rad and N·m·s/rad: stiff enough that the knee
/// bends by at most 0.01 rad while the leg swings (the paper's Fig. 4 leg is one rigid link;
/// 20 N·m/rad let it bend 0.024 rad), and stable at the model's time step (ω·dt ≈ 0.05).
pub const ENTRAINMENT_KNEE_PD: [f32; 2] = [50.0, 0.6];
/// Steps between the samples of the hip angle in [`entrainment`] (a zero crossing is placed by
/// linear interpolation between two samples).
pub const ENTRAINMENT_SAMPLE_STEPS: u32 = 4;

/// The gain table of [`entrainment`] at `k_tsr`: `gains` with τ, τ' matched to the leg's T_sw,
/// the trot network's links cut (each leg's oscillator on its own), the knee held at the stance
/// angle by a stiff PD.
pub fn entrainment_gains(model: &Model, gains: &Gains, k_tsr: f32) -> Gains {
    let g0 = with_free_period(gains, leg_swing_period(model)).unwrap_or(*gains);
    Gains {
        k_tsr,
        w_ij: 0.0,
        knee_swing_gain: 0.0,
        knee_swing_offset: g0.knee_stance,
        knee_kp: ENTRAINMENT_KNEE_PD[0],
        knee_kd: ENTRAINMENT_KNEE_PD[1],
        ..g0
    }
}

/// The set-up of [`entrainment`]: the trunk held level at [`ENTRAINMENT_TRUNK_HEIGHT`] over flat
/// ground (terrain 0), legs hanging, knees at the stance angle, the tonic stretch reflex alone,
/// the oscillators started with their extensors active (as the pendulum's).
pub fn entrainment_setup(model: &Model, gains: &Gains, k_tsr: f32) -> EpisodeSetup {
    let g = entrainment_gains(model, gains, k_tsr);
    let mut state = engine::state::State::default();
    state.q[1] = ENTRAINMENT_TRUNK_HEIGHT;
    for leg in 0..engine::model::NLEGS {
        state.q[engine::model::knee_index(leg)] = g.knee_stance;
    }
    let mut neural = engine::controller::trot_initial_neural(&g, 0.0);
    for leg in 0..engine::model::NLEGS {
        (
            neural.u_e[leg],
            neural.u_f[leg],
            neural.v_e[leg],
            neural.v_f[leg],
        ) = (1.0, 0.0, 0.0, 0.0);
    }
    EpisodeSetup {
        params: InstanceParams {
            terrain: 0,
            controller: ControllerKind::Cpg as u32,
            flags: engine::state::FLAG_FIX_BASE,
            reflexes: engine::controller::REFLEX_TSR,
        },
        disturbance: engine::state::Disturbance::NONE,
        gains: g,
        state,
        neural,
    }
}

/// Fig. 4 on `backend`: for each k_tsr, the robot's leg swinging from its held trunk (see
/// [`entrainment_setup`]) for `duration` s; the entrained half period and amplitude of the left
/// fore hip, measured over the second half.
pub fn entrainment(
    backend: &mut dyn Backend,
    model: &Model,
    gains: &Gains,
    k_values: &[f32],
    duration: f32,
) -> Result<Vec<EntrainmentRow>, BackendError> {
    let c = ModelConsts::from_model(model);
    let set = TerrainSet::pack(&[Profile::from_spec("flat").expect("flat is a valid spec")]);
    let t_sw = leg_swing_period(model);
    let free = with_free_period(gains, t_sw)
        .and_then(|g| free_cpg_period(&g))
        .unwrap_or(f32::NAN);
    let steps = engine::step::steps_in(f64::from(duration), f64::from(c.dt)).max(1.0) as u32;
    let every = ENTRAINMENT_SAMPLE_STEPS;
    let hip = engine::model::hip_index(0);
    k_values
        .iter()
        .map(|&k| {
            let setup = entrainment_setup(model, gains, k);
            let snaps = backend.trace(&c, &set, &setup, steps, every)?;
            // Snapshot n is taken after min((n + 1)·every, steps) steps.
            let samples: Vec<(f32, f32)> = snaps
                .iter()
                .enumerate()
                .map(|(n, r)| {
                    let after = ((n as u32 + 1) * every).min(steps);
                    (after as f32 * c.dt, r.state.q[hip])
                })
                .collect();
            Ok(EntrainmentRow::of(k, &samples, 0.5 * duration, t_sw, free))
        })
        .collect()
}

impl EntrainmentRow {
    /// The row of `k_tsr` from the hip-angle samples `(t, θ)`: the half period (from upward zero
    /// crossings, placed by linear interpolation) and the amplitude of the samples at or after
    /// `from` s; no half period without three crossings and an amplitude above 1 mrad. `t_sw` and
    /// `free` are the leg's natural and the free oscillator's periods, s.
    fn of(k_tsr: f32, samples: &[(f32, f32)], from: f32, t_sw: f32, free: f32) -> Self {
        let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
        let mut crossings = Vec::new();
        for w in samples.windows(2) {
            let ((t0, a), (t1, b)) = (w[0], w[1]);
            if t1 < from {
                continue;
            }
            lo = lo.min(b);
            hi = hi.max(b);
            if a < 0.0 && b >= 0.0 {
                crossings.push(t0 + (t1 - t0) * a / (a - b));
            }
        }
        let amplitude = if hi >= lo { 0.5 * (hi - lo) } else { 0.0 };
        let half = (crossings.len() >= 3 && amplitude > 1e-3).then(|| {
            0.5 * (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f32
        });
        Self {
            k_tsr,
            half_period_s: half,
            natural_half_period_s: 0.5 * t_sw,
            free_cpg_half_period_s: 0.5 * free,
            amplitude_rad: amplitude,
        }
    }
}

/// Fig. 4 on a one-degree-of-freedom compound pendulum (the rigid leg from a fixed hip, with the
/// hip motor's reflected inertia, damping, torque limit and end stops) and one oscillator, each
/// integrated here at [`PENDULUM_DT`], not by the engine's step: the independent reference of
/// [`entrainment`]. Measured over the second half of `duration` s.
pub fn pendulum_entrainment(
    model: &Model,
    gains: &Gains,
    k_values: &[f32],
    duration: f32,
) -> Vec<EntrainmentRow> {
    let c = ModelConsts::from_model(model);
    let (i_pivot, mgd) = c.rigid_leg_pendulum();
    let inertia = i_pivot + c.hip_armature;
    let t_sw = leg_swing_period(model);
    let g0 = with_free_period(gains, t_sw).unwrap_or(*gains);
    let free = free_cpg_period(&g0).unwrap_or(f32::NAN);
    let dt = PENDULUM_DT;
    let steps = engine::step::steps_in(f64::from(duration), f64::from(dt)) as usize;
    k_values
        .iter()
        .map(|&k| {
            let g = Gains { k_tsr: k, ..g0 };
            let gl = g.lanes();
            let (mut th, mut om) = (0.0f32, 0.0f32);
            let (mut ue, mut uf, mut ve, mut vf) = (1.0f32, 0.0f32, 0.0f32, 0.0f32);
            let mut samples = Vec::with_capacity(steps / 2 + 1);
            for n in 0..steps {
                // The hip motor as in the robot: clipped at its torque limit, inside its end stops.
                let torque = (g.torque_gain * oscillator_torque(&gl, ue, uf))
                    .clamp(-c.hip_torque_limit, c.hip_torque_limit)
                    + end_stop(
                        th,
                        om,
                        [c.hip_min, c.hip_max],
                        c.hip_limit_stiffness,
                        c.hip_limit_damping,
                    );
                // Semi-implicit Euler on the pendulum, the motor's damping implicit.
                let acc =
                    (torque - mgd * th.sin() - c.hip_damping * om) / (inertia + dt * c.hip_damping);
                om += dt * acc;
                th += dt * om;
                (ue, uf, ve, vf) =
                    matsuoka_step(&gl, dt, ue, uf, ve, vf, g.k_tsr * th, -g.k_tsr * th);
                if n + 1 >= steps / 2 {
                    samples.push(((n + 1) as f32 * dt, th));
                }
            }
            EntrainmentRow::of(k, &samples, steps as f32 * dt * 0.5, t_sw, free)
        })
        .collect()
}
