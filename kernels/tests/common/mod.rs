//! Shared by the GPU parity tests: the adapter (or a skip), seeded random valid states, and
//! error measures.
#![allow(dead_code)]

use engine::controller::{REFLEX_ALL, trot_initial_neural};
use engine::kinematics::kinematics;
use engine::model::{NDOF, NLEGS, hip_index, knee_index};
use engine::state::{FLAG_FIX_BASE, NCONTACTS};
use engine::{
    ControllerKind, EpisodeSetup, Gains, InstanceParams, Model, ModelConsts, NeuralState, State,
};
use kernels::GpuBackend;
use rand_core::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use terrains::{Profile, TerrainSet};

/// The GPU backend, or `None` with the skip message (a panic under `QUADCPG_REQUIRE_GPU=1`).
pub fn gpu_or_skip() -> Option<GpuBackend> {
    match GpuBackend::new() {
        Ok(g) => Some(g),
        Err(e) => {
            if std::env::var("QUADCPG_REQUIRE_GPU").is_ok_and(|v| v == "1") {
                panic!("QUADCPG_REQUIRE_GPU=1 but there is no usable GPU adapter: {e}");
            }
            eprintln!("skipping: no GPU adapter (set QUADCPG_REQUIRE_GPU=1 to fail instead)");
            None
        }
    }
}

/// A seeded generator with uniform draws.
pub struct Draw(Pcg64);

impl Draw {
    pub fn new(seed: u64) -> Self {
        Self(Pcg64::seed_from_u64(seed))
    }
    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f32, hi: f32) -> f32 {
        let u = (self.0.next_u64() >> 40) as f32 / (1u64 << 24) as f32;
        lo + (hi - lo) * u
    }
    /// Uniform integer in [0, n).
    pub fn below(&mut self, n: u32) -> u32 {
        (((self.0.next_u64() >> 32) * u64::from(n)) >> 32) as u32
    }
}

pub fn model_consts() -> ModelConsts {
    ModelConsts::from_model(&Model::default())
}

/// Random terrains: `random:seed` profiles at several difficulties, plus flat and a step.
pub fn terrain_set(n_random: u64) -> TerrainSet {
    let mut profiles = vec![
        Profile::from_spec("flat").unwrap(),
        Profile::from_spec("step:0.03").unwrap(),
    ];
    for s in 0..n_random {
        profiles.push(terrains::random_profile(100 + s, (s % 5) as f32 / 4.0));
    }
    TerrainSet::pack(&profiles)
}

/// Random disturbances: a third none, the rest a random friction and payload and, half of them,
/// a push whose window holds step 0 (the step a random set-up takes first).
pub fn random_disturbance(c: &ModelConsts, d: &mut Draw) -> engine::Disturbance {
    let none = engine::Disturbance::NONE;
    if d.below(3) == 0 {
        return none;
    }
    let mut out = none
        .with_friction(d.uniform(0.3, 1.2))
        .with_payload(d.uniform(-0.3, 1.5));
    if d.below(2) == 0 {
        out = out.with_push(
            c.dt,
            engine::Push {
                dv: d.uniform(-1.2, 1.2),
                start: 0.0,
                duration: 0.1,
            },
        );
    }
    out
}

/// A random valid state on `terrain` of `set`: trunk anywhere on the first 3 m, random pitch,
/// joints and rates, and the trunk height chosen so that the lowest foot is within ±`reach` m of
/// the ground (so that contacts, and often several, are in play), with random slips and a
/// random neural state, controller, reflexes and (sometimes) a fixed base.
pub fn random_setup(c: &ModelConsts, set: &TerrainSet, d: &mut Draw, reach: f32) -> EpisodeSetup {
    let terrain = d.below(set.len() as u32);
    let mut q = [0.0f32; NDOF];
    let mut qd = [0.0f32; NDOF];
    q[0] = d.uniform(-0.2, 3.0);
    q[2] = d.uniform(-0.3, 0.3);
    for i in 0..NLEGS {
        q[hip_index(i)] = d.uniform(-0.6, 0.6);
        q[knee_index(i)] = d.uniform(-0.1, 1.3);
    }
    qd[0] = d.uniform(-0.5, 1.0);
    qd[1] = d.uniform(-0.5, 0.5);
    qd[2] = d.uniform(-2.0, 2.0);
    for v in qd.iter_mut().skip(3) {
        *v = d.uniform(-6.0, 6.0);
    }
    // Lowest foot bottom relative to the ground under it, with the trunk at z = 0.
    let kin = kinematics(c, &q, &qd);
    let gap = (0..NLEGS)
        .map(|i| {
            let f = kin.legs[i].foot;
            f.y - c.foot_radius - set.height_at(terrain as usize, f.x)
        })
        .fold(f32::INFINITY, f32::min);
    // Depth away from 0 so that no contact sits on its threshold.
    let depth = d.uniform(0.0005, reach) * if d.below(3) == 0 { -1.0 } else { 1.0 };
    q[1] = -gap - depth;
    let mut slip = [0.0f32; NCONTACTS];
    for s in slip.iter_mut() {
        *s = d.uniform(-2e-4, 2e-4);
    }
    let gains = Gains::default();
    let mut neural = trot_initial_neural(&gains, d.uniform(0.0, 1.0));
    for i in 0..NLEGS {
        neural.u_e[i] += d.uniform(-1.0, 1.0);
        neural.u_f[i] += d.uniform(-1.0, 1.0);
        neural.v_e[i] += d.uniform(0.0, 1.0);
        neural.v_f[i] += d.uniform(0.0, 1.0);
        if d.below(3) == 0 {
            neural.flexor_timer[i] = d.uniform(0.0, 0.1);
        }
    }
    let controller = match d.below(4) {
        0 => ControllerKind::None,
        1 => ControllerKind::Stand,
        _ => ControllerKind::Cpg,
    } as u32;
    let params = InstanceParams {
        terrain,
        controller,
        flags: if d.below(8) == 0 { FLAG_FIX_BASE } else { 0 },
        reflexes: if d.below(3) == 0 {
            d.below(32)
        } else {
            REFLEX_ALL
        },
    };
    // The disturbances from a generator of their own, so that the states above are the ones
    // every test drew before disturbances existed.
    let mut dd = Draw::new(u64::from(q[0].to_bits()) << 20 ^ u64::from(terrain));
    let disturbance = random_disturbance(c, &mut dd);
    // The sensed signals and (for half of the setups) a gain schedule, from a generator of their
    // own too.
    let mut ds = Draw::new(u64::from(q[2].to_bits()) << 16 ^ u64::from(terrain) ^ 0x5eed);
    let mut gains = gains;
    random_schedule(&mut ds, &mut gains, &mut neural);
    random_blend(&mut ds, &mut gains);
    EpisodeSetup {
        params,
        disturbance,
        gains,
        state: State {
            q,
            qd,
            slip,
            time: d.uniform(0.0, 2.0),
            status: 0,
            contacts: d.below(1 << 16),
            steps: 0,
        },
        neural,
    }
}

/// Sensed signals within their scales, and for half of the draws a schedule of a few Δ (each
/// within a third of its limit) on schedulable gains.
pub fn random_schedule(d: &mut Draw, gains: &mut Gains, neural: &mut NeuralState) {
    use engine::senses::SignalId;
    for sig in SignalId::ALL {
        let scale = sig.signal().scale;
        neural.sensed[sig as usize] = d.uniform(-scale, scale);
    }
    if d.below(2) == 0 {
        return;
    }
    for _ in 0..1 + d.below(6) {
        let gain = engine::GainId::ALL[d.below(engine::GainId::ALL.len() as u32) as usize];
        if engine::schedule::UNSCHEDULABLE.contains(&gain) {
            continue;
        }
        let sig = SignalId::ALL[d.below(SignalId::ALL.len() as u32) as usize];
        let limit = engine::schedule::delta_limit(gain, sig) / 3.0;
        gains.schedule.set(gain, sig, d.uniform(-limit, limit));
    }
}

/// For half of the draws a blend: each gate with a bias that leaves it shut, open or between,
/// weights on a few signals and shifts of a few schedulable gains (each within a third of its
/// limit).
pub fn random_blend(d: &mut Draw, gains: &mut Gains) {
    use engine::schedule::{GateInput, NGATES};
    use engine::senses::SignalId;
    if d.below(2) == 0 {
        return;
    }
    for k in 0..NGATES {
        gains
            .blend
            .set_gate(k, GateInput::Bias, d.uniform(-0.5, 1.5));
        for _ in 0..1 + d.below(3) {
            let sig = SignalId::ALL[d.below(SignalId::ALL.len() as u32) as usize];
            let limit = GateInput::Signal(sig).limit() / 30.0;
            gains
                .blend
                .set_gate(k, GateInput::Signal(sig), d.uniform(-limit, limit));
        }
        for _ in 0..1 + d.below(4) {
            let gain = engine::GainId::ALL[d.below(engine::GainId::ALL.len() as u32) as usize];
            if engine::schedule::UNSCHEDULABLE.contains(&gain) {
                continue;
            }
            let (lo, hi) = gain.bounds();
            let w = (hi - lo) / 3.0;
            gains.blend.set_shift(k, gain, d.uniform(-w, w));
        }
    }
}

/// `|a − b| / (rtol·|b| + atol)`: ≤ 1 is within tolerance.
pub fn scaled_error(a: f32, b: f32, rtol: f32, atol: f32) -> f32 {
    (a - b).abs() / (rtol * b.abs() + atol)
}

/// The largest scaled error over two slices, and where.
pub fn worst(a: &[f32], b: &[f32], rtol: f32, atol: f32) -> (f32, usize) {
    a.iter()
        .zip(b)
        .enumerate()
        .map(|(i, (x, y))| (scaled_error(*x, *y, rtol, atol), i))
        .fold((0.0, 0), |acc, e| if e.0 > acc.0 { e } else { acc })
}

/// The neural state as floats.
pub fn neural_floats(n: &NeuralState) -> &[f32] {
    bytemuck::cast_slice(std::slice::from_ref(n))
}
