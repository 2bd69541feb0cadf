//! Rigid-body dynamics held against analytic mechanics: pendulum periods, free fall, energy and
//! momentum conservation, and the mass matrix against the bodies' kinetic energy.

use engine::diagnostics::{mechanical_energy, momentum};
use engine::dynamics::{dense_mass_matrix, mass_matrix_and_bias};
use engine::kinematics::kinematics;
use engine::model::{hip_index, knee_index};
use engine::state::FLAG_FIX_BASE;
use engine::{ControllerKind, Model, ModelConsts, NDOF};
use quadcpg_tests::{TestRng, params, run_watching, setup_with_state, terrain, undamped_model};

/// Period of the hip angle from its upward zero crossings (linear interpolation), s.
fn period_from_zero_crossings(samples: &[f32], dt: f32) -> f32 {
    let mut crossings = Vec::new();
    for i in 1..samples.len() {
        let (a, b) = (samples[i - 1], samples[i]);
        if a < 0.0 && b >= 0.0 {
            crossings.push((i as f32 - 1.0 + a / (a - b)) * dt);
        }
    }
    assert!(
        crossings.len() >= 3,
        "too few oscillations: {}",
        crossings.len()
    );
    (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f32
}

/// The leg hanging from a fixed hip, derived here from first principles (thigh a uniform rod,
/// shank a uniform rod with a point foot): mass and stiffness matrices of the small-swing
/// Lagrangian in (hip, knee), with the motors' reflected inertia.
fn leg_small_swing_matrices(m: &Model) -> ([[f64; 2]; 2], [[f64; 2]; 2]) {
    let g = m.sim.gravity as f64;
    let (l1, m1) = (m.leg.thigh_length as f64, m.leg.thigh_mass as f64);
    let (l2, m2, mf) = (
        m.leg.shank_length as f64,
        m.leg.shank_mass as f64,
        m.leg.foot_mass as f64,
    );
    // In absolute angles φ1 = hip, φ2 = hip − knee (both from the downward vertical).
    let i1_hip = m1 * l1 * l1 / 3.0;
    let ms = m2 + mf;
    let first_moment_2 = m2 * l2 / 2.0 + mf * l2; // Σ m·d about the knee
    let i2_knee = m2 * l2 * l2 / 3.0 + mf * l2 * l2;
    let m_phi = [
        [i1_hip + ms * l1 * l1, l1 * first_moment_2],
        [l1 * first_moment_2, i2_knee],
    ];
    let k_phi = [
        [g * (m1 * l1 / 2.0 + ms * l1), 0.0],
        [0.0, g * first_moment_2],
    ];
    // (φ1, φ2) = A·(hip, knee), A = [[1, 0], [1, −1]]: M = AᵀM_φA + armature, K = AᵀK_φA.
    let a = [[1.0, 0.0], [1.0, -1.0]];
    let congruence = |x: [[f64; 2]; 2]| {
        let mut out = [[0.0; 2]; 2];
        for r in 0..2 {
            for c in 0..2 {
                for i in 0..2 {
                    for j in 0..2 {
                        out[r][c] += a[i][r] * x[i][j] * a[j][c];
                    }
                }
            }
        }
        out
    };
    let mut mm = congruence(m_phi);
    mm[0][0] += (m.hip_motor.gear_ratio as f64).powi(2) * m.hip_motor.rotor_inertia as f64;
    mm[1][1] += (m.knee_motor.gear_ratio as f64).powi(2) * m.knee_motor.rotor_inertia as f64;
    (mm, congruence(k_phi))
}

fn hanging_leg_setup(m: &Model, hip: f32, knee: f32) -> (ModelConsts, engine::EpisodeSetup) {
    let c = ModelConsts::from_model(m);
    let mut q = [0.0; NDOF];
    q[1] = 1.0; // base fixed 1 m up: the legs never reach the ground
    q[hip_index(0)] = hip;
    q[knee_index(0)] = knee;
    (
        c,
        setup_with_state(params(ControllerKind::None, FLAG_FIX_BASE), q, [0.0; NDOF]),
    )
}

#[test]
fn two_link_leg_pendulum_period_matches_linearised_normal_modes() {
    let mut m = undamped_model();
    m.knee_limits.min = -1.0;
    let (mm, kk) = leg_small_swing_matrices(&m);
    // det(K − ω²M) = 0: a·λ² + b·λ + c = 0 in λ = ω².
    let a = mm[0][0] * mm[1][1] - mm[0][1] * mm[1][0];
    let b = -(kk[0][0] * mm[1][1] + kk[1][1] * mm[0][0] - 2.0 * kk[0][1] * mm[0][1]);
    let cc = kk[0][0] * kk[1][1] - kk[0][1] * kk[1][0];
    let disc = (b * b - 4.0 * a * cc).sqrt();
    for lambda in [(-b - disc) / (2.0 * a), (-b + disc) / (2.0 * a)] {
        // The mode shape: (K − λM)·v = 0, scaled to a 0.02 rad swing of the larger joint.
        let v = [
            -(kk[0][1] - lambda * mm[0][1]),
            kk[0][0] - lambda * mm[0][0],
        ];
        let scale = 0.02 / v[0].abs().max(v[1].abs());
        let (c, setup) = hanging_leg_setup(&m, (v[0] * scale) as f32, (v[1] * scale) as f32);
        let expected = 2.0 * std::f64::consts::PI / lambda.sqrt();
        let steps = (6.0 * expected / c.dt as f64) as usize;
        let mut hip = Vec::new();
        run_watching(&c, &terrain("flat"), &setup, steps, |s, _| {
            hip.push(s.q[hip_index(0)])
        });
        let period = period_from_zero_crossings(&hip, c.dt) as f64;
        let err = (period - expected).abs() / expected;
        assert!(
            err < 0.01,
            "mode period {period:.5} s vs analytic {expected:.5} s ({:.3}%)",
            err * 100.0
        );
    }
}

#[test]
fn rigid_leg_pendulum_period_matches_compound_pendulum_formula() {
    // The knee locked by a stiff knee PD (the `stand` controller with the hip left free), the hip
    // passive: a compound pendulum, T = 2π·sqrt((I_hip + armature)/(m·g·d)).
    let m = undamped_model();
    let (c, mut setup) = hanging_leg_setup(&m, 0.02, 0.0);
    setup.params.controller = ControllerKind::Stand as u32;
    setup.gains.stand_hip_kp = 0.0;
    setup.gains.stand_hip_kd = 0.0;
    setup.gains.knee_stance = 0.0;
    setup.gains.knee_kp = 2000.0;
    setup.gains.knee_kd = 0.0;
    let (l1, m1) = (m.leg.thigh_length as f64, m.leg.thigh_mass as f64);
    let (l2, m2, mf) = (
        m.leg.shank_length as f64,
        m.leg.shank_mass as f64,
        m.leg.foot_mass as f64,
    );
    let i_hip = m1 * l1 * l1 / 3.0
        + m2 * l2 * l2 / 12.0
        + m2 * (l1 + l2 / 2.0).powi(2)
        + mf * (l1 + l2).powi(2)
        + (m.hip_motor.gear_ratio as f64).powi(2) * m.hip_motor.rotor_inertia as f64;
    let mgd = m.sim.gravity as f64 * (m1 * l1 / 2.0 + m2 * (l1 + l2 / 2.0) + mf * (l1 + l2));
    let expected = 2.0 * std::f64::consts::PI * (i_hip / mgd).sqrt();
    let mut hip = Vec::new();
    run_watching(
        &c,
        &terrain("flat"),
        &setup,
        (6.0 * expected / c.dt as f64) as usize,
        |s, _| hip.push(s.q[hip_index(0)]),
    );
    let period = period_from_zero_crossings(&hip, c.dt) as f64;
    let err = (period - expected).abs() / expected;
    assert!(
        err < 0.01,
        "period {period:.5} s vs compound pendulum {expected:.5} s"
    );
    // The model's own T_sw (`model --json`) is the same formula.
    let reported = m.leg_natural_period() as f64;
    assert!(
        (reported - expected).abs() / expected < 1e-4,
        "leg_natural_period {reported} vs {expected}"
    );
}

#[test]
fn free_fall_trunk_accelerates_at_g_until_first_contact() {
    let m = Model::default();
    let c = ModelConsts::from_model(&m);
    let mut rng = TestRng::new(7);
    let mut q = [0.0; NDOF];
    q[1] = 0.6;
    q[2] = rng.uniform(-0.3, 0.3);
    for i in 0..4 {
        q[hip_index(i)] = rng.uniform(-0.6, 0.6);
        q[knee_index(i)] = rng.uniform(0.0, 1.0);
    }
    let setup = setup_with_state(params(ControllerKind::None, 0), q, [0.0; NDOF]);
    let mut prev = setup.state.qd;
    let mut free_steps = 0;
    let mut touched = false;
    run_watching(&c, &terrain("flat"), &setup, 1200, |s, r| {
        if r.contact.contacts != 0 {
            touched = true;
        }
        if !touched {
            let ax = (s.qd[0] - prev[0]) / c.dt;
            let az = (s.qd[1] - prev[1]) / c.dt;
            let apitch = (s.qd[2] - prev[2]) / c.dt;
            assert!(
                (az + m.sim.gravity).abs() < 2e-3 * m.sim.gravity,
                "z accel {az}"
            );
            assert!(
                ax.abs() < 2e-3 && apitch.abs() < 2e-3,
                "x accel {ax}, pitch accel {apitch}"
            );
            for i in 0..4 {
                assert!(
                    s.qd[hip_index(i)].abs() < 1e-5,
                    "joints stay at rest in free fall"
                );
            }
            free_steps += 1;
        }
        prev = s.qd;
    });
    assert!(touched, "the robot reaches the ground within 0.6 s");
    // Dropped from 0.6 m with the lowest point ≈ 0.4 m up: ≈ 0.28 s of free fall.
    assert!(free_steps > 400, "free fall lasted {free_steps} steps");
}

fn random_flight_state(seed: u64) -> ([f32; NDOF], [f32; NDOF]) {
    let mut rng = TestRng::new(seed);
    let mut q = [0.0; NDOF];
    let mut qd = [0.0; NDOF];
    q[1] = 10.0; // far above the ground for the whole test (f32 resolves 1 µm there)
    q[2] = rng.uniform(-0.5, 0.5);
    qd[0] = rng.uniform(-1.0, 1.0);
    qd[1] = rng.uniform(-1.0, 1.0);
    qd[2] = rng.uniform(-2.0, 2.0);
    for i in 0..4 {
        q[hip_index(i)] = rng.uniform(-0.8, 0.8);
        q[knee_index(i)] = rng.uniform(0.2, 1.2);
        qd[hip_index(i)] = rng.uniform(-3.0, 3.0);
        qd[knee_index(i)] = rng.uniform(-3.0, 3.0);
    }
    (q, qd)
}

/// Largest |E(t) − E(0)| over 2 s of undamped flight at time step `dt`, and E(0)'s kinetic part.
fn energy_error(seed: u64, dt: f32) -> (f64, f64) {
    let mut m = undamped_model();
    m.knee_limits.min = -10.0;
    m.knee_limits.max = 10.0;
    m.hip_limits.min = -10.0;
    m.hip_limits.max = 10.0;
    m.sim.dt = dt;
    // Weak gravity: over 2 s of free fall at 9.81 m/s² the robot would reach the ground.
    m.sim.gravity = 0.1;
    let c = ModelConsts::from_model(&m);
    let (q, qd) = random_flight_state(seed);
    let setup = setup_with_state(params(ControllerKind::None, 0), q, qd);
    let (k0, p0) = mechanical_energy(&c, &setup.state.q, &setup.state.qd);
    let mut worst = 0.0f64;
    run_watching(&c, &terrain("flat"), &setup, (2.0 / dt) as usize, |s, _| {
        let (k, p) = mechanical_energy(&c, &s.q, &s.qd);
        worst = worst.max(((k + p) - (k0 + p0)).abs());
    });
    (worst, k0)
}

#[test]
fn energy_drift_without_damping_stays_within_bound() {
    // Semi-implicit Euler keeps a shadow energy close to the true one, so the error stays bounded
    // instead of drifting. Measured: 3e-5 to 1.3e-4 of the kinetic energy over 2 s, near the level
    // of f32 rounding (it barely changes when dt is halved). Bound: 5e-4 of the initial kinetic
    // energy, at 0.5 ms and at 0.25 ms; a wrong mass matrix or bias term breaks it by orders.
    for seed in [1, 2, 3] {
        for dt in [5e-4, 2.5e-4] {
            let (e, k0) = energy_error(seed, dt);
            assert!(
                e < 5e-4 * k0,
                "seed {seed}, dt {dt}: energy error {e:.3e} J vs kinetic {k0:.3} J"
            );
        }
    }
}

/// Largest changes of p_x and of the angular momentum about the COM over 1 s of flight with the
/// `stand` PD driving the joints, at time step `dt`; and the largest joint torque seen.
fn momentum_errors(seed: u64, dt: f32) -> (f32, f32, f32, f32) {
    let mut m = Model::default();
    m.sim.dt = dt;
    let c = ModelConsts::from_model(&m);
    let (q, qd) = random_flight_state(seed);
    let setup = setup_with_state(params(ControllerKind::Stand, 0), q, qd);
    let (p0, l0) = momentum(&c, &setup.state.q, &setup.state.qd);
    let mut max_torque = 0.0f32;
    let mut worst_p = 0.0f32;
    let mut worst_l = 0.0f32;
    run_watching(&c, &terrain("flat"), &setup, (1.0 / dt) as usize, |s, r| {
        let (p, l) = momentum(&c, &s.q, &s.qd);
        worst_p = worst_p.max((p.x - p0.x).abs());
        worst_l = worst_l.max((l - l0).abs());
        for t in r.torque {
            max_torque = max_torque.max(t[0].abs()).max(t[1].abs());
        }
    });
    (worst_p, worst_l, l0, max_torque)
}

#[test]
fn joint_torques_in_flight_conserve_horizontal_and_angular_momentum() {
    // The `stand` PD drives every joint from a random posture: internal torques only. Gravity acts
    // through the centre of mass, so p_x and the angular momentum about the COM are constant.
    // In reduced coordinates the semi-implicit step conserves them only up to its O(dt)
    // truncation error. Measured at 0.5 ms with the joints driven at the 2 N·m torque limit:
    // |Δp_x| ≤ 2.3e-3 kg·m/s (of ≈5 kg·m/s for 1 m/s) and |ΔL| ≤ 2.7e-4 kg·m²/s over 1 s, both
    // halving exactly with dt. Bounds: 5e-3 and 5e-4 at 0.5 ms, and first-order convergence.
    for seed in [4, 5] {
        let (p1, l1, _, tmax) = momentum_errors(seed, 5e-4);
        let (p2, l2, _, _) = momentum_errors(seed, 2.5e-4);
        assert!(tmax > 0.5, "the joints were driven ({tmax} N·m)");
        assert!(p1 < 5e-3, "seed {seed}: p_x changed by {p1:.2e}");
        assert!(l1 < 5e-4, "seed {seed}: L_com changed by {l1:.2e}");
        assert!(
            p2 < 0.6 * p1 && l2 < 0.6 * l1,
            "seed {seed}: errors are not O(dt): {p1:.2e}→{p2:.2e}, {l1:.2e}→{l2:.2e}"
        );
    }
}

#[test]
fn mass_matrix_kinetic_energy_equals_sum_over_bodies() {
    // ½·q̇ᵀMq̇ from the composite mass matrix against Σ ½mv² + ½Iω² + rotors from the bodies.
    let c = ModelConsts::from_model(&Model::default());
    for seed in 10..20 {
        let (q, qd) = random_flight_state(seed);
        let kin = kinematics(&c, &q, &qd);
        let (mm, _) = mass_matrix_and_bias(&c, 0.0, &kin);
        let dense = dense_mass_matrix(&mm);
        let mut quad = 0.0f64;
        for r in 0..NDOF {
            for s in 0..NDOF {
                assert!((dense[r][s] - dense[s][r]).abs() < 1e-6, "M symmetric");
                quad += 0.5 * qd[r] as f64 * dense[r][s] as f64 * qd[s] as f64;
            }
        }
        let (kinetic, _) = mechanical_energy(&c, &q, &qd);
        assert!(
            (quad - kinetic).abs() < 1e-5 * kinetic.max(1.0),
            "seed {seed}: {quad} vs {kinetic}"
        );
    }
}

#[test]
fn end_stop_pushes_back_inside_its_range_and_never_pulls() {
    use engine::actuator::end_stop;
    let range = [-1.0, 1.0];
    assert_eq!(
        end_stop(0.3, 5.0, range, 50.0, 0.5),
        0.0,
        "inside: no torque"
    );
    // 0.1 rad past the upper stop, still moving out: spring and damper both push back.
    assert!((end_stop(1.1, 2.0, range, 50.0, 0.5) - (-5.0 - 1.0)).abs() < 1e-5);
    assert!((end_stop(-1.1, -2.0, range, 50.0, 0.5) - (5.0 + 1.0)).abs() < 1e-5);
    // Past the stop but returning fast: the damper would pull it out again, so nothing acts.
    assert_eq!(end_stop(1.01, -10.0, range, 50.0, 0.5), 0.0);
}

#[test]
fn a_hip_swung_hard_forward_is_caught_by_its_end_stop() {
    let m = undamped_model();
    let c = ModelConsts::from_model(&m);
    let mut q = [0.0f32; NDOF];
    let mut qd = [0.0f32; NDOF];
    q[1] = 1.0;
    qd[hip_index(0)] = 12.0;
    let setup = setup_with_state(params(ControllerKind::None, FLAG_FIX_BASE), q, qd);
    let mut peak = f32::NEG_INFINITY;
    run_watching(&c, &terrain("flat"), &setup, 1000, |s, _| {
        peak = peak.max(s.q[hip_index(0)]);
    });
    // From 12 rad/s the undamped leg swings to 2.78 rad without a stop (measured); the
    // 50 N·m/rad stop holds it to about 0.11 rad past its range (measured 1.081 at a 0.97 rad
    // range).
    assert!(peak > c.hip_max, "the swing reaches the stop: {peak}");
    assert!(peak < c.hip_max + 0.15, "the stop catches it: {peak}");
    let mut free = m.clone();
    free.hip_limits.max = 10.0;
    let cf = ModelConsts::from_model(&free);
    let mut free_peak = f32::NEG_INFINITY;
    run_watching(&cf, &terrain("flat"), &setup, 1000, |s, _| {
        free_peak = free_peak.max(s.q[hip_index(0)]);
    });
    assert!(
        free_peak > c.hip_max + 0.3,
        "without it the leg swings on: {free_peak}"
    );
}
