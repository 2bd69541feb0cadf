//! The sensed signals (`engine::senses`): each filter's step response against its closed form,
//! the stumble memory's count and decay, and what each signal reads while Table 1 walks the
//! paper's terrains.

use engine::contact::ContactForces;
use engine::contact::{TerrainLanes, TerrainView};
use engine::controller::REFLEX_ALL;
use engine::kinematics::Kinematics;
use engine::senses::{NSIGNALS, PREVIEW_EVERY, SIGNALS, SignalId, preview, senses};
use engine::state::{NeuralState, foot_slot};
use engine::{ControllerKind, EpisodeSetup, Gains, InstanceParams, Model, ModelConsts};
use quadcpg_tests::{run_watching, terrain};

fn consts() -> ModelConsts {
    ModelConsts::from_model(&Model::default())
}

/// Kinematics with both fore feet at `x` (the leading one `lead` further on), the rest at rest.
fn fore_feet_at(x: f32, lead: f32) -> Kinematics {
    let mut kin = Kinematics::default();
    kin.legs[0].foot = glam::Vec2::new(x, 0.0);
    kin.legs[1].foot = glam::Vec2::new(x - lead, 0.0);
    kin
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
    let set = terrain("flat");
    let view = TerrainView::of(&set, 0);
    let flat = TerrainLanes::one(&view);
    let steps = 2000;
    for k in 0..steps {
        let mut next = n;
        senses(&c, &flat, k, &kin, &contact, &n, &mut next);
        n = next;
    }
    for (sig, x) in [
        (SignalId::Pitch, 0.2),
        (SignalId::PitchRate, -1.5),
        (SignalId::LoadShift, 0.5),
    ] {
        let a = c.dt / sig.signal().tau;
        let want = x * (1.0 - (1.0f64 - a as f64).powi(steps as i32) as f32);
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
    let set = terrain("flat");
    let view = TerrainView::of(&set, 0);
    let flat = TerrainLanes::one(&view);
    let before = NeuralState {
        flexor_timer: [-1.0, 0.02, -1.0, -1.0],
        ..Default::default()
    };
    // Two legs' responses start this step (LF and LH); RF's was already running.
    let mut next = NeuralState {
        flexor_timer: [c.dt, 0.02 + c.dt, c.dt, -1.0],
        ..before
    };
    senses(&c, &flat, 0, &kin, &contact, &before, &mut next);
    let st = SignalId::Stumble as usize;
    assert_eq!(next.sensed[st], 2.0);
    // Then, with no onset, it decays by dt/τ a step: to 1/e of itself in τ.
    let mut n = next;
    let tau = SIGNALS[st].tau;
    for k in 0..(tau / c.dt).round() as u32 {
        let mut m = n;
        senses(&c, &flat, k + 1, &kin, &contact, &n, &mut m);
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
fn walk_or_fall(spec: &str, duration: f32) -> (Vec<[f32; NSIGNALS]>, bool) {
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
fn walk(spec: &str, duration: f32) -> Vec<[f32; NSIGNALS]> {
    let (out, fell) = walk_or_fall(spec, duration);
    assert!(!fell, "{spec}: Table 1 fell");
    out
}

#[test]
fn the_pitch_signal_reads_the_slope_and_the_load_shifts_to_the_lower_legs() {
    let p = SignalId::Pitch as usize;
    let ls = SignalId::LoadShift as usize;
    let extreme = |v: &[[f32; NSIGNALS]], k: usize, sign: f32| {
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
    let mean = |v: &[[f32; NSIGNALS]]| {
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
    let most = |v: &[[f32; NSIGNALS]]| v.iter().map(|s| s[st]).fold(0.0, f32::max);
    let flat = most(&walk("flat", 8.0));
    let step = most(&walk_or_fall("step:0.05", 10.0).0);
    assert!(step >= 0.9, "step: {step}");
    assert!(flat < 0.5, "flat: {flat}");
}

/// The preview (rise, roughness) of the lanes-of-one `kin` on `spec`.
fn preview_on(spec: &str, kin: &Kinematics) -> (f32, f32) {
    let (rise, rough, _) = preview3(spec, kin);
    (rise, rough)
}

/// The whole preview (rise, roughness, face) of the lanes-of-one `kin` on `spec`.
fn preview3(spec: &str, kin: &Kinematics) -> (f32, f32, f32) {
    let set = terrain(spec);
    let view = TerrainView::of(&set, 0);
    preview(&TerrainLanes::one(&view), kin, true)
}

/// x of the first vertex of `spec` above the ground's start (a feature's face).
fn first_rise(spec: &str) -> f32 {
    let p = terrains::Profile::from_spec(spec).unwrap();
    p.vertices.iter().find(|v| v.z > 1e-4).unwrap().x
}

#[test]
fn the_preview_reads_a_step_as_its_height_a_slope_as_its_grade_and_bumps_as_roughness() {
    // A 6 cm step 0.15 m ahead of the leading fore foot: 0.2 m ahead is on top, 0.1 m before it.
    let face = first_rise("step:0.06");
    let (rise, rough) = preview_on("step:0.06", &fore_feet_at(face - 0.15, 0.05));
    assert!(
        (rise - 0.06).abs() < 1e-6 && rough.abs() < 1e-6,
        "step: {rise} {rough}"
    );
    // The leading foot counts: the hind-most fore foot is 0.3 m back, where all is flat ahead.
    let (rise, _) = preview_on("step:0.06", &fore_feet_at(face - 0.15, 0.3));
    assert!((rise - 0.06).abs() < 1e-6, "the leading fore foot: {rise}");
    // A step down of 6 cm: the same, negative.
    let (rise, rough) = preview_on(
        "drop:0.06",
        &fore_feet_at(first_drop("drop:0.06") - 0.15, 0.0),
    );
    assert!(
        (rise + 0.06).abs() < 1e-6 && rough.abs() < 1e-6,
        "drop: {rise} {rough}"
    );
    // On a 12° slope down, wholly on the ramp: 0.2 m · tan(−12°), no roughness.
    let p = terrains::Profile::from_spec("slope:-12").unwrap();
    let start = p.vertices[1].x;
    let (rise, rough) = preview_on("slope:-12", &fore_feet_at(start + 0.3, 0.0));
    let want = 0.2 * (-12f32).to_radians().tan();
    assert!(
        (rise - want).abs() < 1e-5 && rough.abs() < 1e-5,
        "slope: {rise} against {want}, {rough}"
    );
    // Over 5 cm bumps, somewhere within the first 0.6 m of them the three points straddle one.
    let b = first_rise("bumps:0.05") - 0.2;
    let most = (0..60)
        .map(|i| preview_on("bumps:0.05", &fore_feet_at(b + 0.01 * i as f32, 0.0)).1)
        .fold(0.0, f32::max);
    assert!(most > 0.02, "bumps: roughness at most {most}");
    // Flat ground reads nothing.
    assert_eq!(preview3("flat", &fore_feet_at(0.7, 0.1)), (0.0, 0.0, 0.0));
}

#[test]
fn the_face_preview_reads_a_step_or_a_drop_as_its_height_and_a_slope_as_nothing() {
    // A 6 cm step with its face in either 0.1 m interval ahead: the whole rise is a face.
    let face = first_rise("step:0.06");
    for ahead in [0.05, 0.15] {
        let (rise, _, f) = preview3("step:0.06", &fore_feet_at(face - ahead, 0.0));
        assert!((rise - 0.06).abs() < 1e-6, "{ahead}: rise {rise}");
        assert!((f - 0.06).abs() < 1e-6, "{ahead}: face {f}");
    }
    // A drop's face is negative, as its rise is.
    let (_, _, f) = preview3(
        "drop:0.06",
        &fore_feet_at(first_drop("drop:0.06") - 0.05, 0.0),
    );
    assert!((f + 0.06).abs() < 1e-6, "drop: face {f}");
    // Wholly on a 17° ramp the rise is a 6 cm step's, and there is no face: the two intervals
    // rise alike (their difference is the f32 rounding of the heights).
    for grade in [17.0f32, -17.0] {
        let spec = format!("slope:{grade}");
        let p = terrains::Profile::from_spec(&spec).unwrap();
        let (rise, _, f) = preview3(&spec, &fore_feet_at(p.vertices[1].x + 0.3, 0.0));
        let want = 0.2 * grade.to_radians().tan();
        assert!(
            (rise - want).abs() < 1e-5,
            "{grade}°: rise {rise} against {want}"
        );
        assert!(f.abs() < 1e-5, "{grade}°: face {f}");
    }
    // At a ramp's foot (the first 0.1 m flat, the next on the ramp) all of the rise lies in one
    // interval: for that moment it reads as a face of the ramp's first 0.1 m of rise.
    let p = terrains::Profile::from_spec("slope:17").unwrap();
    let (rise, _, f) = preview3("slope:17", &fore_feet_at(p.vertices[1].x - 0.1, 0.0));
    assert!(
        (f - rise).abs() < 1e-5 && rise > 0.02,
        "ramp's foot: {rise} {f}"
    );
    // Over a bump (up then down) the rise is small and so is the face, however bent the ground.
    let b = first_rise("bumps:0.05") - 0.2;
    for i in 0..60 {
        let (rise, _, f) = preview3("bumps:0.05", &fore_feet_at(b + 0.01 * i as f32, 0.0));
        assert!(
            f.abs() <= rise.abs() && f * rise >= 0.0,
            "bumps: {rise} {f}"
        );
    }
}

/// x of the first vertex of `spec` below the ground's start (a drop's edge).
fn first_drop(spec: &str) -> f32 {
    let p = terrains::Profile::from_spec(spec).unwrap();
    p.vertices.iter().find(|v| v.z < -1e-4).unwrap().x
}

#[test]
fn the_preview_is_read_every_preview_every_steps_and_held_in_between() {
    let c = consts();
    let set = terrain("step:0.06");
    let view = TerrainView::of(&set, 0);
    let lanes = TerrainLanes::one(&view);
    let face = first_rise("step:0.06");
    let contact = ContactForces::default();
    let rise = SignalId::PreviewRise as usize;
    let mut n = NeuralState::default();
    let mut seen = Vec::new();
    for k in 0..3 * PREVIEW_EVERY {
        // The feet walk 2 mm a step toward the step: the preview sees it come 0.2 m out.
        let kin = fore_feet_at(
            face - 0.2 - 0.001 * PREVIEW_EVERY as f32 + 0.002 * k as f32,
            0.0,
        );
        let mut next = n;
        senses(&c, &lanes, k, &kin, &contact, &n, &mut next);
        n = next;
        seen.push(n.sensed[rise]);
    }
    // The first read is 0.2 m + PREVIEW_EVERY mm short of the face (flat); the second just past
    // it (on top); the third too. In between each read is held, word for word.
    let e = PREVIEW_EVERY as usize;
    assert_eq!(seen[0], 0.0);
    assert!(seen[..e].iter().all(|&r| r == seen[0]));
    assert!((seen[e] - 0.06).abs() < 1e-6, "{}", seen[e]);
    assert!(seen[e..2 * e].iter().all(|&r| r == seen[e]));
}
