//! The paper's Section 3 analyses of how a CPG entrains with the mechanism (Figs. 4–6), on this
//! model.
//!
//! - [`entrainment`] (Fig. 4): one leg, knee locked, swinging as a compound pendulum from a fixed
//!   hip, driven by one Matsuoka oscillator whose only feedback is the tonic stretch reflex
//!   (eq. 3). τ and τ' are scaled (their ratio kept) so that the free oscillator's period equals
//!   the pendulum's natural period T_sw (§3.2.2); the entrained half period is measured against
//!   k_tsr.
//! - [`leg_length_sweep`] (Fig. 5) and [`cpg_period_sweep`] (Fig. 6): the whole robot walking on
//!   flat ground, its walking period, stability and Joule loss as the leg length or the free CPG
//!   period changes.

use crate::actuator::end_stop;
use crate::backend::{Backend, BackendError};
use crate::batch::{Episode, EpisodeSetup};
use crate::controller::{free_oscillator, matsuoka_step, oscillator_torque};
use crate::gains::Gains;
use crate::model::{Model, ModelConsts};
use crate::state::{ControllerKind, InstanceParams};
use terrains::{Profile, TerrainSet};

/// k_tsr values of Fig. 4, 1/rad.
pub const ENTRAINMENT_K: [f32; 9] = [0.0, 1.0, 2.0, 4.0, 6.0, 8.0, 12.0, 16.0, 24.0];
/// Leg lengths of Fig. 5, m (the paper: 0.15–0.35 m).
pub const LEG_LENGTHS: [f32; 5] = [0.15, 0.20, 0.25, 0.30, 0.35];
/// Starts per point of the walking sweeps (CPG phase spread evenly).
pub const SWEEP_STARTS: usize = 16;
/// Seconds per start of the walking sweeps.
pub const SWEEP_DURATION: f32 = 20.0;

/// Half free CPG periods of Fig. 6, s: 0.10 to 1.20 in steps of 0.05.
pub fn cpg_half_periods() -> Vec<f32> {
    (0..=22).map(|i| 0.10 + 0.05 * i as f32).collect()
}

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

/// Fig. 4: the entrained half period of the leg pendulum for each k_tsr, over `duration` s
/// (measured over the second half).
pub fn entrainment(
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
    let steps = crate::step::steps_in(f64::from(duration), f64::from(dt)) as usize;
    k_values
        .iter()
        .map(|&k| {
            let g = Gains { k_tsr: k, ..g0 };
            let gl = g.lanes();
            let (mut th, mut om) = (0.0f32, 0.0f32);
            let (mut ue, mut uf, mut ve, mut vf) = (1.0f32, 0.0f32, 0.0f32, 0.0f32);
            let mut crossings = Vec::new();
            let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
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
                let prev = th;
                th += dt * om;
                (ue, uf, ve, vf) =
                    matsuoka_step(&gl, dt, ue, uf, ve, vf, g.k_tsr * th, -g.k_tsr * th);
                if n >= steps / 2 {
                    lo = lo.min(th);
                    hi = hi.max(th);
                    if prev < 0.0 && th >= 0.0 {
                        crossings.push((n as f32 + prev / (prev - th)) * dt);
                    }
                }
            }
            let amplitude = 0.5 * (hi - lo);
            let half = (crossings.len() >= 3 && amplitude > 1e-3).then(|| {
                0.5 * (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f32
            });
            EntrainmentRow {
                k_tsr: k,
                half_period_s: half,
                natural_half_period_s: 0.5 * t_sw,
                free_cpg_half_period_s: 0.5 * free,
                amplitude_rad: amplitude,
            }
        })
        .collect()
}

/// One walking point of Figs. 5 and 6.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct WalkRow {
    /// m, hip to foot centre.
    pub leg_length_m: f32,
    /// Half of the free oscillator's period, s.
    pub free_cpg_half_period_s: f32,
    /// Half of the swing leg's natural period, s.
    pub natural_half_period_s: f32,
    /// Half of the mean walking period of the starts that did not fall, s.
    pub walking_half_period_s: Option<f32>,
    /// The inverted pendulum's free-motion duration for the measured stance (Appendix A), s.
    pub stance_free_duration_s: Option<f32>,
    /// Fraction of the starts that walked the whole time without falling, at a mean speed of at
    /// least [`WALKING_SPEED`] (a robot that stands or stamps in place is not walking).
    pub stable_rate: f32,
    /// Mean Joule loss per metre walked over the stable starts, J/m.
    pub joule_per_m: Option<f32>,
    /// Mean speed of the stable starts, m/s.
    pub speed_mps: Option<f32>,
}

/// m/s: the least mean speed at which a start that did not fall counts as walking in Figs. 5–6.
pub const WALKING_SPEED: f32 = 0.1;

/// Appendix A: the duration of the free motion of an inverted pendulum of length `l` that sweeps
/// from −θ0 to θ0 with speed `v` at its ends (θ(T) = −θ(0), θ̇(T) = θ̇(0)):
/// θ(t) = −θ0·sinh(ω(t − T/2))/sinh(ωT/2), ω = sqrt(g/l), so tanh(ωT/2) = θ0·ω·l/v.
pub fn inverted_pendulum_duration(theta0: f32, v: f32, l: f32, gravity: f32) -> Option<f32> {
    let omega = (gravity / l).sqrt();
    let x = theta0 * omega * l / v;
    (x > 0.0 && x < 1.0).then(|| 2.0 / omega * x.atanh())
}

/// Walks `starts` starts of the robot (`model`, `gains`, `reflexes`) on flat ground for
/// `duration` s and summarises them as one row.
fn walk_row(
    backend: &mut dyn Backend,
    model: &Model,
    gains: &Gains,
    reflexes: u32,
    starts: usize,
    duration: f32,
) -> Result<WalkRow, BackendError> {
    let c = ModelConsts::from_model(model);
    let set = TerrainSet::pack(&[Profile::from_spec("flat").expect("flat is a valid spec")]);
    let params = InstanceParams {
        terrain: 0,
        controller: ControllerKind::Cpg as u32,
        flags: 0,
        reflexes,
    };
    let setups: Vec<EpisodeSetup> = (0..starts)
        .map(|k| EpisodeSetup::standing(&c, &set, params, *gains, 0.0, k as f32 / starts as f32))
        .collect();
    let steps = crate::step::steps_in(f64::from(duration), f64::from(c.dt)).max(1.0) as u32;
    let results = backend.run(&c, &set, &setups, steps)?;
    let stable: Vec<Episode> = results
        .iter()
        .map(|r| Episode::from_metrics(&c, &r.state, &r.metrics))
        .filter(|e| !e.fell && !e.diverged && e.speed_mps >= WALKING_SPEED)
        .collect();
    let mean = |f: &dyn Fn(&Episode) -> Option<f32>| {
        let v: Vec<f32> = stable.iter().filter_map(f).collect();
        (!v.is_empty()).then(|| v.iter().sum::<f32>() / v.len() as f32)
    };
    let period = mean(&|e| e.period_s);
    let speed = mean(&|e| Some(e.speed_mps));
    let duty = mean(&|e| e.duty_factor);
    let joule = mean(&|e| (e.distance_m > 0.05).then(|| e.joule_loss_j / e.distance_m));
    let l = c.standing_height();
    // The stance sweeps the distance covered while the foot is down: ±θ0 about the vertical.
    let stance = match (period, speed, duty) {
        (Some(p), Some(v), Some(d)) if v > 0.0 => {
            let theta0 = 0.5 * v * p * d / l;
            inverted_pendulum_duration(theta0, v, l, c.gravity)
        }
        _ => None,
    };
    Ok(WalkRow {
        leg_length_m: model.leg.thigh_length + model.leg.shank_length,
        free_cpg_half_period_s: 0.5 * free_cpg_period(gains).unwrap_or(f32::NAN),
        natural_half_period_s: 0.5 * leg_swing_period(model),
        walking_half_period_s: period.map(|p| 0.5 * p),
        stance_free_duration_s: stance,
        stable_rate: stable.len() as f32 / starts as f32,
        joule_per_m: joule,
        speed_mps: speed,
    })
}

/// Fig. 5: for each leg length (split evenly between thigh and shank, masses kept), τ matched so
/// that the free CPG period equals the leg's natural period, the robot walks flat ground on
/// `backend`.
pub fn leg_length_sweep(
    backend: &mut dyn Backend,
    model: &Model,
    gains: &Gains,
    reflexes: u32,
    lengths: &[f32],
    starts: usize,
    duration: f32,
) -> Result<Vec<WalkRow>, BackendError> {
    lengths
        .iter()
        .map(|&len| {
            let mut m = model.clone();
            m.leg.thigh_length = 0.5 * len;
            m.leg.shank_length = 0.5 * len;
            let g = with_free_period(gains, leg_swing_period(&m)).unwrap_or(*gains);
            walk_row(backend, &m, &g, reflexes, starts, duration)
        })
        .collect()
}

/// Fig. 6: the default leg, τ scaled so that half the free CPG period takes each of
/// `half_periods` (s), on `backend`.
pub fn cpg_period_sweep(
    backend: &mut dyn Backend,
    model: &Model,
    gains: &Gains,
    reflexes: u32,
    half_periods: &[f32],
    starts: usize,
    duration: f32,
) -> Result<Vec<WalkRow>, BackendError> {
    half_periods
        .iter()
        .map(|&h| {
            let g = with_free_period(gains, 2.0 * h).unwrap_or(*gains);
            walk_row(backend, model, &g, reflexes, starts, duration)
        })
        .collect()
}
