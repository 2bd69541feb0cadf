//! Shared helpers for the integration tests: build a model and terrain, step one instance while
//! watching every step.

pub mod fuzz;

use engine::terrains::{Profile, TerrainSet};
use engine::{
    EpisodeSetup, Gains, InstanceParams, Metrics, Model, ModelConsts, StepReport, TerrainView, step,
};

/// A packed set of one terrain from its SPEC string.
pub fn terrain(spec: &str) -> TerrainSet {
    TerrainSet::pack(&[Profile::from_spec(spec).expect("valid terrain spec")])
}

/// The default model with every motor damping set to zero (for conservation tests).
pub fn undamped_model() -> Model {
    let mut m = Model::default();
    m.hip_motor.damping = 0.0;
    m.knee_motor.damping = 0.0;
    m
}

/// Instance parameters for terrain 0 with a controller code and flags.
pub fn params(controller: engine::ControllerKind, flags: u32) -> InstanceParams {
    InstanceParams {
        terrain: 0,
        controller: controller as u32,
        flags,
        reflexes: 0,
    }
}

/// Steps one episode for `steps` steps, calling `watch` after each step with the new state and
/// what the step measured. Returns the final setup (state, neural) and metrics.
pub fn run_watching(
    c: &ModelConsts,
    set: &TerrainSet,
    setup: &EpisodeSetup,
    steps: usize,
    mut watch: impl FnMut(&engine::State, &StepReport),
) -> (EpisodeSetup, Metrics) {
    let terrain = TerrainView::of(set, setup.params.terrain as usize);
    let mut d = setup.data(&terrain);
    for _ in 0..steps {
        let r = step(c, &mut d);
        watch(&d.state, &r);
    }
    let end = EpisodeSetup {
        state: d.state,
        neural: d.neural,
        ..*setup
    };
    (end, d.metrics)
}

/// The total horizontal momentum of the robot, kg·m/s: row x of the mass matrix (payload
/// included) times q̇, in f64.
pub fn horizontal_momentum(
    c: &ModelConsts,
    payload: f32,
    q: &[f32; engine::NDOF],
    qd: &[f32; engine::NDOF],
) -> f64 {
    let kin = engine::kinematics::kinematics(c, q, qd);
    let (mm, _) = engine::dynamics::mass_matrix_and_bias(c, payload, &kin);
    let mut p = 0.0f64;
    for (m, v) in mm.bb[0].iter().zip(qd) {
        p += f64::from(*m) * f64::from(*v);
    }
    for i in 0..engine::NLEGS {
        p += f64::from(mm.bl[i][0][0]) * f64::from(qd[engine::model::hip_index(i)]);
        p += f64::from(mm.bl[i][0][1]) * f64::from(qd[engine::model::knee_index(i)]);
    }
    p
}

/// A setup with an explicit state, neural state at rest, default gains.
pub fn setup_with_state(
    params: InstanceParams,
    q: [f32; engine::NDOF],
    qd: [f32; engine::NDOF],
) -> EpisodeSetup {
    let c = ModelConsts::from_model(&Model::default());
    let mut state = engine::standing_state(&c, 0.0, 0.0, 0.0);
    state.q = q;
    state.qd = qd;
    EpisodeSetup {
        params,
        disturbance: engine::Disturbance::NONE,
        gains: Gains::default(),
        state,
        neural: engine::NeuralState::default(),
    }
}

/// A small deterministic generator for test inputs (the engine's SplitMix64), uniform in
/// [lo, hi).
pub struct TestRng(engine::starts::SplitMix64);

impl TestRng {
    /// A stream from `seed`.
    pub fn new(seed: u64) -> Self {
        Self(engine::starts::SplitMix64::new(seed))
    }

    /// Next uniform f32 in [lo, hi).
    pub fn uniform(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * ((self.0.next_u64() >> 40) as f32 / (1u64 << 24) as f32)
    }
}

/// The obstacle sweep of the contact and controller tests: trunk held in the air (use with
/// `FLAG_FIX_BASE`), LF hip 2.5 cm before the face of a block at x = 1.0, feet 5 mm above the
/// floor, LF's hip swinging forward at 6 rad/s. Returns `(q, qd)`.
pub fn obstacle_sweep_state(c: &ModelConsts) -> ([f32; engine::NDOF], [f32; engine::NDOF]) {
    let mut q = [0.0; engine::NDOF];
    q[0] = 0.975 - c.hip_x[0];
    q[1] = c.standing_height() + 0.005;
    let mut qd = [0.0; engine::NDOF];
    qd[engine::model::hip_index(0)] = 6.0;
    (q, qd)
}
