//! quadcpg's GPU backend: the engine's step as WGSL compute kernels, run through wgpu.
//!
//! One invocation steps one instance through many steps with its state in function memory,
//! mirroring the engine's stages function by function under the same names (the `.wgsl` files
//! in `src/wgsl/` sit beside the engine's `.rs` files of the same stage). The WGSL struct
//! declarations and shared constants are generated from the Rust `#[repr(C)]` structs
//! ([`layout`]); the tests hold naga's reflected layout against `size_of`/`offset_of!`.
//!
//! [`GpuBackend`] implements [`engine::Backend`]: batches larger than the device's buffer or
//! dispatch limits are split into several dispatches, and long runs into dispatches of at most
//! [`GpuBackend::max_steps_per_dispatch`] steps (so that no single dispatch runs long enough to
//! trip a display watchdog).
//!
//! ```no_run
//! use engine::Backend;
//! let mut gpu = kernels::GpuBackend::new()?;
//! println!("{}", gpu.adapter());
//! # Ok::<(), engine::BackendError>(())
//! ```
#![warn(missing_docs)]

pub mod choice;
pub mod layout;
pub mod reflect;
mod runner;

pub use runner::{GpuBackend, probe_adapter};

/// The hand-written WGSL stage files, in the order they are concatenated after the generated
/// prelude: `(file name, source)`. Each mirrors the engine module of the same name.
pub const STAGE_SOURCES: &[(&str, &str)] = &[
    ("bindings.wgsl", include_str!("wgsl/bindings.wgsl")),
    ("kinematics.wgsl", include_str!("wgsl/kinematics.wgsl")),
    ("contact.wgsl", include_str!("wgsl/contact.wgsl")),
    ("controller.wgsl", include_str!("wgsl/controller.wgsl")),
    ("senses.wgsl", include_str!("wgsl/senses.wgsl")),
    ("actuator.wgsl", include_str!("wgsl/actuator.wgsl")),
    ("dynamics.wgsl", include_str!("wgsl/dynamics.wgsl")),
    ("step.wgsl", include_str!("wgsl/step.wgsl")),
];

/// The entry point of the step kernel.
pub const ENTRY_POINT: &str = "main";

/// Invocations per workgroup (the `@workgroup_size` of [`ENTRY_POINT`]).
pub const WORKGROUP_SIZE: u32 = 64;

/// The whole step shader: the generated prelude ([`layout::wgsl_prelude`]), every stage file of
/// [`STAGE_SOURCES`], then the generated schedule stage ([`layout::schedule_wgsl`]).
pub fn shader_source() -> String {
    let mut s = layout::wgsl_prelude();
    for (name, src) in STAGE_SOURCES {
        s.push_str("\n// ---- ");
        s.push_str(name);
        s.push_str(" ----\n");
        s.push_str(src);
    }
    s.push_str("\n// ---- the schedule stage (generated) ----\n");
    s.push_str(&layout::schedule_wgsl());
    s
}
