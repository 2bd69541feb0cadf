//! The passive ankle (`[ankle]`, `engine::model::Ankle`): its couple held against the formula
//! written from the joint angles (not from the contact code's geometry), its bound by the sole's
//! centre of pressure, its absence on a step's face, and what it does for the paper's terrains.

use engine::contact::{ContactHints, TerrainLanes, contact_forces};
use engine::controller::REFLEX_ALL;
use engine::episode::standing_setups;
use engine::kinematics::kinematics;
use engine::model::{hip_index, knee_index};
use engine::starts::instance_starts;
use engine::state::{FLAG_STOP_WHEN_DECIDED, NCONTACTS, foot_slot};
use engine::terrains::TerrainSet;
use engine::{
    Backend, ControllerKind, CpuBackend, Episode, Gains, InstanceParams, Model, ModelConsts, NDOF,
    TerrainView,
};
use optimizer::objective::wilson95;
use quadcpg_tests::terrain;

/// The model with the ankle taken out (heel = toe = 0: the round foot alone).
fn round_foot(m: &Model) -> Model {
    let mut m = m.clone();
    m.ankle.heel = 0.0;
    m.ankle.toe = 0.0;
    m
}

/// A robot with only its LF foot on the ground: trunk at `x` with pitch `pitch`, LF hip and knee
/// as given, the other legs folded up; the trunk placed so that the LF foot's centre is
/// `foot_radius − depth` above the ground at its x (so it presses `depth` into it).
fn one_foot_down(
    c: &ModelConsts,
    set: &TerrainSet,
    x: f32,
    pitch: f32,
    hip: f32,
    knee: f32,
    depth: f32,
) -> [f32; NDOF] {
    let mut q = [0.0f32; NDOF];
    q[0] = x;
    q[2] = pitch;
    for i in 1..4 {
        q[hip_index(i)] = -0.9;
        q[knee_index(i)] = 1.9;
    }
    q[hip_index(0)] = hip;
    q[knee_index(0)] = knee;
    let foot = kinematics(c, &q, &[0.0; NDOF]).legs[0].foot;
    let ground = set.height_at(0, foot.x);
    q[1] = ground + c.foot_radius - depth - foot.y;
    q
}

/// What the contact stage adds to the generalised forces, and the LF foot's normal force.
fn contact_tau(
    m: &Model,
    set: &TerrainSet,
    q: &[f32; NDOF],
    qd: &[f32; NDOF],
) -> ([f32; NDOF], f32, u32) {
    let c = ModelConsts::from_model(m);
    let kin = kinematics(&c, q, qd);
    let view = TerrainView::of(set, 0);
    let mut slip = [0.0f32; NCONTACTS];
    let mut tau = [0.0f32; NDOF];
    let out = contact_forces(
        &c,
        c.friction,
        &TerrainLanes::one(&view),
        &kin,
        &mut slip,
        &mut tau,
        None::<&mut ContactHints<f32>>,
    );
    (tau, out.forces[foot_slot(0)].y, out.contacts)
}

/// The ankle's couple on the LF shank, read off the difference the ankle makes to the contact
/// stage's generalised forces; checks that it enters as a pure couple on the shank (pitch, hip,
/// −knee) and nowhere else.
fn couple_on_shank(m: &Model, set: &TerrainSet, q: &[f32; NDOF], qd: &[f32; NDOF]) -> (f32, f32) {
    let (with, f_n, contacts) = contact_tau(m, set, q, qd);
    let (without, _, _) = contact_tau(&round_foot(m), set, q, qd);
    assert_eq!(contacts, 1 << foot_slot(0), "only the LF foot touches");
    let d: Vec<f32> = with.iter().zip(without).map(|(a, b)| a - b).collect();
    let t = d[2];
    assert!((d[hip_index(0)] - t).abs() < 1e-6, "{d:?}");
    assert!((d[knee_index(0)] + t).abs() < 1e-6, "{d:?}");
    for (j, v) in d.iter().enumerate() {
        if ![2, hip_index(0), knee_index(0)].contains(&j) {
            assert_eq!(*v, 0.0, "coordinate {j} gets no part of the couple: {d:?}");
        }
    }
    (t, f_n)
}

#[test]
fn the_ankle_couple_on_flat_ground_is_its_spring_and_damper() {
    // On flat ground the shank's angle from the ground's normal is its absolute angle from the
    // vertical, pitch + hip − knee, and its rate is pitch rate + hip rate − knee rate: the couple
    // is −k·sin(φ) − c·φ̇ while the sole's centre of pressure stays on the foot.
    let m = Model::default();
    let set = terrain("flat");
    let c = ModelConsts::from_model(&m);
    let (pitch, hip, knee) = (0.05f32, 0.35f32, 0.2f32);
    let q = one_foot_down(&c, &set, 1.0, pitch, hip, knee, 0.004);
    let mut qd = [0.0f32; NDOF];
    qd[2] = 0.3;
    qd[hip_index(0)] = 1.2;
    qd[knee_index(0)] = -0.5;
    let phi = pitch + hip - knee;
    let rate = 0.3 + 1.2 + 0.5;
    let expected = -m.ankle.stiffness * phi.sin() - m.ankle.damping * rate;
    let (t, f_n) = couple_on_shank(&m, &set, &q, &qd);
    assert!(f_n > 10.0, "the foot is loaded: {f_n} N");
    assert!(
        expected.abs() < m.ankle.heel * f_n,
        "inside the sole: {expected} vs {f_n} N"
    );
    assert!(
        (t - expected).abs() < 1e-5,
        "couple {t} N·m, expected {expected}"
    );
    // A shank leaning the other way gets the opposite spring couple.
    let q = one_foot_down(&c, &set, 1.0, pitch, -hip, knee, 0.002);
    let (t, _) = couple_on_shank(&m, &set, &q, &[0.0; NDOF]);
    let phi = pitch - hip - knee;
    assert!(phi < 0.0);
    let expected = -m.ankle.stiffness * phi.sin();
    assert!(
        expected > 0.0 && (t - expected).abs() < 1e-5,
        "{t} vs {expected}"
    );
}

#[test]
fn the_ankle_couple_is_bounded_by_the_soles_centre_of_pressure() {
    // A lightly loaded foot (0.2 mm deep: a few newtons) cannot return the spring's couple: the
    // foot rolls on its heel (the shank leans back, foot ahead) or its toe, and the couple is
    // heel·f_n or toe·f_n.
    let m = Model::default();
    let set = terrain("flat");
    let c = ModelConsts::from_model(&m);
    let q = one_foot_down(&c, &set, 1.0, 0.0, 0.6, 0.0, 0.0002);
    let (t, f_n) = couple_on_shank(&m, &set, &q, &[0.0; NDOF]);
    assert!(m.ankle.stiffness * 0.6f32.sin() > m.ankle.heel * f_n);
    assert!(
        (t + m.ankle.heel * f_n).abs() < 1e-5,
        "{t} vs −heel·f_n = {}",
        -m.ankle.heel * f_n
    );
    let q = one_foot_down(&c, &set, 1.0, 0.0, -0.6, 0.0, 0.0002);
    let (t, f_n) = couple_on_shank(&m, &set, &q, &[0.0; NDOF]);
    assert!(
        (t - m.ankle.toe * f_n).abs() < 1e-5,
        "{t} vs toe·f_n = {}",
        m.ankle.toe * f_n
    );
}

#[test]
fn on_a_slope_the_ankle_rests_with_the_shank_perpendicular_to_the_ground() {
    // slope:12 rises at 12° from x = 1.5 m: a shank at 12° from the vertical (foot forward) stands
    // perpendicular to it and gets no spring couple; on flat ground the same shank gets
    // −k·sin 12°.
    let m = Model::default();
    let c = ModelConsts::from_model(&m);
    let theta = 12f32.to_radians();
    let slope = terrain("slope:12");
    let q = one_foot_down(&c, &slope, 2.0, 0.0, theta, 0.0, 0.002);
    let (t, _) = couple_on_shank(&m, &slope, &q, &[0.0; NDOF]);
    assert!(t.abs() < 1e-4, "perpendicular to the slope: {t} N·m");
    let flat = terrain("flat");
    let q = one_foot_down(&c, &flat, 2.0, 0.0, theta, 0.0, 0.002);
    let (t, _) = couple_on_shank(&m, &flat, &q, &[0.0; NDOF]);
    assert!((t + m.ankle.stiffness * theta.sin()).abs() < 1e-5, "{t}");
}

#[test]
fn a_foot_against_a_steps_face_gets_no_ankle_couple() {
    // The 3 cm step's face is at x = 1.0 m: a foot pushed 2 mm into it at mid-height meets a
    // horizontal normal, where no sole lies flat.
    let m = Model::default();
    let c = ModelConsts::from_model(&m);
    let set = terrain("step:0.03");
    let mut q = one_foot_down(&c, &set, 0.5, 0.0, 0.3, 0.1, 0.0);
    let foot = kinematics(&c, &q, &[0.0; NDOF]).legs[0].foot;
    q[0] += 1.0 - (foot.x + c.foot_radius - 0.002);
    q[1] += 0.015 - foot.y;
    let (with, _, contacts) = contact_tau(&m, &set, &q, &[0.0; NDOF]);
    let (without, _, _) = contact_tau(&round_foot(&m), &set, &q, &[0.0; NDOF]);
    assert_eq!(contacts, 1 << foot_slot(0), "the LF foot touches the face");
    assert_eq!(with, without, "no couple on a face");
    assert!(with[0] < -1.0, "the face pushes back: {with:?}");
}

/// Successes of `starts` starts (seed 101) with all reflexes on `spec`, 20 s each, and their
/// Wilson 95% interval.
fn successes(m: &Model, spec: &str, starts: usize) -> (usize, [f64; 2]) {
    let c = ModelConsts::from_model(m);
    let set = terrain(spec);
    let params = InstanceParams {
        terrain: 0,
        controller: ControllerKind::Cpg as u32,
        flags: FLAG_STOP_WHEN_DECIDED,
        reflexes: REFLEX_ALL,
    };
    let setups = standing_setups(
        &c,
        &set,
        params,
        Gains::default(),
        &instance_starts(101, starts),
        |_| 0,
    );
    let steps = (20.0 / c.dt).round() as u32;
    let results = CpuBackend::new().run(&c, &set, &setups, steps).unwrap();
    let episodes: Vec<Episode> = results.iter().map(|r| r.episode(&c)).collect();
    let k = episodes.iter().filter(|e| e.success).count();
    (k, wilson95(k as u64, starts as u64))
}

#[test]
fn the_passive_ankle_carries_table_1_over_the_step_the_course_and_up_12_degrees() {
    // Table 1 unchanged, all reflexes, 256 starts: with the ankle the 3 cm step and the Fig. 12
    // course hold well above the 90% / 80% (their Wilson intervals' lower ends), and on
    // +12° the ankle holds where the round foot slips back (disjoint intervals; 256 starts of
    // seeds 101 and 202 in docs/src/results/ablation.md).
    let m = Model::default();
    let (step, step_ci) = successes(&m, "step:0.03", 256);
    let (course, course_ci) = successes(&m, "course", 256);
    assert!(
        step_ci[0] >= 0.93,
        "3 cm step with the ankle: {step}/256 {step_ci:?}"
    );
    assert!(
        course_ci[0] >= 0.9,
        "course with the ankle: {course}/256 {course_ci:?}"
    );
    let (up, up_ci) = successes(&m, "slope:12", 256);
    let (up_round, up_round_ci) = successes(&round_foot(&m), "slope:12", 256);
    assert!(
        up_ci[0] > up_round_ci[1],
        "the ankle is what holds +12°: {up}/256 {up_ci:?} vs the round foot's {up_round}/256 \
         {up_round_ci:?}"
    );
}
