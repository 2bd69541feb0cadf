//! The step shader parses and validates with naga, and translates to SPIR-V, with no device.

use naga::valid::{Capabilities, ValidationFlags, Validator};

fn module() -> naga::Module {
    let src = kernels::shader_source();
    naga::front::wgsl::parse_str(&src).unwrap_or_else(|e| panic!("{}", e.emit_to_string(&src)))
}

#[test]
fn the_composed_shader_parses_and_validates() {
    let m = module();
    Validator::new(ValidationFlags::all(), Capabilities::empty())
        .validate(&m)
        .unwrap_or_else(|e| panic!("{}", e.emit_to_string(&kernels::shader_source())));
}

#[test]
fn the_shader_translates_to_spirv() {
    let m = module();
    let info = Validator::new(ValidationFlags::all(), Capabilities::empty())
        .validate(&m)
        .unwrap();
    let words = naga::back::spv::write_vec(&m, &info, &naga::back::spv::Options::default(), None)
        .expect("SPIR-V output");
    assert!(words.len() > 1000);
}

#[test]
fn every_stage_file_is_in_the_shader_and_has_the_entry_point() {
    let src = kernels::shader_source();
    for (name, body) in kernels::STAGE_SOURCES {
        assert!(src.contains(body), "{name} is not in the composed shader");
    }
    let m = module();
    let entry = m
        .entry_points
        .iter()
        .find(|e| e.name == kernels::ENTRY_POINT)
        .expect("entry point");
    assert_eq!(entry.stage, naga::ShaderStage::Compute);
    assert_eq!(entry.workgroup_size, [kernels::WORKGROUP_SIZE, 1, 1]);
}

#[test]
fn every_engine_stage_has_a_wgsl_function_of_the_same_name() {
    let m = module();
    let names: Vec<&str> = m
        .functions
        .iter()
        .filter_map(|(_, f)| f.name.as_deref())
        .collect();
    for stage in [
        "kinematics",
        "contact_forces",
        "circle_vs_profile",
        "capsule_vs_corners",
        "penalty_force",
        "controller",
        "cpg_controller",
        "actuators",
        "passive",
        "mass_matrix_and_bias",
        "solve_accelerations",
        "integrate",
        "state_is_sane",
        "check_status",
        "accumulate_metrics",
        "step",
        "first_vertex_at_or_after",
        "matsuoka_step",
        "point_velocity",
        "add_point_force",
    ] {
        assert!(names.contains(&stage), "no WGSL function {stage}");
    }
}

#[test]
fn the_shader_uses_no_atomics_or_shared_memory_and_tests_finiteness_by_bits() {
    let m = module();
    for (_, t) in m.types.iter() {
        assert!(
            !matches!(t.inner, naga::TypeInner::Atomic(_)),
            "the step must be reproducible: no atomics"
        );
    }
    for (_, v) in m.global_variables.iter() {
        assert_ne!(v.space, naga::AddressSpace::WorkGroup, "no shared memory");
    }
    // Not `x != x`, which a compiler that assumes no NaN may fold away.
    assert!(kernels::shader_source().contains("bitcast<u32>(x) & 0x7f800000u"));
}
