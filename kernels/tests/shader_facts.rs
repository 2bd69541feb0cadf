//! The facts the runner reads from the shader's IR (`kernels::reflect`): its bindings, and the
//! loop iterations of one step that size dispatches on loop-limited software adapters.

use kernels::reflect::{BindingKind, shader_facts};
use kernels::{ENTRY_POINT, shader_source};

#[test]
fn the_bindings_are_read_from_the_shader_in_binding_order() {
    let f = shader_facts(&shader_source(), ENTRY_POINT).unwrap();
    let got: Vec<(u32, &str, BindingKind)> = f
        .bindings
        .iter()
        .map(|b| (b.binding, b.name.as_str(), b.kind))
        .collect();
    use BindingKind::*;
    assert_eq!(
        got,
        [
            (0, "c", Uniform),
            (1, "run", Uniform),
            (2, "params", ReadOnly),
            (3, "gains", ReadOnly),
            (4, "states", ReadWrite),
            (5, "neurals", ReadWrite),
            (6, "metrics", ReadWrite),
            (7, "terrain_headers", ReadOnly),
            (8, "terrain_points", ReadOnly),
            (9, "disturbances", ReadOnly),
        ]
    );
}

#[test]
fn one_steps_fixed_loops_are_counted_through_every_call() {
    let f = shader_facts(&shader_source(), ENTRY_POINT).unwrap();
    // The count by hand of the release before this one (nothing unrolled): state_is_sane 2×11,
    // kinematics 4, contact_forces 4 + 4, controller 4 + 8 (the CPG path), actuators 4, torque
    // sum 4, passive 4, mass_matrix_and_bias 4, bias 11, solve_accelerations
    // 4·(1 + 3·(1 + 3)) + 4·(1 + 3), integrate 2×11, neural_is_finite 4, accumulate_metrics 4,
    // the step loop 1. The IR walk counts both branches of an `if`, so it adds the stand
    // controller's loop (4): an upper bound, as the dispatch sizing needs. Since then: senses 4,
    // neural_is_finite's signals 7 (the schedule stage is generated without loops).
    let by_hand = 22 + 4 + 8 + 12 + 4 + 4 + 4 + 4 + 11 + 68 + 22 + 4 + 4 + 1 + 4 + 7;
    assert_eq!(f.fixed_loop_iterations_per_step, by_hand + 4);
    // Only the terrain walks loop on data: the binary search, the two scans that the runner's
    // terrain term bounds, and the preview's scan of a vertical face's vertices (a few, every
    // PREVIEW_EVERY steps).
    let dd: Vec<&str> = f.data_dependent.iter().map(String::as_str).collect();
    assert_eq!(
        dd,
        [
            "capsule_vs_corners",
            "circle_vs_profile",
            "first_vertex_at_or_after",
            "height_on"
        ]
    );
}

/// The shader with `extra` inserted at the top of the named function's body.
fn with_extra(function: &str, extra: &str) -> String {
    let src = shader_source();
    let at = src
        .find(&format!("fn {function}("))
        .expect("the function exists");
    let open = at + src[at..].find('{').unwrap() + 1;
    format!("{}\n{extra}\n{}", &src[..open], &src[open..])
}

#[test]
fn a_loop_added_to_a_stage_raises_the_count_by_its_iterations() {
    let base = shader_facts(&shader_source(), ENTRY_POINT)
        .unwrap()
        .fixed_loop_iterations_per_step;
    let one = with_extra("integrate", "for (var k = 0u; k < 7u; k++) { }");
    assert_eq!(
        shader_facts(&one, ENTRY_POINT)
            .unwrap()
            .fixed_loop_iterations_per_step,
        base + 7
    );
    // Nested: 3 · (1 + 5) = 18; with a named constant bound: NLEGS = 4.
    let nested = with_extra(
        "integrate",
        "for (var k = 0u; k < 3u; k++) { for (var l = 0u; l < 5u; l++) { } }",
    );
    assert_eq!(
        shader_facts(&nested, ENTRY_POINT)
            .unwrap()
            .fixed_loop_iterations_per_step,
        base + 18
    );
    let named = with_extra("integrate", "for (var k = 0u; k < NLEGS; k++) { }");
    assert_eq!(
        shader_facts(&named, ENTRY_POINT)
            .unwrap()
            .fixed_loop_iterations_per_step,
        base + 4
    );
}

#[test]
fn a_data_dependent_loop_with_loops_inside_is_refused() {
    let bad = with_extra(
        "integrate",
        "var n = u32(c.dt); while n > 0u { for (var k = 0u; k < 2u; k++) { } n -= 1u; }",
    );
    let e = shader_facts(&bad, ENTRY_POINT).unwrap_err();
    assert!(
        e.contains("integrate") && e.contains("data-dependent"),
        "{e}"
    );
    let loop_outside = with_extra("main", "for (var k = 0u; k < 2u; k++) { }");
    assert!(shader_facts(&loop_outside, ENTRY_POINT).is_err());
}
