//! Per-stage parity: each WGSL stage function against the Rust stage of the same name, on random
//! states on random terrains (`common::random_setup`), so that a failing test names the stage,
//! not only "q̇ differs" after a whole step.
//!
//! A test-only entry point (`PROBE` below, appended to the step shader) runs the stages of one
//! step in the step's order: kinematics, contact_forces, push, schedule_gains, controller,
//! senses, actuators, passive, mass_matrix_and_bias, solve_accelerations, integrate. It writes each stage's outputs into
//! its own slots of a probe buffer, and each stage's inputs are the previous stages' outputs on
//! the device. The Rust side runs the same sequence with the engine's stages. A stage is compared
//! once every stage before it agrees, so the first one outside the tolerance is the one named.
//! Tolerance, per value: |gpu − cpu| ≤ RTOL·max(|cpu| of the stage's values, 1) + ATOL (the GPU's
//! sin, cos and exp are not the CPU's polynomial, and stiff contact springs scale their ULPs).

#![allow(clippy::needless_range_loop)]

mod common;

use common::{Draw, gpu_or_skip, model_consts, random_setup, terrain_set};
use engine::TerrainView;
use engine::actuator::{actuators, passive};
use engine::contact::{TerrainLanes, contact_forces};
use engine::controller::controller;
use engine::dynamics::{mass_matrix_and_bias, solve_accelerations};
use engine::kinematics::kinematics;
use engine::model::{NDOF, NLEGS, hip_index, knee_index};
use engine::schedule::schedule_gains;
use engine::senses::senses;
use engine::state::NCONTACTS;
use engine::step::{friction, integrate, push};

const RTOL: f32 = 2e-4;
const ATOL: f32 = 1e-5;

/// The probe's words per instance.
const WORDS: usize = 512;

/// The stages, each with its slot range in the probe (filled by `cpu_probe` and `PROBE` in the
/// same order).
const STAGES: [&str; 11] = [
    "kinematics",
    "contact_forces",
    "push",
    "schedule_gains",
    "controller",
    "senses",
    "actuators",
    "passive",
    "mass_matrix_and_bias",
    "solve_accelerations",
    "integrate",
];

const PROBE: &str = r#"
@group(0) @binding(10) var<storage, read_write> probe: array<f32>;

var<private> probe_at: u32;
var<private> probe_base: u32;

fn put(v: f32) {
    probe[probe_base + probe_at] = v;
    probe_at += 1u;
}
fn put2(v: vec2<f32>) {
    put(v.x);
    put(v.y);
}
/// Marks the end of a stage's slots (the stage's index).
fn end_stage(k: u32) {
    probe[probe_base + 500u + k] = f32(probe_at);
}

@compute @workgroup_size(64)
fn probe_stages(@builtin(global_invocation_id) gid: vec3<u32>) {
    let idx = gid.x;
    if idx >= run.count {
        return;
    }
    probe_base = idx * 512u;
    probe_at = 0u;
    var state = states[idx];
    var neural = neurals[idx];
    let p = params[idx];
    g_idx = idx;
    g_table = gains[idx];
    g = g_table;
    g_scheduled = schedule_is_active();
    g_blended = blend_is_active();
    d = disturbances[idx];
    terrain = terrain_headers[p.terrain];
    var q = state.q;
    var qd = state.qd;

    var kin = kinematics(&q, &qd);
    put2(kin.base); put2(kin.base_vel); put(kin.pitch); put(kin.pitch_rate); put2(kin.axis);
    for (var i = 0u; i < NLEGS; i++) {
        let l = kin.legs[i];
        put2(l.hip); put2(l.knee); put2(l.foot); put2(l.thigh_dir); put2(l.shank_dir);
        put(l.thigh_rate); put(l.shank_rate);
    }
    end_stage(0u);

    var tau = array<f32, NDOF>();
    var slip = state.slip;
    var contact = ContactForces();
    contact_forces(&kin, &slip, &tau, &contact);
    for (var j = 0u; j < NDOF; j++) { put(tau[j]); }
    for (var j = 0u; j < NCONTACTS; j++) { put(slip[j]); put2(contact.forces[j]); }
    put(f32(contact.contacts));
    end_stage(1u);

    put(push(state.steps, &tau));
    put(tau[0]);
    end_stage(2u);

    schedule_gains(neural.sensed);
    put(g.u0); put(g.tau); put(g.tau_prime); put(g.beta); put(g.w_fe); put(g.w_ij); put(g.p_f);
    put(g.p_e); put(g.k_tsr); put(g.k_tr); put(g.k_er); put(g.k_fr); put(g.stumble_threshold);
    put(g.flexor_duration); put(g.stumble_literal); put(g.knee_stance); put(g.knee_swing_gain);
    put(g.knee_swing_offset); put(g.knee_touchdown); put(g.knee_kp); put(g.knee_kd);
    put(g.torque_gain); put(g.stand_hip_kp); put(g.stand_hip_kd);
    end_stage(3u);

    var new_neural = neural;
    var command: array<vec2<f32>, NLEGS>;
    controller(p, &q, &qd, &kin, &contact, &new_neural, &command);
    for (var i = 0u; i < NLEGS; i++) {
        put2(command[i]);
        put(new_neural.u_e[i]); put(new_neural.u_f[i]); put(new_neural.v_e[i]);
        put(new_neural.v_f[i]); put(new_neural.flexor_timer[i]);
        put(new_neural.extensor_active[i]); put(new_neural.knee_phase[i]);
    }
    end_stage(4u);

    senses(state.steps, &kin, &contact, &neural, &new_neural);
    for (var k = 0u; k < NSIGNALS; k++) { put(new_neural.sensed[k]); }
    end_stage(5u);

    var torque: array<vec2<f32>, NLEGS>;
    let power = actuators(&command, &torque);
    for (var i = 0u; i < NLEGS; i++) { put2(torque[i]); }
    put(power);
    end_stage(6u);

    for (var i = 0u; i < NLEGS; i++) {
        tau[hip_index(i)] += torque[i].x;
        tau[knee_index(i)] += torque[i].y;
    }
    passive(&q, &qd, &tau);
    for (var j = 0u; j < NDOF; j++) { put(tau[j]); }
    end_stage(7u);

    var mm: MassMatrix;
    var bias: array<f32, NDOF>;
    mass_matrix_and_bias(&kin, &mm, &bias);
    for (var j = 0u; j < NDOF; j++) { put(bias[j]); }
    for (var r = 0u; r < 3u; r++) { for (var k = 0u; k < 3u; k++) { put(mm.bb[r][k]); } }
    for (var i = 0u; i < NLEGS; i++) {
        for (var r = 0u; r < 3u; r++) { put(mm.bl[i][r][0]); put(mm.bl[i][r][1]); }
        for (var r = 0u; r < 2u; r++) { put(mm.ll[i][r][0]); put(mm.ll[i][r][1]); }
    }
    end_stage(8u);

    for (var j = 0u; j < NDOF; j++) { tau[j] -= bias[j]; }
    let fix_base = (p.flags & FLAG_FIX_BASE) != 0u;
    var qdd: array<f32, NDOF>;
    solve_accelerations(&mm, &tau, vec2<f32>(c.dt * c.hip_damping, c.dt * c.knee_damping), fix_base, &qdd);
    for (var j = 0u; j < NDOF; j++) { put(qdd[j]); }
    end_stage(9u);

    integrate(&q, &qd, &qdd, fix_base);
    for (var j = 0u; j < NDOF; j++) { put(q[j]); put(qd[j]); }
    end_stage(10u);
}
"#;

/// The same sequence on the CPU: the values and each stage's end slot.
fn cpu_probe(
    c: &engine::ModelConsts,
    set: &terrains::TerrainSet,
    s: &engine::EpisodeSetup,
) -> (Vec<f32>, [usize; 11]) {
    let mut out = Vec::with_capacity(WORDS);
    let mut ends = [0; 11];
    fn put2(out: &mut Vec<f32>, v: impl Into<[f32; 2]>) {
        out.extend(v.into());
    }
    let (q, qd) = (s.state.q, s.state.qd);
    let view = TerrainView::of(set, s.params.terrain as usize);
    let terrain = TerrainLanes::one(&view);

    let kin = kinematics(c, &q, &qd);
    put2(&mut out, kin.base);
    put2(&mut out, kin.base_vel);
    out.extend([kin.pitch, kin.pitch_rate]);
    put2(&mut out, kin.axis);
    for l in &kin.legs {
        for v in [l.hip, l.knee, l.foot, l.thigh_dir, l.shank_dir] {
            put2(&mut out, v);
        }
        out.extend([l.thigh_rate, l.shank_rate]);
    }
    ends[0] = out.len();

    let mut tau = [0.0f32; NDOF];
    let mut slip = s.state.slip;
    let contact = contact_forces(
        c,
        friction(c, &s.disturbance),
        &terrain,
        &kin,
        &mut slip,
        &mut tau,
        None,
    );
    out.extend(tau);
    for j in 0..NCONTACTS {
        out.push(slip[j]);
        put2(&mut out, contact.forces[j]);
    }
    out.push(contact.contacts as f32);
    ends[1] = out.len();

    out.push(push(c, &s.disturbance, s.state.steps, &mut tau));
    out.push(tau[0]);
    ends[2] = out.len();

    let table = s.gains.lanes();
    let mut scratch = table;
    let flags = engine::schedule::flags_for(s.params.flags, &s.gains);
    let terms = engine::schedule::schedule_terms(&table);
    let gains = *schedule_gains(&table, flags, &terms, &s.neural.sensed, &mut scratch);
    out.extend(engine::GainId::ALL.iter().map(|&id| {
        let words: &[f32] = bytemuck::cast_slice(std::slice::from_ref(&gains));
        words[id as usize]
    }));
    ends[3] = out.len();

    let mut neural = s.neural;
    let (command, _) = controller(
        c,
        &s.params,
        &gains,
        &q,
        &qd,
        &kin,
        &contact,
        &s.neural,
        &mut neural,
    );
    for i in 0..NLEGS {
        out.extend(command[i]);
        out.extend([
            neural.u_e[i],
            neural.u_f[i],
            neural.v_e[i],
            neural.v_f[i],
            neural.flexor_timer[i],
            neural.extensor_active[i],
            neural.knee_phase[i],
        ]);
    }
    ends[4] = out.len();

    senses(
        c,
        &terrain,
        s.state.steps,
        &kin,
        &contact,
        &s.neural,
        &mut neural,
    );
    out.extend(neural.sensed);
    ends[5] = out.len();

    let (torque, power) = actuators(c, &command);
    for t in &torque {
        out.extend(*t);
    }
    out.push(power);
    ends[6] = out.len();

    for i in 0..NLEGS {
        tau[hip_index(i)] += torque[i][0];
        tau[knee_index(i)] += torque[i][1];
    }
    passive(c, &q, &qd, &mut tau);
    out.extend(tau);
    ends[7] = out.len();

    let (mm, bias) = mass_matrix_and_bias(c, s.disturbance.payload, &kin);
    out.extend(bias);
    for r in 0..3 {
        out.extend(mm.bb[r]);
    }
    for i in 0..NLEGS {
        for r in 0..3 {
            out.extend(mm.bl[i][r]);
        }
        for r in 0..2 {
            out.extend(mm.ll[i][r]);
        }
    }
    ends[8] = out.len();

    for j in 0..NDOF {
        tau[j] -= bias[j];
    }
    let fix_base = s.params.flags & engine::state::FLAG_FIX_BASE != 0;
    let qdd = solve_accelerations(
        &mm,
        &tau,
        [c.dt * c.hip_damping, c.dt * c.knee_damping],
        fix_base,
    );
    out.extend(qdd);
    ends[9] = out.len();

    let (nq, nqd) = integrate(c, &q, &qd, &qdd, fix_base);
    for j in 0..NDOF {
        out.extend([nq[j], nqd[j]]);
    }
    ends[10] = out.len();
    (out, ends)
}

/// The first stage whose GPU values leave the tolerance on `source`, with the reason; checks
/// that the states exercise the contacts.
fn first_failing_stage(source: &str) -> Option<(&'static str, String)> {
    let mut gpu = gpu_or_skip()?;
    let c = model_consts();
    let set = terrain_set(12);
    let mut d = Draw::new(42);
    // Steps taken: half on a terrain preview's step (the senses stage reads the ground), half
    // between two (it holds), all within the pushes' first windows.
    let every = engine::senses::PREVIEW_EVERY;
    let setups: Vec<_> = (0..192u32)
        .map(|i| {
            let mut s = random_setup(&c, &set, &mut d, 0.01);
            s.state.steps = if i % 2 == 0 {
                every * (i / 2 % 3)
            } else {
                1 + i % (every - 1)
            };
            s
        })
        .collect();
    let probe = gpu
        .probe(source, "probe_stages", WORDS, &c, &set, &setups)
        .unwrap();
    let mut in_contact = 0;
    let mut failing: Option<(usize, &'static str, String)> = None;
    for (i, s) in setups.iter().enumerate() {
        let (cpu, ends) = cpu_probe(&c, &set, s);
        let words = &probe[i * WORDS..(i + 1) * WORDS];
        let mut start = 0;
        for (k, name) in STAGES.iter().enumerate() {
            let end = ends[k];
            assert_eq!(
                words[500 + k] as usize,
                end,
                "{name}: the probe and the CPU disagree on the stage's slots"
            );
            let (a, b) = (&words[start..end], &cpu[start..end]);
            let scale = b.iter().fold(1.0f32, |m, v| m.max(v.abs()));
            let (j, err) = a
                .iter()
                .zip(b)
                .map(|(x, y)| (x - y).abs())
                .enumerate()
                .fold((0, 0.0f32), |w, (j, e)| if e > w.1 { (j, e) } else { w });
            let tol = RTOL * scale + ATOL;
            if err.is_nan() || err > tol {
                if failing.as_ref().is_none_or(|f| k < f.0) {
                    failing = Some((
                        k,
                        name,
                        format!(
                            "stage {name}, instance {i} (controller {}, terrain {}): value {j} \
                             of the stage: gpu {} cpu {} (|Δ| {err:e} > {tol:e})",
                            s.params.controller, s.params.terrain, a[j], b[j]
                        ),
                    ));
                }
                break;
            }
            start = end;
        }
        if cpu[ends[1] - 1] != 0.0 {
            in_contact += 1;
        }
    }
    // The states exercise the contacts (most have some in contact).
    assert!(in_contact > setups.len() / 2, "{in_contact} in contact");
    failing.map(|(_, name, why)| (name, why))
}

fn probe_source(shader: &str) -> String {
    format!("{shader}\n{PROBE}")
}

#[test]
fn every_wgsl_stage_matches_its_rust_stage_on_random_states() {
    if gpu_or_skip().is_none() {
        return;
    }
    if let Some((_, why)) = first_failing_stage(&probe_source(&kernels::shader_source())) {
        panic!("{why}");
    }
}

#[test]
fn a_fault_in_one_stage_is_named_as_that_stage() {
    if gpu_or_skip().is_none() {
        return;
    }
    // A small error at the top of a stage's function: the stages before it still agree.
    let fault = |function: &str, line: &str| {
        let src = kernels::shader_source();
        let at = src
            .find(&format!("fn {function}("))
            .expect("the stage exists");
        let open = at + src[at..].find('{').unwrap() + 1;
        probe_source(&format!("{}\n{line}\n{}", &src[..open], &src[open..]))
    };
    let push = fault("push", "(*tau)[0] += 0.01;");
    assert_eq!(first_failing_stage(&push).map(|f| f.0), Some("push"));
    let senses = fault("senses", "(*neural).sensed[0] += 0.05;");
    assert_eq!(first_failing_stage(&senses).map(|f| f.0), Some("senses"));
    let passive = fault("passive", "(*tau)[3] += 0.01;");
    assert_eq!(first_failing_stage(&passive).map(|f| f.0), Some("passive"));
    let mass = fault("add_body", "(*b)[0] += 0.01;");
    assert_eq!(
        first_failing_stage(&mass).map(|f| f.0),
        Some("mass_matrix_and_bias")
    );
}
