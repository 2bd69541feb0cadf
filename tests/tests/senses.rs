//! The sensed signals (`engine::senses`): each filter's step response against its closed form,
//! the stumble memory's count and decay, and what each signal reads while Table 1 walks the
//! paper's terrains.

use engine::contact::ContactForces;
use engine::controller::REFLEX_ALL;
use engine::kinematics::Kinematics;
use engine::senses::{SIGNALS, SignalId, senses};
use engine::state::{NeuralState, foot_slot};
use engine::{ControllerKind, EpisodeSetup, Gains, InstanceParams, Model, ModelConsts};
use quadcpg_tests::{run_watching, terrain};

fn consts() -> ModelConsts {
    ModelConsts::from_model(&Model::default())
}

#[test]
fn each_low_pass_follows_a_held_input_as_one_minus_its_decay() {
    // y_n = x·(1 − (1 − dt/τ)^n) for a held input x from y_0 = 0.
    let c = consts();
    let kin = Kinematics {
        pitch: 0.2,
        pitch_rate: -1.5,
        ..Default::default()
    };
    let mut contact = ContactForces::default();
    let weight = c.total_mass * c.gravity;
    contact.forces[foot_slot(0)] = glam::Vec2::new(0.0, 0.75 * weight);
    contact.forces[foot_slot(3)] = glam::Vec2::new(0.0, 0.25 * weight);
    let mut n = NeuralState {
        flexor_timer: [-1.0; 4],
        ..Default::default()
    };
    let steps = 2000;
    for _ in 0..steps {
        let mut next = n;
        senses(&c, &kin, &contact, &n, &mut next);
        n = next;
    }
    for (sig, x) in [
        (SignalId::Pitch, 0.2),
        (SignalId::PitchRate, -1.5),
        (SignalId::LoadShift, 0.5),
    ] {
        let a = c.dt / sig.signal().tau;
        let want = x * (1.0 - (1.0f64 - a as f64).powi(steps) as f32);
        let got = n.sensed[sig as usize];
        assert!(
            (got - want).abs() < 1e-4 * x.abs(),
            "{sig}: {got} against {want}"
        );
    }
    assert_eq!(
        n.sensed[SignalId::Stumble as usize],
        0.0,
        "no flexor response, no stumble"
    );
}

#[test]
fn each_flexor_response_onset_adds_one_stumble_that_decays_with_its_time_constant() {
    let c = consts();
    let kin = Kinematics::default();
    let contact = ContactForces::default();
    let before = NeuralState {
        flexor_timer: [-1.0, 0.02, -1.0, -1.0],
        ..Default::default()
    };
    // Two legs' responses start this step (LF and LH); RF's was already running.
    let mut next = NeuralState {
        flexor_timer: [c.dt, 0.02 + c.dt, c.dt, -1.0],
        ..before
    };
    senses(&c, &kin, &contact, &before, &mut next);
    let st = SignalId::Stumble as usize;
    assert_eq!(next.sensed[st], 2.0);
    // Then, with no onset, it decays by dt/τ a step: to 1/e of itself in τ.
    let mut n = next;
    let tau = SIGNALS[st].tau;
    for _ in 0..(tau / c.dt).round() as usize {
        let mut m = n;
        senses(&c, &kin, &contact, &n, &mut m);
        n = m;
    }
    let e = 2.0 / std::f32::consts::E;
    assert!(
        (n.sensed[st] - e).abs() < 2e-3 * e,
        "{} against {e}",
        n.sensed[st]
    );
}

/// Table 1 walking `spec` for `duration` s: every step's sensed signals, and whether it fell.
fn walk_or_fall(spec: &str, duration: f32) -> (Vec<[f32; 4]>, bool) {
    let c = consts();
    let set = terrain(spec);
    let params = InstanceParams {
        terrain: 0,
        controller: ControllerKind::Cpg as u32,
        flags: 0,
        reflexes: REFLEX_ALL,
    };
    let setup = EpisodeSetup::standing(&c, &set, params, Gains::default(), 0.0, 0.0);
    let mut out = Vec::new();
    let steps = (duration / c.dt) as usize;
    let (end, _) = run_watching(&c, &set, &setup, steps, |s, r| {
        if s.status & engine::state::STATUS_FROZEN == 0 {
            out.push(r.neural.sensed)
        }
    });
    (out, end.state.status & engine::state::STATUS_FELL != 0)
}

/// The same, for a walk Table 1 survives.
fn walk(spec: &str, duration: f32) -> Vec<[f32; 4]> {
    let (out, fell) = walk_or_fall(spec, duration);
    assert!(!fell, "{spec}: Table 1 fell");
    out
}

#[test]
fn the_pitch_signal_reads_the_slope_and_the_load_shifts_to_the_lower_legs() {
    let p = SignalId::Pitch as usize;
    let ls = SignalId::LoadShift as usize;
    let extreme = |v: &[[f32; 4]], k: usize, sign: f32| {
        v.iter().map(|s| sign * s[k]).fold(f32::MIN, f32::max) * sign
    };
    let flat = walk("flat", 8.0);
    let up = walk("slope:12", 12.0);
    let down = walk("slope:-12", 12.0);
    let settled = &flat[4000..];
    let flat_pitch = settled.iter().map(|s| s[p].abs()).fold(0.0, f32::max);
    let up_pitch = extreme(&up, p, 1.0);
    let down_pitch = extreme(&down, p, -1.0);
    // 12° is 0.21 rad: the trunk follows the slope (nose up on a climb), the trot's own pitching
    // is filtered out on flat ground.
    assert!(flat_pitch < 0.05, "flat: {flat_pitch}");
    assert!(up_pitch > 0.12, "slope up: {up_pitch}");
    assert!(down_pitch < -0.12, "slope down: {down_pitch}");
    // On the descent (while the trunk is pitched down by more than 0.1 rad) the fore legs carry
    // more of the weight than on flat ground, on the climb the hind legs.
    let mean = |v: &[[f32; 4]]| {
        let on: Vec<f32> = v
            .iter()
            .filter(|s| s[p].abs() > 0.1)
            .map(|s| s[ls])
            .collect();
        on.iter().sum::<f32>() / on.len().max(1) as f32
    };
    let f = settled.iter().map(|s| s[ls]).sum::<f32>() / settled.len() as f32;
    let (u, d) = (mean(&up), mean(&down));
    assert!(
        d > f + 0.05 && u < f - 0.05,
        "load shift: flat {f}, up {u}, down {d}"
    );
}

#[test]
fn the_stumble_memory_rises_at_a_high_step_and_stays_low_on_flat_ground() {
    // Table 1 clears the paper's 3 cm step without a stumble; at 5 cm its fore legs hit the face.
    let st = SignalId::Stumble as usize;
    let most = |v: &[[f32; 4]]| v.iter().map(|s| s[st]).fold(0.0, f32::max);
    let flat = most(&walk("flat", 8.0));
    let step = most(&walk_or_fall("step:0.05", 10.0).0);
    assert!(step >= 0.9, "step: {step}");
    assert!(flat < 0.5, "flat: {flat}");
}
