//! Every struct that crosses to the GPU has, in the final shader as naga lays it out, the size
//! and member offsets and sizes of the Rust `#[repr(C)]` struct it is generated from.

use std::mem::{offset_of, size_of};

use naga::proc::Layouter;

fn module() -> naga::Module {
    naga::front::wgsl::parse_str(&kernels::shader_source()).expect("shader parses")
}

#[test]
fn naga_reflected_sizes_and_offsets_equal_the_rust_layouts() {
    let m = module();
    let mut layouter = Layouter::default();
    layouter.update(m.to_ctx()).unwrap();
    let layouts = kernels::layout::struct_layouts();
    for l in &layouts {
        l.check_tiling().unwrap();
        let (handle, ty) = m
            .types
            .iter()
            .find(|(_, t)| t.name.as_deref() == Some(l.name))
            .unwrap_or_else(|| panic!("no WGSL struct {}", l.name));
        let naga::TypeInner::Struct { members, span } = &ty.inner else {
            panic!("{} is not a struct in WGSL", l.name);
        };
        // Storage structs: exactly the Rust size. Uniforms: the Rust size rounded up to 16,
        // which the host uploads zero-padded.
        assert_eq!(*span as usize, l.wgsl_size(), "{}: WGSL size", l.name);
        assert_eq!(layouter[handle].size as usize, l.wgsl_size(), "{}", l.name);
        if l.space == kernels::layout::Space::Storage {
            assert_eq!(l.wgsl_size(), l.size, "{}: WGSL size vs size_of", l.name);
            assert!(
                layouter[handle].alignment.round_up(l.size as u32) as usize == l.size,
                "{}: an array of it would have a different stride in WGSL",
                l.name
            );
        }
        let expected = l.members();
        assert_eq!(members.len(), expected.len(), "{}: member count", l.name);
        for (mem, f) in members.iter().zip(&expected) {
            assert_eq!(
                mem.name.as_deref(),
                Some(f.name.as_str()),
                "{}: member order",
                l.name
            );
            assert_eq!(
                mem.offset as usize, f.offset,
                "{}.{}: offset",
                l.name, f.name
            );
            assert_eq!(
                layouter[mem.ty].size as usize, f.size,
                "{}.{}: size",
                l.name, f.name
            );
        }
    }
}

/// The same numbers, written out by hand for the structs the engine defines, so that the
/// generated list itself is checked against the compiler's `offset_of!` and not only against
/// itself.
#[test]
fn the_generated_lists_use_the_compilers_offsets() {
    let layouts = kernels::layout::struct_layouts();
    let get = |name: &str| layouts.iter().find(|l| l.name == name).unwrap().clone();
    let field = |s: &str, f: &str| {
        get(s)
            .fields
            .iter()
            .find(|x| x.name == f)
            .unwrap_or_else(|| panic!("{s}.{f}"))
            .offset
    };
    assert_eq!(get("State").size, size_of::<engine::State>());
    assert_eq!(field("State", "slip"), offset_of!(engine::State, slip));
    assert_eq!(field("State", "steps"), offset_of!(engine::State, steps));
    assert_eq!(get("Metrics").size, size_of::<engine::Metrics>());
    assert_eq!(
        field("Metrics", "stance_window"),
        offset_of!(engine::Metrics, stance_window)
    );
    assert_eq!(get("ModelConsts").size, size_of::<engine::ModelConsts>());
    assert_eq!(
        field("ModelConsts", "hip_x"),
        offset_of!(engine::ModelConsts, hip_x)
    );
    assert_eq!(get("Gains").size, size_of::<engine::Gains>());
    assert_eq!(get("NeuralState").size, size_of::<engine::NeuralState>());
    assert_eq!(
        get("InstanceParams").size,
        size_of::<engine::InstanceParams>()
    );
    assert_eq!(
        get("TerrainHeader").size,
        size_of::<terrains::TerrainHeader>()
    );
    assert_eq!(get("Vertex").size, size_of::<terrains::Vertex>());
    assert_eq!(
        get("RunParams").size,
        size_of::<kernels::layout::RunParams>()
    );
}

#[test]
fn model_consts_is_a_valid_uniform() {
    // The validator checks uniform layout rules (16-byte array strides and so on); the shader
    // binds ModelConsts as a uniform, so validation passing means the vec4/vec2 spelling holds.
    let m = module();
    let (_, ty) = m
        .types
        .iter()
        .find(|(_, t)| t.name.as_deref() == Some("ModelConsts"))
        .unwrap();
    let naga::TypeInner::Struct { members, .. } = &ty.inner else {
        panic!()
    };
    let hip_x = members
        .iter()
        .find(|m| m.name.as_deref() == Some("hip_x"))
        .unwrap();
    assert!(matches!(
        m.types[hip_x.ty].inner,
        naga::TypeInner::Vector {
            size: naga::VectorSize::Quad,
            ..
        }
    ));
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::empty(),
    )
    .validate(&m)
    .unwrap();
    // Its size is a multiple of 16 bytes on the Rust side too, as its doc says.
    assert_eq!(std::mem::size_of::<engine::ModelConsts>() % 16, 0);
}

#[test]
fn the_kernel_only_status_bit_is_free_in_the_engine_and_body_codes_are_distinct() {
    use engine::kinematics::Body;
    use engine::state::{
        STATUS_CROSSED, STATUS_DIVERGED, STATUS_FELL, STATUS_STOOD, STATUS_STOPPED,
    };
    let engine_bits =
        STATUS_FELL | STATUS_DIVERGED | STATUS_CROSSED | STATUS_STOOD | STATUS_STOPPED;
    assert_eq!(kernels::layout::STATUS_LOOP_CUT & engine_bits, 0);
    let src = kernels::layout::shared_constants();
    assert!(src.contains(&format!(
        "const STATUS_LOOP_CUT: u32 = {}u;",
        kernels::layout::STATUS_LOOP_CUT
    )));
    let codes = [
        Body::Trunk.code(),
        Body::Thigh(1).code(),
        Body::Shank(2).code(),
    ];
    assert!(codes[0] != codes[1] && codes[1] != codes[2] && codes[0] != codes[2]);
    for (name, c) in ["BODY_TRUNK", "BODY_THIGH", "BODY_SHANK"].iter().zip(codes) {
        assert!(
            src.contains(&format!("const {name}: u32 = {c}u;")),
            "{name}"
        );
    }
}
