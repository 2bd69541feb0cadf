//! The episode layer, between the physics (the step) and the analyses (the CLI's reports, the
//! campaign's outcomes, the experiments): what defines one episode before it starts
//! ([`EpisodeSetup`], built standing by [`standing_setups`]), its fresh metrics
//! ([`EpisodeSetup::fresh_metrics`], the one place they are made), the one loop that steps an
//! episode alone ([`step_episode`], the reference step), what a backend returns
//! ([`EpisodeResult`]) and what is read from it ([`Episode`], [`Summary`]).

use crate::contact::TerrainView;
use crate::controller::trot_initial_neural;
use crate::gains::Gains;
use crate::model::{ModelConsts, NDOF, NLEGS, knee_index};
use crate::starts::Start;
use crate::state::{
    Disturbance, InstanceParams, Metrics, NCONTACTS, NeuralState, STATUS_CROSSED, STATUS_DIVERGED,
    STATUS_FELL, STATUS_FROZEN, STATUS_STOOD, State,
};
use crate::step::{Data, StepReport, step};
use serde::Serialize;
use terrains::TerrainSet;

/// Everything that defines one episode before it starts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EpisodeSetup {
    /// Terrain index, controller, flags, reflexes.
    pub params: InstanceParams,
    /// The world's disturbances: friction, payload, push ([`Disturbance::NONE`]: none).
    pub disturbance: Disturbance,
    /// The gain table.
    pub gains: Gains,
    /// Initial mechanical state.
    pub state: State,
    /// Initial neural state.
    pub neural: NeuralState,
}

impl EpisodeSetup {
    /// The same episode under `disturbance`.
    pub fn disturbed(self, disturbance: Disturbance) -> Self {
        Self {
            disturbance,
            ..self
        }
    }

    /// This episode's data before its first step, on `terrain` (its own, from the packed set):
    /// what [`step`] advances.
    pub fn data<'t>(&self, terrain: &TerrainView<'t>) -> Data<'t> {
        Data::new(
            terrain,
            &self.params,
            &self.disturbance,
            &self.gains,
            self.state,
            self.neural,
            self.fresh_metrics(),
        )
    }

    /// The metrics of this episode before its first step (distance counted from its start x):
    /// what every backend and every observer starts from.
    pub fn fresh_metrics(&self) -> Metrics {
        Metrics::new(self.state.q[0])
    }

    /// The robot standing at rest at trunk x = `x` on terrain `terrain` of `set`, knees at the
    /// stance angle, and the CPG started in the trot at `phase` (see
    /// [`trot_initial_neural`]).
    pub fn standing(
        c: &ModelConsts,
        set: &TerrainSet,
        params: InstanceParams,
        gains: Gains,
        x: f32,
        phase: f32,
    ) -> Self {
        let ground = set.height_at(params.terrain as usize, x);
        Self {
            params,
            disturbance: Disturbance::NONE,
            gains,
            state: standing_state(c, ground, x, gains.knee_stance),
            neural: trot_initial_neural(&gains, phase),
        }
    }
}

/// A state at rest: trunk level at x, legs vertical with knees at `knee`, feet on ground at
/// height `ground` (sunk by the static contact deflection of two feet carrying the robot).
pub fn standing_state(c: &ModelConsts, ground: f32, x: f32, knee: f32) -> State {
    let mut q = [0.0f32; NDOF];
    let (s, co) = knee.sin_cos();
    // With the thigh vertical and the knee flexed, the foot sits behind the knee: tilt the hip
    // forward so that the foot is under the hip again.
    let foot_dx = -c.shank_length * s;
    let foot_dz = c.thigh_length + c.shank_length * co;
    let hip = (-foot_dx).atan2(foot_dz);
    let reach = (foot_dx * foot_dx + foot_dz * foot_dz).sqrt();
    let sink = 0.5 * c.total_mass * c.gravity / (2.0 * c.contact_stiffness);
    q[0] = x;
    q[1] = ground + reach + c.foot_radius - sink;
    for i in 0..NLEGS {
        q[3 + 2 * i] = hip;
        q[knee_index(i)] = knee;
    }
    State {
        q,
        qd: [0.0; NDOF],
        slip: [0.0; NCONTACTS],
        time: 0.0,
        status: 0,
        contacts: 0,
        steps: 0,
    }
}

/// The set-ups of a batch of starts: instance i standing at `starts[i]` (trunk x offset and CPG
/// phase, [`crate::starts::instance_starts`]) on terrain `terrain_of(i)` of `set`, with `params`
/// (its terrain replaced) and `gains`. What `simulate`, the experiments and the Python package's
/// `Batch` build.
pub fn standing_setups(
    c: &ModelConsts,
    set: &TerrainSet,
    params: InstanceParams,
    gains: Gains,
    starts: &[Start],
    terrain_of: impl Fn(usize) -> u32,
) -> Vec<EpisodeSetup> {
    starts
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let params = InstanceParams {
                terrain: terrain_of(i),
                ..params
            };
            EpisodeSetup::standing(c, set, params, gains, s.x, s.phase)
        })
        .collect()
}

/// The final state of one episode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EpisodeResult {
    /// Mechanical state at the end.
    pub state: State,
    /// Neural state at the end.
    pub neural: NeuralState,
    /// Accumulated metrics.
    pub metrics: Metrics,
}

impl EpisodeResult {
    /// What `simulate --json` reports of it.
    pub fn episode(&self, c: &ModelConsts) -> Episode {
        Episode::from_metrics(c, &self.state, &self.metrics)
    }
}

/// Steps one episode alone with the reference step (bitwise what the lanes give, tested) for
/// `steps` steps or until it is frozen (a frozen episode is not stepped), calling `observe` after
/// every step with the episode so far and what the step measured. Returns the episode at its
/// end. [`crate::CpuBackend`]'s trace is this loop.
pub fn step_episode(
    c: &ModelConsts,
    terrains: &TerrainSet,
    setup: &EpisodeSetup,
    steps: u32,
    mut observe: impl FnMut(&EpisodeResult, &StepReport),
) -> EpisodeResult {
    let terrain = TerrainView::of(terrains, setup.params.terrain as usize);
    let mut d = setup.data(&terrain);
    let result = |d: &Data| EpisodeResult {
        state: d.state,
        neural: d.neural,
        metrics: d.metrics,
    };
    for _ in 0..steps {
        if d.state.status & STATUS_FROZEN != 0 {
            break;
        }
        let report = step(c, &mut d);
        observe(&result(&d), &report);
    }
    result(&d)
}

/// One episode's outcome, as `simulate --json` reports it (SI units).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Episode {
    /// The trunk touched the ground or pitched past the limit.
    pub fell: bool,
    /// The state blew up; the instance was frozen.
    pub diverged: bool,
    /// The trunk reached the goal line without falling (it may have fallen afterwards).
    pub crossed: bool,
    /// The episode succeeded: it crossed and was still standing `sim.success_hold` s later.
    pub success: bool,
    /// s, time of the fall.
    pub t_fall_s: Option<f32>,
    /// s, time the goal line was reached.
    pub t_cross_s: Option<f32>,
    /// m, trunk x travelled.
    pub distance_m: f32,
    /// m/s, distance over the time stepped.
    pub speed_mps: f32,
    /// s, mean time between touchdowns of the same foot (null before 3 touchdowns).
    pub period_s: Option<f32>,
    /// m, distance per gait cycle: speed × period.
    pub stride_m: Option<f32>,
    /// Fraction of the gait cycle a foot is on the ground.
    pub duty_factor: Option<f32>,
    /// J in the motor windings.
    pub joule_loss_j: f32,
    /// Joule loss per weight and distance, J/(N·m) (null if the robot did not move forward).
    pub cost_of_transport: Option<f32>,
    /// s simulated.
    pub time_s: f32,
}

impl Episode {
    /// The summary of one instance's state and metrics.
    pub fn from_metrics(c: &ModelConsts, state: &State, m: &Metrics) -> Self {
        let mut period_sum = 0.0;
        let mut period_legs = 0;
        let mut stance = 0.0;
        let mut window = 0.0;
        for i in 0..NLEGS {
            if m.touchdowns[i] >= 3 {
                let w = m.last_touchdown[i] - m.first_touchdown[i];
                period_sum += w / (m.touchdowns[i] - 1) as f32;
                period_legs += 1;
                stance += m.stance_window[i];
                window += w;
            }
        }
        let period = (period_legs > 0).then(|| period_sum / period_legs as f32);
        let speed = if m.alive_time > 0.0 {
            m.distance / m.alive_time
        } else {
            0.0
        };
        let cot = (m.distance > 0.01).then(|| m.joule / (c.total_mass * c.gravity * m.distance));
        Self {
            fell: state.status & STATUS_FELL != 0,
            diverged: state.status & STATUS_DIVERGED != 0,
            crossed: state.status & STATUS_CROSSED != 0,
            success: state.status & STATUS_STOOD != 0,
            t_fall_s: (m.t_fall >= 0.0).then_some(m.t_fall),
            t_cross_s: (m.t_cross >= 0.0).then_some(m.t_cross),
            distance_m: m.distance,
            speed_mps: speed,
            period_s: period,
            stride_m: period.map(|p| p * speed),
            duty_factor: (window > 0.0).then(|| stance / window),
            joule_loss_j: m.joule,
            cost_of_transport: cot,
            time_s: m.alive_time,
        }
    }
}

/// The batch's summary line: counts and rates.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    /// Instances.
    pub count: usize,
    /// Fraction that crossed the goal line.
    pub crossed_rate: f32,
    /// Fraction that succeeded: crossed, and still standing `sim.success_hold` s later.
    pub success_rate: f32,
    /// Fraction that fell.
    pub fell_rate: f32,
    /// Fraction that diverged.
    pub diverged_rate: f32,
    /// Mean of the instances' speeds, m/s.
    pub mean_speed_mps: f32,
    /// Mean distance, m.
    pub mean_distance_m: f32,
}

impl Summary {
    /// Summarises episodes.
    pub fn of(episodes: &[Episode]) -> Self {
        let n = episodes.len().max(1) as f32;
        let rate = |f: fn(&Episode) -> bool| episodes.iter().filter(|e| f(e)).count() as f32 / n;
        Self {
            count: episodes.len(),
            crossed_rate: rate(|e| e.crossed),
            success_rate: rate(|e| e.success),
            fell_rate: rate(|e| e.fell),
            diverged_rate: rate(|e| e.diverged),
            mean_speed_mps: episodes.iter().map(|e| e.speed_mps).sum::<f32>() / n,
            mean_distance_m: episodes.iter().map(|e| e.distance_m).sum::<f32>() / n,
        }
    }
}
