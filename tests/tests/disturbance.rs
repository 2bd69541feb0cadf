//! The world's per-instance disturbances (friction, payload, push): each against its physics,
//! and each neutral when absent, bit for bit.

use engine::contact::{ContactHints, TerrainLanes, contact_forces};
use engine::disturbance::{Push, check_friction, check_payload};
use engine::kinematics::kinematics;
use engine::model::{NDOF, NLEGS, hip_index, knee_index};
use engine::state::{FLAG_STOP_WHEN_DECIDED, NCONTACTS, foot_slot};
use engine::terrains::TerrainSet;
use engine::{
    Backend, ControllerKind, CpuBackend, Disturbance, EpisodeSetup, Gains, InstanceParams,
    LaneWidth, Model, ModelConsts, TerrainView,
};
use quadcpg_tests::{horizontal_momentum, params, run_watching, setup_with_state, terrain};

fn consts() -> ModelConsts {
    ModelConsts::from_model(&Model::default())
}

/// The robot high in the air, at rest, passive: nothing but gravity and the push acts on it.
fn in_flight() -> EpisodeSetup {
    let mut q = [0.0f32; NDOF];
    q[1] = 3.0;
    for i in 0..NLEGS {
        q[hip_index(i)] = 0.1;
        q[knee_index(i)] = 0.4;
    }
    setup_with_state(params(ControllerKind::None, 0), q, [0.0; NDOF])
}

/// The horizontal momentum's change over a flight of `steps` with `push`, against the impulse
/// (relative error), on `model`.
fn push_in_flight(model: &Model, dv: f32, payload: f32, duration: f32, steps: usize) -> (f64, f64) {
    let c = ModelConsts::from_model(model);
    let set = terrain("flat");
    let mut s = in_flight();
    let push = Push {
        dv,
        start: 0.05,
        duration,
    };
    s.disturbance = Disturbance::NONE
        .with_payload(payload)
        .with_push(c.dt, push);
    let p0 = horizontal_momentum(&c, payload, &s.state.q, &s.state.qd);
    let (end, _) = run_watching(&c, &set, &s, steps, |st, _| {
        assert!(st.contacts == 0, "no contact in flight");
    });
    let p1 = horizontal_momentum(&c, payload, &end.state.q, &end.state.qd);
    let impulse = f64::from(c.total_mass + payload) * f64::from(dv);
    (p1 - p0, ((p1 - p0) - impulse).abs() / impulse.abs())
}

#[test]
fn a_push_in_flight_changes_the_momentum_by_its_impulse_to_the_integrators_first_order() {
    // The push acts on the trunk's centre, above the whole robot's: it also pitches the robot,
    // and the free joints swing, so the mass matrix changes within the push and semi-implicit
    // Euler carries the impulse into the momentum to O(dt) (the error halves with dt), down to
    // the f32 state's rounding (a few 1e-6 of the momentum over the steps of a flight).
    let free = Model::default();
    let mut rigid = free.clone();
    rigid.hip_motor.damping = 1.0e6;
    rigid.knee_motor.damping = 1.0e6;
    for model in [&free, &rigid] {
        for (dv, payload) in [(0.8f32, 0.0f32), (-0.5, 0.0), (1.2, 1.0)] {
            let (dp, rel) = push_in_flight(model, dv, payload, 0.1, 400);
            assert!(
                rel < 2e-5,
                "Δv {dv}, payload {payload}: Δp {dp} (rel {rel:e})"
            );
        }
    }
    let (_, at_dt) = push_in_flight(&free, 0.8, 0.0, 0.1, 400);
    let mut half = free.clone();
    half.sim.dt = 0.5 * free.sim.dt;
    let (_, at_half) = push_in_flight(&half, 0.8, 0.0, 0.1, 800);
    let order = at_dt / at_half;
    assert!(
        (1.6..2.4).contains(&order),
        "rel {at_dt:e} at dt, {at_half:e} at dt/2"
    );
    let c = ModelConsts::from_model(&free);
    let d = Disturbance::NONE.with_push(
        c.dt,
        Push {
            dv: 0.8,
            start: 0.05,
            duration: 0.1,
        },
    );
    let back = d.push(c.dt).unwrap();
    assert!((back.dv - 0.8).abs() < 1e-5 && (back.start - 0.05).abs() < 1e-6);
}

#[test]
fn the_push_acts_only_in_its_window() {
    let c = consts();
    let set = terrain("flat");
    let mut s = in_flight();
    s.disturbance = s.disturbance.with_push(
        c.dt,
        Push {
            dv: 0.5,
            start: 0.02,
            duration: 0.05,
        },
    );
    let mut forces = Vec::new();
    run_watching(&c, &set, &s, 200, |_, r| forces.push(r.push_force));
    let first = (0.02 / c.dt).round() as usize;
    let n = (0.05 / c.dt).round() as usize;
    for (k, f) in forces.iter().enumerate() {
        let inside = (first..first + n).contains(&k);
        assert_eq!(*f != 0.0, inside, "step {k}: push force {f}");
    }
    // The force it delivers, summed over its steps, is the whole robot's mass times Δv.
    let impulse: f64 = forces.iter().map(|f| f64::from(*f) * f64::from(c.dt)).sum();
    let want = f64::from(c.total_mass) * 0.5;
    assert!(
        ((impulse - want) / want).abs() < 1e-6,
        "impulse {impulse} against {want}"
    );
    assert_eq!(forces[first], s.disturbance.push_force(&c));
}

/// The robot standing on terrain 0, its posture held by the joint PD.
fn standing_still(c: &ModelConsts, set: &TerrainSet) -> EpisodeSetup {
    let p = params(ControllerKind::Stand, 0);
    EpisodeSetup::standing(c, set, p, Gains::default(), 0.0, 0.0)
}

fn walkers(c: &ModelConsts, set: &TerrainSet, n: usize) -> Vec<EpisodeSetup> {
    let base = InstanceParams {
        terrain: 0,
        controller: ControllerKind::Cpg as u32,
        flags: FLAG_STOP_WHEN_DECIDED,
        reflexes: engine::controller::REFLEX_ALL,
    };
    let starts = engine::starts::instance_starts(7, n);
    engine::episode::standing_setups(c, set, base, Gains::default(), &starts, |_| 0)
}

#[test]
fn no_disturbance_and_a_zero_push_are_the_undisturbed_run_bit_for_bit() {
    let c = consts();
    let set = terrain("course");
    let plain = walkers(&c, &set, 8);
    let zero: Vec<_> = plain
        .iter()
        .map(|s| {
            s.disturbed(
                Disturbance::NONE
                    .with_payload(0.0)
                    .with_friction(c.friction)
                    .with_push(
                        c.dt,
                        Push {
                            dv: 0.0,
                            start: 2.0,
                            duration: 0.1,
                        },
                    ),
            )
        })
        .collect();
    assert!(
        zero[0].disturbance.push_steps > 0,
        "the zero push has a window"
    );
    let steps = (12.0 / c.dt) as u32;
    for width in [LaneWidth::Scalar, LaneWidth::detect()] {
        let mut cpu = CpuBackend::new().with_lanes(width);
        let a = cpu.run(&c, &set, &plain, steps).unwrap();
        let b = cpu.run(&c, &set, &zero, steps).unwrap();
        assert_eq!(a, b, "{width:?}");
    }
}

#[test]
fn a_sliding_foot_is_held_to_mu_times_its_normal_force() {
    let c = consts();
    let set = terrain("flat");
    let view = TerrainView::of(&set, 0);
    // Every foot 2 mm into the ground, the trunk moving forward fast: every foot slides.
    let s = engine::standing_state(&c, 0.0, 0.0, 0.0);
    let mut q = s.q;
    q[1] -= 0.002;
    let mut qd = [0.0f32; NDOF];
    qd[0] = 3.0;
    let kin = kinematics(&c, &q, &qd);
    for mu in [0.3f32, 0.8] {
        let mut slip = [0.0f32; NCONTACTS];
        let mut tau = [0.0f32; NDOF];
        let out = contact_forces(
            &c,
            mu,
            &TerrainLanes::one(&view),
            &kin,
            &mut slip,
            &mut tau,
            None::<&mut ContactHints<f32>>,
        );
        for i in 0..NLEGS {
            let f = out.forces[foot_slot(i)];
            assert!(f.y > 1.0, "foot {i} carries weight");
            assert!(
                (f.x.abs() - mu * f.y).abs() < 1e-4 * f.y,
                "μ {mu}: |f_t| {} against μ·f_n {}",
                f.x.abs(),
                mu * f.y
            );
            assert!(f.x < 0.0, "friction opposes the forward slide");
        }
    }
}

#[test]
fn a_payload_is_the_trunk_made_heavier_and_the_ground_carries_it() {
    let c = consts();
    let payload = 1.2f32;
    // The mass matrix with the payload is the one of a model whose trunk weighs that much more.
    let mut heavy = Model::default();
    heavy.trunk.mass += payload;
    let ch = ModelConsts::from_model(&heavy);
    let mut rng = quadcpg_tests::TestRng::new(5);
    for _ in 0..5 {
        let mut q = [0.0f32; NDOF];
        let mut qd = [0.0f32; NDOF];
        for j in 0..NDOF {
            q[j] = rng.uniform(-0.5, 0.5);
            qd[j] = rng.uniform(-2.0, 2.0);
        }
        let kin = kinematics(&c, &q, &qd);
        let (a, ba) = engine::dynamics::mass_matrix_and_bias(&c, payload, &kin);
        let (b, bb) = engine::dynamics::mass_matrix_and_bias(&ch, 0.0, &kin);
        for r in 0..3 {
            for k in 0..3 {
                assert!((a.bb[r][k] - b.bb[r][k]).abs() <= 1e-5 * b.bb[r][k].abs().max(1.0));
            }
        }
        for j in 0..NDOF {
            assert!(
                (ba[j] - bb[j]).abs() <= 1e-5 * bb[j].abs().max(1.0),
                "bias {j}"
            );
        }
    }
    // Standing on flat ground, the feet carry the whole weight, payload included.
    let set = terrain("flat");
    let mut s = standing_still(&c, &set);
    s.disturbance = s.disturbance.with_payload(payload);
    let (mut sum, mut n) = (0.0f64, 0);
    let mut k = 0;
    run_watching(&c, &set, &s, 8000, |_, r| {
        k += 1;
        if k > 6000 {
            sum += (0..NLEGS)
                .map(|i| f64::from(r.contact.forces[foot_slot(i)].y))
                .sum::<f64>();
            n += 1;
        }
    });
    let weight = f64::from((c.total_mass + payload) * c.gravity);
    let mean = sum / f64::from(n);
    assert!(
        (mean - weight).abs() < 0.01 * weight,
        "feet carry {mean} N of {weight} N"
    );
}

#[test]
fn the_step_holds_every_foot_to_its_instances_friction() {
    // Standing (PD posture) and pushed hard: the feet slide, and through the whole step each
    // foot's tangential force stays within the instance's μ times its normal force.
    let c = consts();
    let set = terrain("flat");
    for mu in [0.1f32, 0.6] {
        let mut s = standing_still(&c, &set);
        s.disturbance = s.disturbance.with_friction(mu).with_push(
            c.dt,
            Push {
                dv: 1.0,
                start: 0.5,
                duration: 0.1,
            },
        );
        let mut at_limit = 0;
        run_watching(&c, &set, &s, 3000, |_, r| {
            for i in 0..NLEGS {
                let f = r.contact.forces[foot_slot(i)];
                assert!(
                    f.x.abs() <= mu * f.y + 1e-3,
                    "μ {mu}: f_x {} f_z {}",
                    f.x,
                    f.y
                );
                if f.y > 1.0 && f.x.abs() > 0.999 * mu * f.y {
                    at_limit += 1;
                }
            }
        });
        assert!(at_limit > 0, "μ {mu}: no foot ever slid");
    }
}

#[test]
fn bad_disturbances_are_refused_naming_the_field() {
    let m = Model::default();
    let e = check_friction("--friction", 0.0).unwrap_err();
    assert_eq!(e.field, "--friction");
    assert!(check_friction("--friction", -0.2).is_err());
    assert!(check_friction("--friction", f32::NAN).is_err());
    assert!(check_friction("--friction", 0.5).is_ok());
    let push = |start: f32| Push {
        dv: 0.5,
        start,
        duration: 0.1,
    };
    assert!(push(2.0).check("--push", 10.0).is_ok());
    let e = push(9.95).check("--push", 10.0).unwrap_err();
    assert_eq!(e.field, "--push");
    assert!(
        e.message.contains("outside the episode [0, 10] s"),
        "{}",
        e.message
    );
    assert!(push(-1.0).check("--push", 10.0).is_err());
    assert!(check_payload(&m, "--payload", 2.0).is_ok());
    // Each bound is stated once (engine::disturbance) and holds at its edge, not past it.
    use engine::disturbance::{FRICTION_RANGE, PAYLOAD_TRUNK_FRACTION, PUSH_DV_MAX};
    let heaviest = PAYLOAD_TRUNK_FRACTION[1] * m.trunk.mass;
    assert!(check_payload(&m, "--payload", heaviest).is_ok());
    let e = check_payload(&m, "--payload", 1.01 * heaviest).unwrap_err();
    assert!(
        e.message.contains("outside") && e.message.contains("trunk"),
        "{}",
        e.message
    );
    assert!(
        check_payload(&m, "--payload", 100.0).is_err(),
        "a typo, not a load"
    );
    assert!(check_friction("--friction", FRICTION_RANGE[1]).is_ok());
    let e = check_friction("--friction", 8.0).unwrap_err();
    assert!(e.message.contains("outside [0.01, 2]"), "{}", e.message);
    assert!(check_friction("--friction", 0.005).is_err());
    let dv = |dv: f32| Push {
        dv,
        start: 2.0,
        duration: 0.1,
    };
    assert!(dv(-PUSH_DV_MAX).check("--push", 10.0).is_ok());
    let e = dv(1e9).check("--push", 10.0).unwrap_err();
    assert!(e.message.contains("outside [-3, 3] m/s"), "{}", e.message);
    let e = check_payload(&m, "--payload", -m.trunk.mass).unwrap_err();
    assert_eq!(e.field, "--payload");
    assert!(e.message.contains("no mass"), "{}", e.message);
    assert!(check_payload(&m, "--payload", f32::INFINITY).is_err());
    // The loaded model goes through the model's own checks: one that already fails them is
    // refused whatever the payload, naming the check.
    let mut stiff = m.clone();
    stiff.contact.stiffness = 1.0e9;
    let e = check_payload(&stiff, "--payload", 0.5).unwrap_err();
    assert!(e.message.contains("contact.stiffness"), "{}", e.message);
}

#[test]
fn under_flag_knee_falls_a_knee_resting_on_the_ground_beyond_knee_fall_time_is_a_fall() {
    use engine::state::{FLAG_KNEE_FALLS, KNEE_CONTACT_MASK, KNEE_FALL_TIME, STATUS_FELL};
    let c = consts();
    let set = terrain("flat");
    // Passive, knees folded far back, dropped from a few centimetres: it comes to rest on its
    // knees.
    let mut q = [0.0f32; NDOF];
    q[1] = 0.2;
    for i in 0..NLEGS {
        q[hip_index(i)] = 0.6;
        q[knee_index(i)] = 1.9;
    }
    // Per step: whether a knee touched, and whether the instance has fallen.
    let run = |flags: u32| {
        let s = setup_with_state(params(ControllerKind::None, flags), q, [0.0; NDOF]);
        let mut steps = Vec::new();
        let (_, m) = run_watching(&c, &set, &s, 2000, |st, _| {
            steps.push((
                st.contacts & KNEE_CONTACT_MASK != 0,
                st.status & STATUS_FELL != 0,
            ));
        });
        (steps, m)
    };
    let (free, m) = run(0);
    let knee_steps = free.iter().filter(|(k, _)| *k).count();
    assert!(
        (m.knee_time - knee_steps as f32 * c.dt).abs() < 1e-4,
        "knee_time {} is the knee-contact steps' time",
        m.knee_time
    );
    assert!(
        m.knee_time > 2.0 * KNEE_FALL_TIME,
        "it rests on its knees: {} s",
        m.knee_time
    );
    // Without the flag the knees are no fall, at least until the flag's fall would come.
    let mut on = 0usize;
    let due = free
        .iter()
        .position(|(k, _)| {
            let before = on;
            on += usize::from(*k);
            before as f32 * c.dt > KNEE_FALL_TIME
        })
        .expect("the knee time passes KNEE_FALL_TIME");
    assert!(!free[due].1, "no flag, no fall at step {due}");
    let (flagged, _) = run(FLAG_KNEE_FALLS);
    let fell = flagged
        .iter()
        .position(|(_, f)| *f)
        .expect("a fall under the flag");
    assert!(fell.abs_diff(due) <= 2, "fell at step {fell}, due at {due}");
    assert_eq!(
        &flagged[..fell],
        &free[..fell],
        "the flag changes nothing before the fall"
    );
}
