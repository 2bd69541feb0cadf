//! One GPU step from random valid states (contacts included) agrees with the CPU `engine::step`.
//!
//! Tolerance: |gpu − cpu| ≤ 1e-4·|cpu| + atol per component, atol 1e-5 in SI units for positions,
//! slips and the neural state, and 1e-5 + 1e-4·dt·|q̈|-scale for velocities (see
//! `VELOCITY_ATOL`). Why: both sides compute in f32 with the same sequence of operations, but
//! the GPU's `sin`/`cos`, division and square root may differ in the last bits (Vulkan allows a
//! few ULP) and its compiler may fuse multiply-adds, so each result differs by a few ULP of the
//! values it was computed from. Contact forces are large and nearly cancel against gravity and
//! inertia in q̈ (a 1e4 N/m spring on a 5 kg body), which turns a relative 1e-7 into a 1e-5 of q̈
//! and so, after dt = 5e-4 s, into ~1e-6 of q̇: well inside these bounds (the test prints the
//! measured worst case), and far below any physical effect.

mod common;

use common::{Draw, gpu_or_skip, model_consts, neural_floats, random_setup, terrain_set, worst};
use engine::{Backend, Metrics, TerrainView, step};

const RTOL: f32 = 1e-4;
const ATOL: f32 = 1e-5;
/// Velocities (m/s, rad/s) after one step carry dt·q̈ with q̈ up to ~1e4 in hard contacts.
const VELOCITY_ATOL: f32 = 1e-4;

#[test]
fn one_step_from_random_states_matches_the_cpu_step() {
    let Some(mut gpu) = gpu_or_skip() else {
        return;
    };
    let c = model_consts();
    let set = terrain_set(24);
    let mut d = Draw::new(7);
    let setups: Vec<_> = (0..512)
        .map(|_| random_setup(&c, &set, &mut d, 0.006))
        .collect();
    let results = gpu.run(&c, &set, &setups, 1).unwrap();

    let (mut eq, mut eqd, mut eslip, mut eneural, mut emetrics) = (0f32, 0f32, 0f32, 0f32, 0f32);
    let mut with_contact = 0;
    let mut frozen = 0;
    for (i, (s, r)) in setups.iter().zip(&results).enumerate() {
        let view = TerrainView::of(&set, s.params.terrain as usize);
        let mut d = s.data(&view);
        step(&c, &mut d);
        let (state, neural, metrics) = (d.state, d.neural, d.metrics);
        let g = &r.state;
        assert_eq!(g.status, state.status, "instance {i}: status");
        assert_eq!(g.contacts, state.contacts, "instance {i}: contact bits");
        assert_eq!(g.steps, state.steps, "instance {i}: steps");
        if state.contacts & 0xFFF != 0 {
            with_contact += 1;
        }
        if state.status & engine::state::STATUS_FROZEN != 0 {
            frozen += 1;
        }
        let check = |name: &str, a: &[f32], b: &[f32], atol: f32, acc: &mut f32| {
            let (e, j) = worst(a, b, RTOL, atol);
            assert!(
                e <= 1.0,
                "instance {i} ({:?}): {name}[{j}] gpu {} cpu {} is outside {RTOL}·|cpu| + {atol}",
                s.params,
                a[j],
                b[j]
            );
            *acc = acc.max(e);
        };
        check("q", &g.q, &state.q, ATOL, &mut eq);
        check("qd", &g.qd, &state.qd, VELOCITY_ATOL, &mut eqd);
        check("slip", &g.slip, &state.slip, ATOL, &mut eslip);
        check(
            "neural",
            neural_floats(&r.neural),
            neural_floats(&neural),
            ATOL,
            &mut eneural,
        );
        let mf = |m: &Metrics| {
            [
                m.distance,
                m.joule,
                m.alive_time,
                m.x_max,
                m.t_fall,
                m.t_cross,
            ]
        };
        check(
            "metrics",
            &mf(&r.metrics),
            &mf(&metrics),
            ATOL,
            &mut emetrics,
        );
        assert_eq!(r.metrics.touchdowns, metrics.touchdowns, "instance {i}");
    }
    eprintln!(
        "worst error as a fraction of the tolerance: q {eq:.3}, qd {eqd:.3}, slip {eslip:.3}, \
         neural {eneural:.3}, metrics {emetrics:.3}; {with_contact} of {} instances in contact, \
         {frozen} froze",
        setups.len()
    );
    assert!(
        with_contact > setups.len() / 2,
        "the states must exercise contact"
    );
}
