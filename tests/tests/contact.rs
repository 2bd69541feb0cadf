//! Contact held against statics and Coulomb's law: standing weight, holding and sliding on a
//! slope, and a shank swept into an obstacle's edge.

use engine::model::{hip_index, knee_index};
use engine::state::{FLAG_FIX_BASE, NCONTACTS, foot_slot, shank_slot};
use engine::terrains::TerrainSet;
use engine::{ControllerKind, EpisodeSetup, Gains, Model, ModelConsts, NDOF, standing_state};
use quadcpg_tests::{obstacle_sweep_state, params, run_watching, setup_with_state, terrain};

fn stand_on(c: &ModelConsts, set: &TerrainSet) -> EpisodeSetup {
    EpisodeSetup::standing(
        c,
        set,
        params(ControllerKind::Stand, 0),
        Gains::default(),
        0.0,
        0.0,
    )
}

#[test]
fn standing_on_flat_ground_vertical_forces_sum_to_weight() {
    let m = Model::default();
    let c = ModelConsts::from_model(&m);
    let set = terrain("flat");
    let setup = stand_on(&c, &set);
    let mut sum_fz = 0.0f64;
    let mut n = 0;
    let mut step_no = 0;
    run_watching(&c, &set, &setup, 6000, |s, r| {
        step_no += 1;
        assert_eq!(s.status, 0, "standing robot neither falls nor diverges");
        if step_no > 4000 {
            sum_fz += r.contact.forces.iter().map(|f| f.y as f64).sum::<f64>();
            n += 1;
        }
    });
    let mean = sum_fz / n as f64;
    let weight = (m.total_mass() * m.sim.gravity) as f64;
    assert!(
        (mean - weight).abs() < 0.01 * weight,
        "Σf_z = {mean:.3} N vs m·g = {weight:.3} N"
    );
}

/// The robot standing on the 12° slope of `slope:12` at x = 1.75, trunk parallel to the slope,
/// legs perpendicular to it, at rest.
fn stand_on_slope(c: &ModelConsts, deg: f32) -> (TerrainSet, EpisodeSetup) {
    let set = terrain(&format!("slope:{deg}"));
    let theta = deg.to_radians();
    let x = 1.75;
    let surface = glam::Vec2::new(x, set.height_at(0, x));
    let normal = glam::Vec2::new(-theta.sin(), theta.cos());
    let flat = standing_state(c, 0.0, 0.0, 0.0);
    let com = surface + normal * flat.q[1];
    let mut q = flat.q;
    q[0] = com.x;
    q[1] = com.y;
    q[2] = theta;
    let mut setup = setup_with_state(params(ControllerKind::Stand, 0), q, [0.0; NDOF]);
    setup.gains.knee_stance = 0.0;
    // A firm posture hold: this test is about stiction, and 0.3 m legs lean the trunk's weight
    // further out over the slope than the default posture PD holds without sagging.
    setup.gains.stand_hip_kp = 30.0;
    setup.gains.stand_hip_kd = 0.6;
    (set, setup)
}

#[test]
fn standing_on_12_degree_slope_holds_with_friction_0_8() {
    // tan 12° = 0.21 < μ = 0.8: stiction holds every foot where it landed. (The trunk itself
    // leans a few centimetres downhill at first: the posture PD is compliant.)
    let mut m = Model::default();
    m.contact.friction = 0.8;
    let c = ModelConsts::from_model(&m);
    let (set, setup) = stand_on_slope(&c, 12.0);
    let feet = |s: &engine::State| {
        let k = engine::kinematics::kinematics(&c, &s.q, &s.qd);
        [0, 2].map(|i| k.legs[i].foot.x)
    };
    let mut at_1s = [0.0; 2];
    let mut step_no = 0;
    let (end, _) = run_watching(&c, &set, &setup, 6000, |s, _| {
        step_no += 1;
        if step_no == 2000 {
            at_1s = feet(s);
        }
    });
    assert_eq!(end.state.status, 0, "no fall");
    assert_eq!(end.state.contacts & 0xF, 0xF, "all four feet on the slope");
    for (a, b) in at_1s.iter().zip(feet(&end.state)) {
        assert!(
            (a - b).abs() < 2e-4,
            "a foot slid {:.2e} m along the slope in 2 s",
            (a - b).abs()
        );
    }
}

#[test]
fn standing_on_slope_steeper_than_atan_mu_slides_at_coulomb_rate() {
    // μ = 0.1 on 12°: atan μ = 5.7° < 12°, so the rigidly held robot slides down the slope with
    // a = g·(sin θ − μ·cos θ) ≈ 1.08 m/s².
    let mut m = Model::default();
    m.contact.friction = 0.1;
    let c = ModelConsts::from_model(&m);
    let (set, setup) = stand_on_slope(&c, 12.0);
    let theta = 12f32.to_radians();
    let expected = m.sim.gravity * (theta.sin() - 0.1 * theta.cos());
    let mut samples = Vec::new();
    let mut step_no = 0;
    run_watching(&c, &set, &setup, 2000, |s, _| {
        step_no += 1;
        if step_no == 400 || step_no == 2000 {
            // Speed along the slope, downhill positive.
            samples.push(-(s.qd[0] * theta.cos() + s.qd[1] * theta.sin()));
        }
    });
    let accel = (samples[1] - samples[0]) / (1600.0 * c.dt);
    assert!(
        samples[1] > 0.5,
        "slides downhill: {:.3} m/s after 1 s",
        samples[1]
    );
    assert!(
        (accel - expected).abs() < 0.1 * expected,
        "sliding acceleration {accel:.3} m/s² vs Coulomb {expected:.3} m/s²"
    );
}

#[test]
fn shank_swept_into_3cm_step_reads_horizontal_force_opposing_swing() {
    // Trunk held in the air, LF hip 2.5 cm before the obstacle's face at x = 1.0, feet 5 mm above
    // the floor; the leg is swung forward passively (hip rate +6 rad/s; the motor's damping stops
    // it within about 0.2 rad) into the 3 cm block.
    let m = Model::default();
    let c = ModelConsts::from_model(&m);
    let set = terrain("step:0.03");
    let (q, qd) = obstacle_sweep_state(&c);
    let setup = setup_with_state(params(ControllerKind::None, FLAG_FIX_BASE), q, qd);
    let mut min_fx = 0.0f32;
    let mut max_fx = 0.0f32;
    let mut touched_face = false;
    run_watching(&c, &set, &setup, 600, |s, r| {
        let f = r.contact.leg_force(0);
        min_fx = min_fx.min(f.x);
        max_fx = max_fx.max(f.x);
        let lf = r.contact.contacts & ((1 << foot_slot(0)) | (1 << shank_slot(0))) != 0;
        if lf {
            touched_face = true;
            let foot = engine::kinematics::kinematics(&c, &s.q, &s.qd).legs[0].foot;
            assert!(
                foot.x > 1.0 - c.foot_radius - 0.005,
                "contact only at the face (foot at {foot:?})"
            );
        }
    });
    assert!(touched_face, "the swinging leg reached the obstacle");
    assert!(
        min_fx < -5.0,
        "sensor reads the face pushing back: min f_x = {min_fx:.2} N"
    );
    assert!(
        max_fx < 1.0,
        "never a forward push: max f_x = {max_fx:.2} N"
    );
}

#[test]
fn shank_against_obstacle_edge_feels_the_corner() {
    // An 8 cm block's top edge against the middle of a straight LF leg tilted 0.15 rad back: only
    // the shank-corner contact can feel it (foot and knee are clear of the block), and it pushes
    // the shank back, away from the corner, along the normal, with k·depth.
    let m = Model::default();
    let c = ModelConsts::from_model(&m);
    let set = terrain("step:0.15");
    let phi = -0.15f32;
    let u = glam::Vec2::new(phi.sin(), -phi.cos());
    let n = glam::Vec2::new(u.y, -u.x); // normal to the shank, pointing back and up
    let corner = glam::Vec2::new(1.0, 0.15);
    let depth = 0.002;
    let axis_point = corner + n * (c.shank_radius - depth);
    let knee = axis_point - u * 0.05;
    let hip = knee - u * c.thigh_length;
    let mut q = [0.0; NDOF];
    q[0] = hip.x - c.hip_x[0];
    q[1] = hip.y;
    q[hip_index(0)] = phi;
    // Fold the other legs (RF shares LF's hip in the plane) up out of the way.
    for i in 1..4 {
        q[knee_index(i)] = 1.5;
    }
    let setup = setup_with_state(params(ControllerKind::None, FLAG_FIX_BASE), q, [0.0; NDOF]);
    let mut first = None;
    run_watching(&c, &set, &setup, 1, |_, r| first = Some(r.contact));
    let contact = first.unwrap();
    assert_eq!(
        contact.contacts,
        1 << shank_slot(0),
        "only LF's shank slot touches"
    );
    let f = contact.forces[shank_slot(0)];
    let expected = c.contact_stiffness * depth;
    assert!(
        (f.length() - expected).abs() < 0.05 * expected,
        "|f| = {} vs k·depth = {expected}",
        f.length()
    );
    assert!(
        f.normalize().dot(n) > 0.999,
        "along the normal, away from the corner: {f:?} vs {n:?}"
    );
    assert!(
        contact.leg_force(0).x < -0.9 * expected,
        "the force sensor sees it"
    );
    assert_eq!(NCONTACTS, 16);
}

#[test]
fn no_ground_beyond_the_polylines_ends() {
    use engine::contact::circle_vs_profile;
    use engine::terrains::Vertex;
    use glam::Vec2;
    let v = [Vertex::new(0.0, 0.0), Vertex::new(1.0, 0.0)];
    // 1 cm into the ground inside the polyline: a contact of that depth, pushing up.
    let inside = circle_vs_profile(&v, Vec2::new(0.5, 0.02), 0.03).expect("contact inside");
    assert!((inside.depth - 0.01).abs() < 1e-6, "{inside:?}");
    assert!((inside.normal - Vec2::Y).length() < 1e-6);
    // The same 1 cm, more than a radius past either end: nothing (the ground does not continue).
    assert!(circle_vs_profile(&v, Vec2::new(1.05, 0.02), 0.03).is_none());
    assert!(circle_vs_profile(&v, Vec2::new(-0.05, 0.02), 0.03).is_none());
}

/// The signed distance from `p` to the polyline `v` in f64, negative below it: the nearest
/// segment's distance, signed by the height of the segment that covers `p.x` (an independent
/// reference for `circle_vs_profile`).
fn signed_distance_f64(v: &[engine::terrains::Vertex], p: (f64, f64)) -> f64 {
    let mut best = f64::INFINITY;
    let mut below = None;
    for w in v.windows(2) {
        let (ax, az, bx, bz) = (w[0].x as f64, w[0].z as f64, w[1].x as f64, w[1].z as f64);
        let (ex, ez) = (bx - ax, bz - az);
        let len2 = ex * ex + ez * ez;
        if len2 == 0.0 {
            continue;
        }
        let t = (((p.0 - ax) * ex + (p.1 - az) * ez) / len2).clamp(0.0, 1.0);
        let (dx, dz) = (p.0 - ax - ex * t, p.1 - az - ez * t);
        best = best.min((dx * dx + dz * dz).sqrt());
        if ax <= p.0 && p.0 < bx {
            below = Some(p.1 < az + ez * (p.0 - ax) / ex);
        }
    }
    if below.expect("p.x inside the polyline") {
        -best
    } else {
        best
    }
}

/// Flat ground with a 3.2 cm block from x = 1.0 to 1.3 m, then the points `rest`.
fn profile(rest: &[(f32, f32)]) -> Vec<engine::terrains::Vertex> {
    let block = [
        (0.0, 0.0),
        (1.0, 0.0),
        (1.0, 0.032),
        (1.3, 0.032),
        (1.3, 0.0),
    ];
    block
        .iter()
        .chain(rest)
        .map(|&(x, z)| engine::terrains::Vertex::new(x, z))
        .collect()
}

#[test]
fn a_foot_high_above_a_blocks_top_corner_is_not_inside_the_block() {
    use engine::contact::circle_vs_profile;
    use glam::Vec2;
    // A 3.2 cm block with its left face at x = 1.0. Just right of the face, the nearest points on
    // the face (its top end) and on the top tie in f32.
    let v = profile(&[(2.0, 0.0)]);
    for dx in [-4e-6f32, 0.0, 4e-6, 1e-4] {
        let center = Vec2::new(1.0 + dx, 0.032 + 0.15);
        assert!(
            circle_vs_profile(&v, center, 0.02).is_none(),
            "15 cm above the corner (dx = {dx}): {:?}",
            circle_vs_profile(&v, center, 0.02)
        );
    }
    // 1 cm into the top, just right of the face: 1 cm deep, pushed up.
    let pen = circle_vs_profile(&v, Vec2::new(1.0 + 4e-6, 0.032 + 0.01), 0.02).expect("on top");
    assert!((pen.depth - 0.01).abs() < 1e-5, "{pen:?}");
    assert!(pen.normal.y > 0.999, "{pen:?}");
}

#[test]
fn circle_vs_profile_depth_is_radius_minus_the_f64_signed_distance_near_corners() {
    use engine::contact::circle_vs_profile;
    use glam::Vec2;
    use quadcpg_tests::TestRng;
    // A block, a ramp up and down, and a step down: convex and concave corners of every kind.
    let v = profile(&[
        (1.6, 0.05),
        (1.9, 0.0),
        (2.2, 0.0),
        (2.2, -0.03),
        (3.0, -0.03),
    ]);
    let corners = [1.0f32, 1.3, 1.6, 1.9, 2.2];
    let radius = 0.02f32;
    let mut rng = TestRng::new(26);
    let (mut hits, mut inside) = (0, 0);
    for i in 0..20_000 {
        let cx = corners[i % corners.len()];
        // Mostly within a few µm of a corner's x, where the f32 ties happen.
        let spread = if i % 2 == 0 { 1e-5 } else { 0.05 };
        let p = Vec2::new(cx + rng.uniform(-spread, spread), rng.uniform(-0.08, 0.25));
        let sd = signed_distance_f64(&v, (p.x as f64, p.y as f64));
        let expected = radius as f64 - sd;
        // The walk sees the segments within a radius of the centre's x, so the depth is exact
        // while the centre is within a radius of the ground; deeper, it is deeper than a radius.
        match circle_vs_profile(&v, p, radius) {
            Some(pen) if sd >= -radius as f64 => {
                hits += 1;
                inside += (sd < 0.0) as usize;
                assert!(
                    (pen.depth as f64 - expected).abs() < 2e-5,
                    "at {p:?}: depth {} vs {expected}",
                    pen.depth
                );
            }
            Some(pen) => assert!(pen.depth > radius, "at {p:?}: depth {} below", pen.depth),
            None => assert!(expected < 2e-5, "at {p:?}: no contact vs depth {expected}"),
        }
    }
    assert!(hits > 2000 && inside > 500, "{hits} hits, {inside} inside");
}

#[test]
fn the_contact_stage_writes_every_force_and_bit_whatever_its_output_held_before() {
    // The lane step gives the contact stage last step's forces as its output (no clear): the
    // slots that touch and those that do not must all be written.
    use engine::contact::{
        ContactForces, ContactHints, TerrainLanes, contact_forces, contact_forces_into,
    };
    let c = ModelConsts::from_model(&Model::default());
    let set = terrain("step:0.03");
    let view = engine::TerrainView::of(&set, 0);
    let s = standing_state(&c, 0.0, 0.0, 0.0);
    let mut q = s.q;
    q[1] -= 0.002; // every foot 2 mm into the ground; the knees, shanks and trunk clear of it
    let kin = engine::kinematics::kinematics(&c, &q, &[0.1; NDOF]);
    let run = |out: &mut ContactForces| {
        let (mut slip, mut tau) = ([0.01f32; NCONTACTS], [0.0f32; NDOF]);
        let hints = None::<&mut ContactHints<f32>>;
        contact_forces_into(
            &c,
            c.friction,
            &TerrainLanes::one(&view),
            &kin,
            &mut slip,
            &mut tau,
            hints,
            out,
        );
        (slip, tau)
    };
    let mut garbage = ContactForces {
        forces: [glam::Vec2::new(f32::NAN, 1e9); NCONTACTS],
        contacts: !0,
    };
    let (slip, tau) = run(&mut garbage);
    let mut fresh = ContactForces::default();
    assert_eq!(run(&mut fresh), (slip, tau));
    let (mut slip2, mut tau2) = ([0.01f32; NCONTACTS], [0.0f32; NDOF]);
    let by_value = contact_forces(
        &c,
        c.friction,
        &TerrainLanes::one(&view),
        &kin,
        &mut slip2,
        &mut tau2,
        None::<&mut ContactHints<f32>>,
    );
    let bits = |o: &ContactForces| {
        let mut b: Vec<u32> = o
            .forces
            .iter()
            .flat_map(|f| [f.x.to_bits(), f.y.to_bits()])
            .collect();
        b.push(o.contacts);
        b
    };
    assert_eq!(bits(&garbage), bits(&by_value));
    assert_eq!(bits(&fresh), bits(&by_value));
    let feet: u32 = (0..4).map(|i| 1 << foot_slot(i)).sum();
    assert_eq!(by_value.contacts, feet, "the feet touch, nothing else");
    assert!(
        garbage
            .forces
            .iter()
            .filter(|f| **f == glam::Vec2::ZERO)
            .count()
            >= NCONTACTS - 4
    );
}
