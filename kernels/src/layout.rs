//! The WGSL side of every `#[repr(C)]` struct that crosses to the GPU, generated from the Rust
//! structs themselves, and the constants the kernels share with the engine.
//!
//! One source of truth: each struct is listed here by its field *names* only; every field's WGSL
//! type is derived from the Rust field's own type (through [`WgslType`] and a field-accessor
//! closure, so a renamed or retyped field fails to compile or changes the WGSL with it), and
//! every field's offset and size come from `offset_of!`/`size_of`. [`StructLayout::check_tiling`]
//! (run by the tests) rejects a list that skips or reorders a field, and the layout test compares
//! naga's reflected offsets and sizes of the final shader with these numbers.
//!
//! Address spaces: the per-instance structs and the terrain live in storage buffers, where
//! `array<f32, N>` has a 4-byte stride, as in Rust. `ModelConsts` is a **uniform** (every
//! invocation reads the same constants: a uniform is the broadcast-friendly place for them), where
//! arrays need a 16-byte stride; so its `[f32; 4]` is declared `vec4<f32>` and its `[f32; 2]`
//! `vec2<f32>`, whose uniform layouts (16- and 8-byte aligned) coincide with Rust's at the offsets
//! where `ModelConsts` has them. Any other array in a uniform struct is refused at generation.

use std::fmt::Write as _;
use std::mem::{align_of, offset_of, size_of};

use engine::contact::FOOT_FLAT_MIN_NORMAL_Z;
use engine::controller::{
    KNEE_STANCE_ARMED, KNEE_STANCE_LANDED, KNEE_SWING_AIRBORNE, KNEE_SWING_LIFTING, REFLEX_ER,
    REFLEX_FR, REFLEX_TR, REFLEX_TSR, REFLEX_VSR, SUPPORT_FORCE, TROT_NEIGHBOURS,
};
use engine::gains::{Blend, GAIN_BOUNDS, GATE_INPUTS, NGAINS, NGATES};
use engine::kinematics::Body;
use engine::model::{NDOF, NLEGS, hip_index, knee_index};
use engine::senses::{FORE_LEGS, NSIGNALS, PREVIEW_AHEAD, PREVIEW_EVERY, SIGNALS, SignalId};
use engine::state::{
    FLAG_FIX_BASE, FLAG_KNEE_FALLS, FLAG_STOP_WHEN_DECIDED, KNEE_CONTACT_MASK, KNEE_FALL_TIME,
    NCONTACTS, STATUS_CROSSED, STATUS_DIVERGED, STATUS_FELL, STATUS_FROZEN, STATUS_STOOD,
    STATUS_STOPPED, TRUNK_CONTACT_MASK, foot_slot, knee_slot, shank_slot, trunk_slot,
};
use engine::step::{GAIT_SETTLE, TOUCHDOWN_DEBOUNCE};
use engine::{
    ControllerKind, Disturbance, Gains, InstanceParams, Metrics, ModelConsts, NeuralState, State,
};
use terrains::{TerrainHeader, Vertex};

/// Where a struct is bound: the WGSL layout rules differ.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Space {
    /// `var<storage>`: arrays of scalars have a 4-byte stride.
    Storage,
    /// `var<uniform>`: arrays need a 16-byte stride, so 2- and 4-element arrays become vectors.
    Uniform,
}

/// A Rust scalar with a WGSL name.
pub trait WgslScalar {
    /// `f32` or `u32`.
    const NAME: &'static str;
}
impl WgslScalar for f32 {
    const NAME: &'static str = "f32";
}
impl WgslScalar for u32 {
    const NAME: &'static str = "u32";
}

/// How a Rust field is spelled in WGSL.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Spelling {
    /// One WGSL member of this type.
    One(String),
    /// `n` scalar members `name_0 .. name_{n-1}` of this scalar type: an array in a uniform that
    /// no vector spelling fits (uniform arrays need a 16-byte stride).
    Scalars(&'static str, usize),
}

/// A Rust field type with a WGSL spelling.
pub trait WgslType {
    /// The WGSL spelling of this Rust type at byte `offset` of a struct bound in `space`.
    fn wgsl(space: Space, offset: usize) -> Spelling;
}
impl WgslType for f32 {
    fn wgsl(_: Space, _: usize) -> Spelling {
        Spelling::One("f32".into())
    }
}
impl WgslType for u32 {
    fn wgsl(_: Space, _: usize) -> Spelling {
        Spelling::One("u32".into())
    }
}
impl<T: WgslScalar, const N: usize> WgslType for [T; N] {
    fn wgsl(space: Space, offset: usize) -> Spelling {
        match (space, N) {
            (Space::Storage, _) => Spelling::One(format!("array<{}, {N}>", T::NAME)),
            // vecN<T> is N·4-byte aligned in WGSL: usable only where Rust put the array.
            (Space::Uniform, 2 | 4) if offset.is_multiple_of(4 * N) => {
                Spelling::One(format!("vec{N}<{}>", T::NAME))
            }
            (Space::Uniform, _) => Spelling::Scalars(T::NAME, N),
        }
    }
}

/// A gain table's schedule: an array of each gain's Δ per signal (storage only).
impl WgslType for engine::schedule::Schedule {
    fn wgsl(space: Space, _: usize) -> Spelling {
        assert_eq!(space, Space::Storage, "a schedule is bound in storage only");
        Spelling::One("array<array<f32, NSIGNALS>, NGAINS>".into())
    }
}

/// An array of arrays of `f32` (storage only): a blend's rows.
impl<const N: usize, const M: usize> WgslType for [[f32; N]; M] {
    fn wgsl(space: Space, _: usize) -> Spelling {
        assert_eq!(
            space,
            Space::Storage,
            "an array of rows is bound in storage only"
        );
        Spelling::One(format!("array<array<f32, {N}>, {M}>"))
    }
}

/// A gain table's blend: the generated `Blend` struct (storage only).
impl WgslType for Blend {
    fn wgsl(space: Space, _: usize) -> Spelling {
        assert_eq!(space, Space::Storage, "a blend is bound in storage only");
        Spelling::One("Blend".into())
    }
}

/// The WGSL spelling of the field that `accessor` reads (the closure only fixes the type).
pub fn wgsl_of<S, T: WgslType>(_accessor: fn(&S) -> &T, space: Space, offset: usize) -> Spelling {
    T::wgsl(space, offset)
}

/// The size of the field that `accessor` reads.
pub fn size_of_field<S, T>(_accessor: fn(&S) -> &T) -> usize {
    size_of::<T>()
}

/// One field of a generated struct.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FieldLayout {
    /// Field name, the same in Rust and WGSL.
    pub name: &'static str,
    /// Byte offset in the Rust struct (`offset_of!`).
    pub offset: usize,
    /// Byte size in Rust.
    pub size: usize,
    /// WGSL spelling.
    pub spelling: Spelling,
}

/// One member of a generated WGSL struct, where Rust has it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MemberLayout {
    /// WGSL member name: the Rust field's, or `field_i` for a split array.
    pub name: String,
    /// Byte offset in the Rust struct.
    pub offset: usize,
    /// Byte size in Rust.
    pub size: usize,
    /// WGSL type.
    pub wgsl: String,
}

/// A Rust struct and the WGSL declaration generated from it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct StructLayout {
    /// Struct name, the same in Rust and WGSL.
    pub name: &'static str,
    /// `size_of` of the Rust struct.
    pub size: usize,
    /// `align_of` of the Rust struct.
    pub align: usize,
    /// The address space it is bound in.
    pub space: Space,
    /// Fields in declaration order.
    pub fields: Vec<FieldLayout>,
}

macro_rules! struct_layout {
    ($ty:ty, $space:expr, [$($field:ident),* $(,)?]) => {
        StructLayout {
            name: stringify!($ty),
            size: size_of::<$ty>(),
            align: align_of::<$ty>(),
            space: $space,
            fields: vec![$(FieldLayout {
                name: stringify!($field),
                offset: offset_of!($ty, $field),
                size: size_of_field(|s: &$ty| &s.$field),
                spelling: wgsl_of(|s: &$ty| &s.$field, $space, offset_of!($ty, $field)),
            }),*],
        }
    };
}

impl StructLayout {
    /// The WGSL members, in order, with the Rust offsets and sizes they must have.
    pub fn members(&self) -> Vec<MemberLayout> {
        let mut out = Vec::new();
        for f in &self.fields {
            match &f.spelling {
                Spelling::One(t) => out.push(MemberLayout {
                    name: f.name.into(),
                    offset: f.offset,
                    size: f.size,
                    wgsl: t.clone(),
                }),
                Spelling::Scalars(t, n) => {
                    for i in 0..*n {
                        out.push(MemberLayout {
                            name: format!("{}_{i}", f.name),
                            offset: f.offset + i * f.size / n,
                            size: f.size / n,
                            wgsl: (*t).into(),
                        });
                    }
                }
            }
        }
        out
    }

    /// The size the struct has in WGSL: the Rust size, rounded up to 16 bytes in a uniform
    /// (the host uploads uniforms padded to it: [`uniform_bytes`]).
    pub fn wgsl_size(&self) -> usize {
        match self.space {
            Space::Storage => self.size,
            Space::Uniform => self.size.next_multiple_of(16),
        }
    }

    /// The WGSL `struct` declaration.
    pub fn wgsl(&self) -> String {
        let mut s = format!(
            "// Generated from the Rust struct `{}` ({} bytes, {:?} layout).\nstruct {} {{\n",
            self.name, self.size, self.space, self.name
        );
        for m in self.members() {
            let _ = writeln!(s, "    {}: {},", m.name, m.wgsl);
        }
        s.push_str("}\n");
        s
    }

    /// Checks that the listed fields cover the Rust struct exactly, in order and without gaps
    /// (so no field was left out of the list and none is implicitly padded).
    pub fn check_tiling(&self) -> Result<(), String> {
        let mut at = 0;
        for f in &self.fields {
            if f.offset != at {
                return Err(format!(
                    "{}.{} is at offset {} but the fields before it end at {at}: a field is \
                     missing from the list, out of order, or padded",
                    self.name, f.name, f.offset
                ));
            }
            at += f.size;
        }
        if at != self.size {
            return Err(format!(
                "{}: the listed fields end at {at} but the struct is {} bytes",
                self.name, self.size
            ));
        }
        Ok(())
    }
}

/// The bytes of a uniform struct, zero-padded to a multiple of 16 (WGSL's uniform struct size).
pub fn uniform_bytes<T: bytemuck::Pod>(x: &T) -> Vec<u8> {
    let mut b = bytemuck::bytes_of(x).to_vec();
    b.resize(b.len().next_multiple_of(16), 0);
    b
}

/// The kernels' own per-dispatch parameters (a uniform).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct RunParams {
    /// Instances in this dispatch.
    pub count: u32,
    /// Steps this dispatch takes per instance (at most).
    pub steps: u32,
    /// Padding to 16 bytes.
    pub _pad: [u32; 2],
}

/// Every struct that crosses to the GPU, with its generated WGSL.
pub fn struct_layouts() -> Vec<StructLayout> {
    vec![
        struct_layout!(
            ModelConsts,
            Space::Uniform,
            [
                trunk_mass,
                trunk_inertia,
                trunk_half_length,
                trunk_half_height,
                hip_x,
                thigh_length,
                thigh_mass,
                thigh_com,
                thigh_inertia,
                shank_length,
                shank_mass,
                shank_com,
                shank_inertia,
                foot_radius,
                knee_radius,
                shank_radius,
                hip_armature,
                knee_armature,
                hip_damping,
                knee_damping,
                hip_torque_limit,
                knee_torque_limit,
                hip_joule_per_torque2,
                knee_joule_per_torque2,
                hip_min,
                hip_max,
                hip_limit_stiffness,
                hip_limit_damping,
                knee_min,
                knee_max,
                knee_limit_stiffness,
                knee_limit_damping,
                contact_stiffness,
                contact_damping,
                friction,
                tangential_stiffness,
                tangential_damping,
                ankle_stiffness,
                ankle_damping,
                heel_length,
                toe_length,
                dt,
                gravity,
                pitch_limit,
                blowup,
                total_mass,
                success_hold,
                _pad,
            ]
        ),
        struct_layout!(RunParams, Space::Uniform, [count, steps, _pad]),
        struct_layout!(
            State,
            Space::Storage,
            [q, qd, slip, time, status, contacts, steps]
        ),
        struct_layout!(
            NeuralState,
            Space::Storage,
            [
                u_e,
                u_f,
                v_e,
                v_f,
                flexor_timer,
                extensor_active,
                knee_phase,
                sensed,
            ]
        ),
        struct_layout!(
            Metrics,
            Space::Storage,
            [
                x_start,
                distance,
                t_fall,
                t_cross,
                joule,
                alive_time,
                x_max,
                knee_time,
                touchdowns,
                first_touchdown,
                last_touchdown,
                stance_time,
                stance_window,
            ]
        ),
        struct_layout!(
            InstanceParams,
            Space::Storage,
            [terrain, controller, flags, reflexes]
        ),
        struct_layout!(
            Disturbance,
            Space::Storage,
            [
                friction,
                payload,
                push_accel,
                _pad,
                push_first_step,
                push_steps,
                _pad_u,
            ]
        ),
        struct_layout!(Blend, Space::Storage, [gate, shift]),
        struct_layout!(
            Gains,
            Space::Storage,
            [
                u0,
                tau,
                tau_prime,
                beta,
                w_fe,
                w_ij,
                p_f,
                p_e,
                k_tsr,
                k_tr,
                k_er,
                k_fr,
                stumble_threshold,
                flexor_duration,
                stumble_literal,
                knee_stance,
                knee_swing_gain,
                knee_swing_offset,
                knee_touchdown,
                knee_kp,
                knee_kd,
                torque_gain,
                stand_hip_kp,
                stand_hip_kd,
                _pad,
                schedule,
                blend,
            ]
        ),
        struct_layout!(
            TerrainHeader,
            Space::Storage,
            [
                vertex_offset,
                vertex_count,
                corner_offset,
                corner_count,
                goal_x,
                _pad
            ]
        ),
        struct_layout!(Vertex, Space::Storage, [x, z]),
    ]
}

/// A WGSL f32 literal that parses back to exactly `x` (Rust's shortest round-trip form).
fn f32_literal(x: f32) -> String {
    assert!(x.is_finite(), "{x} has no WGSL literal");
    let s = format!("{x:?}");
    if s.contains(['.', 'e']) {
        s
    } else {
        format!("{s}.0")
    }
}

/// `fn name(i: u32) -> u32 { return BASE + STRIDE * i; }` from a Rust index function, which must
/// be affine over `0..n` (checked here, so that a change in the engine's numbering is caught).
fn affine_index_fn(name: &str, f: fn(usize) -> usize, n: usize) -> String {
    let base = f(0);
    let stride = if n > 1 { f(1) - base } else { 0 };
    for i in 0..n {
        assert_eq!(
            f(i),
            base + stride * i,
            "engine's {name} is not affine: the WGSL mirror needs updating"
        );
    }
    format!("fn {name}(i: u32) -> u32 {{ return {base}u + {stride}u * i; }}\n")
}

/// Kernel-only `State::status` bit: an instance's dispatch was cut short by the device (see
/// `loop_cut` in `bindings.wgsl`); its state is that of the dispatch's start, and the host
/// reports it as an error. Generated into the shader from here.
pub const STATUS_LOOP_CUT: u32 = 0x8000_0000;

/// The constants and index functions the kernels share with the engine, generated from it.
pub fn shared_constants() -> String {
    let mut s = String::from("// Generated from the engine's constants.\n");
    let u = |s: &mut String, name: &str, v: u32| {
        let _ = writeln!(s, "const {name}: u32 = {v}u;");
    };
    u(&mut s, "NDOF", NDOF as u32);
    u(&mut s, "NGAINS", NGAINS as u32);
    u(&mut s, "NSIGNALS", NSIGNALS as u32);
    u(&mut s, "NGATES", NGATES as u32);
    u(&mut s, "GATE_INPUTS", GATE_INPUTS as u32);
    for sig in SignalId::ALL {
        u(
            &mut s,
            &format!("SIGNAL_{}", sig.name().to_uppercase()),
            sig as u32,
        );
    }
    let taus: Vec<String> = SIGNALS.iter().map(|x| f32_literal(x.tau)).collect();
    let _ = writeln!(
        s,
        "const SIGNAL_TAU = array<f32, NSIGNALS>({});",
        taus.join(", ")
    );
    let _ = writeln!(
        s,
        "const FORE_LEGS = vec2<u32>({}u, {}u);",
        FORE_LEGS[0], FORE_LEGS[1]
    );
    u(&mut s, "PREVIEW_EVERY", PREVIEW_EVERY);
    let ahead: Vec<String> = PREVIEW_AHEAD.iter().map(|&x| f32_literal(x)).collect();
    let _ = writeln!(
        s,
        "const PREVIEW_AHEAD = array<f32, {}>({});",
        PREVIEW_AHEAD.len(),
        ahead.join(", ")
    );
    u(&mut s, "NLEGS", NLEGS as u32);
    u(&mut s, "NCONTACTS", NCONTACTS as u32);
    u(&mut s, "STATUS_FELL", STATUS_FELL);
    u(&mut s, "STATUS_DIVERGED", STATUS_DIVERGED);
    u(&mut s, "STATUS_CROSSED", STATUS_CROSSED);
    u(&mut s, "STATUS_STOOD", STATUS_STOOD);
    u(&mut s, "STATUS_STOPPED", STATUS_STOPPED);
    u(&mut s, "STATUS_FROZEN", STATUS_FROZEN);
    u(&mut s, "STATUS_LOOP_CUT", STATUS_LOOP_CUT);
    u(&mut s, "BODY_TRUNK", Body::Trunk.code());
    u(&mut s, "BODY_THIGH", Body::Thigh(0).code());
    u(&mut s, "BODY_SHANK", Body::Shank(0).code());
    u(&mut s, "FLAG_FIX_BASE", FLAG_FIX_BASE);
    u(&mut s, "FLAG_STOP_WHEN_DECIDED", FLAG_STOP_WHEN_DECIDED);
    u(&mut s, "TRUNK_CONTACT_MASK", TRUNK_CONTACT_MASK);
    u(&mut s, "KNEE_CONTACT_MASK", KNEE_CONTACT_MASK);
    u(&mut s, "FLAG_KNEE_FALLS", FLAG_KNEE_FALLS);
    u(&mut s, "REFLEX_TSR", REFLEX_TSR);
    u(&mut s, "REFLEX_VSR", REFLEX_VSR);
    u(&mut s, "REFLEX_TR", REFLEX_TR);
    u(&mut s, "REFLEX_ER", REFLEX_ER);
    u(&mut s, "REFLEX_FR", REFLEX_FR);
    u(&mut s, "CONTROLLER_NONE", ControllerKind::None as u32);
    u(&mut s, "CONTROLLER_STAND", ControllerKind::Stand as u32);
    u(&mut s, "CONTROLLER_CPG", ControllerKind::Cpg as u32);
    let f = |s: &mut String, name: &str, v: f32| {
        let _ = writeln!(s, "const {name}: f32 = {};", f32_literal(v));
    };
    f(&mut s, "SUPPORT_FORCE", SUPPORT_FORCE);
    f(&mut s, "KNEE_STANCE_LANDED", KNEE_STANCE_LANDED);
    f(&mut s, "KNEE_STANCE_ARMED", KNEE_STANCE_ARMED);
    f(&mut s, "KNEE_SWING_LIFTING", KNEE_SWING_LIFTING);
    f(&mut s, "KNEE_SWING_AIRBORNE", KNEE_SWING_AIRBORNE);
    f(&mut s, "TOUCHDOWN_DEBOUNCE", TOUCHDOWN_DEBOUNCE);
    f(&mut s, "GAIT_SETTLE", GAIT_SETTLE);
    f(&mut s, "FOOT_FLAT_MIN_NORMAL_Z", FOOT_FLAT_MIN_NORMAL_Z);
    f(&mut s, "KNEE_FALL_TIME", KNEE_FALL_TIME);
    let nb: Vec<String> = TROT_NEIGHBOURS
        .iter()
        .map(|[a, b]| format!("vec2<u32>({a}u, {b}u)"))
        .collect();
    let _ = writeln!(
        s,
        "const TROT_NEIGHBOURS = array<vec2<u32>, {NLEGS}>({});",
        nb.join(", ")
    );
    s += &affine_index_fn("hip_index", hip_index, NLEGS);
    s += &affine_index_fn("knee_index", knee_index, NLEGS);
    s += &affine_index_fn("foot_slot", foot_slot, NLEGS);
    s += &affine_index_fn("knee_slot", knee_slot, NLEGS);
    s += &affine_index_fn("shank_slot", shank_slot, NLEGS);
    s += &affine_index_fn("trunk_slot", trunk_slot, 4);
    s
}

/// The schedule stage's WGSL, generated from the gain table's field list and bounds (the mirror
/// of `engine::schedule::schedule_gains`): `schedule_is_active()` tests the invocation's table
/// `g_table` for a non-zero Δ and `blend_is_active()` its blend (`gains[g_idx].blend`, read from
/// storage: it is not copied) for a non-zero shift; `schedule_gains(sensed)` sets every gain of
/// `g` to `clamp(table + Σ_s Δ_s·sensed_s [+ Σ_k weight_k·shift_k], bounds)`, the products
/// summed in signal order and the gates in order (`engine::gains::blended`). Written out
/// without loops: the kernel's loop count per step stays as it was (see [`crate::reflect`]).
pub fn schedule_wgsl() -> String {
    let mut s = String::from(
        "// Generated from the engine's gain table (kernels/src/layout.rs, `schedule_wgsl`).\n",
    );
    let mut words = Vec::new();
    for k in 0..NGAINS {
        for j in 0..NSIGNALS {
            words.push(format!("bitcast<u32>(g_table.schedule[{k}][{j}])"));
        }
    }
    let _ = writeln!(
        s,
        "/// Whether the invocation's table has a non-zero Δ (the sign bit aside).\n\
         fn schedule_is_active() -> bool {{\n    return (({}) & 0x7fffffffu) != 0u;\n}}",
        words.join("\n        | ")
    );
    let mut shifts = Vec::new();
    for k in 0..NGATES {
        for j in 0..NGAINS {
            shifts.push(format!("bitcast<u32>(gains[g_idx].blend.shift[{k}][{j}])"));
        }
    }
    let _ = writeln!(
        s,
        "/// Whether the invocation's table blends: a non-zero shift (the sign bit aside).\n\
         fn blend_is_active() -> bool {{\n    return (({}) & 0x7fffffffu) != 0u;\n}}",
        shifts.join("\n        | ")
    );
    s.push_str(
        "/// The gains the controller runs on this step: the table's, moved by `sensed` where it \
         has a schedule or a blend.\nfn schedule_gains(sensed: array<f32, NSIGNALS>) {\n    \
         if !g_scheduled && !g_blended {\n        return;\n    }\n    \
         var w = array<f32, NGATES>();\n    if g_blended {\n",
    );
    for k in 0..NGATES {
        let mut x = format!("gains[g_idx].blend.gate[{k}][0]");
        for j in 0..NSIGNALS {
            x = format!(
                "({x} + gains[g_idx].blend.gate[{k}][{}] * sensed[{j}])",
                j + 1
            );
        }
        let _ = writeln!(
            s,
            "        let t{k} = clamp({x}, 0.0, 1.0);\n        w[{k}] = t{k} * t{k} * (3.0 - t{k} - t{k});"
        );
    }
    s.push_str("    }\n");
    for (k, (name, lo, hi)) in GAIN_BOUNDS.iter().enumerate() {
        let mut e = format!("g_table.{name}");
        for j in 0..NSIGNALS {
            e = format!("({e} + g_table.schedule[{k}][{j}] * sensed[{j}])");
        }
        let mut b = format!("w[0] * gains[g_idx].blend.shift[0][{k}]");
        for j in 1..NGATES {
            b = format!("({b} + w[{j}] * gains[g_idx].blend.shift[{j}][{k}])");
        }
        let _ = writeln!(
            s,
            "    let v{k} = {e};\n    g.{name} = clamp(select(v{k}, v{k} + {b}, g_blended), {}, {});",
            f32_literal(*lo),
            f32_literal(*hi)
        );
    }
    s.push_str("}\n");
    s
}

/// The generated prelude: constants, then every struct declaration.
pub fn wgsl_prelude() -> String {
    let mut s = shared_constants();
    for l in struct_layouts() {
        s.push('\n');
        s += &l.wgsl();
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_listed_struct_tiles_its_rust_struct() {
        for l in struct_layouts() {
            l.check_tiling().unwrap();
        }
    }

    #[test]
    fn float_literals_round_trip() {
        for x in [1.0f32, 0.15, 1e-7, 14.7, 0.069_813_17, 3.0e8] {
            assert_eq!(f32_literal(x).parse::<f32>().unwrap(), x);
        }
    }
}
