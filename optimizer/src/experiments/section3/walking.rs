//! Figs. 5 and 6 of the paper's Section 3: the whole robot walking on flat ground, its walking
//! period, stability and Joule loss as the leg length ([`leg_length_sweep`]) or the free CPG
//! period ([`cpg_period_sweep`]) changes.

use engine::episode::{Episode, EpisodeSetup};
use engine::state::{ControllerKind, InstanceParams};
use engine::terrains::{Profile, TerrainSet};
use engine::{Backend, BackendError, Gains, Model, ModelConsts};

use super::entrainment::{free_cpg_period, leg_swing_period, with_free_period};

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
    let steps = engine::step::steps_in(f64::from(duration), f64::from(c.dt)).max(1.0) as u32;
    let results = backend.run(&c, &set, &setups, steps)?;
    let stable: Vec<Episode> = results
        .iter()
        .map(|r| r.episode(&c))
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
