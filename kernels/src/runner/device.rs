//! The device: bind group layouts, the compute pipeline, dispatches and mapped read-backs, the
//! adapter's description and the shader's runtime checks.

use crate::WORKGROUP_SIZE;
use crate::reflect::BindingKind;
use engine::BackendError;
use std::sync::OnceLock;

/// The bind group layout of `bindings` (compute stage, whole buffers).
pub(super) fn layout_entries(
    bindings: &[crate::reflect::Binding],
) -> Vec<wgpu::BindGroupLayoutEntry> {
    bindings
        .iter()
        .map(|b| wgpu::BindGroupLayoutEntry {
            binding: b.binding,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty: match b.kind {
                    BindingKind::Uniform => wgpu::BufferBindingType::Uniform,
                    BindingKind::ReadOnly => wgpu::BufferBindingType::Storage { read_only: true },
                    BindingKind::ReadWrite => wgpu::BufferBindingType::Storage { read_only: false },
                },
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        })
        .collect()
}

/// A compute pipeline of `entry` in `module`, with its bind group layout from the shader's own
/// declarations (`bindings`): the step kernel's and the parity tests' probes alike.
pub(super) fn compute_pipeline(
    device: &wgpu::Device,
    module: &wgpu::ShaderModule,
    bindings: &[crate::reflect::Binding],
    entry: &str,
    label: &str,
) -> (wgpu::BindGroupLayout, wgpu::ComputePipeline) {
    let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some(&format!("quadcpg {label} bindings")),
        entries: &layout_entries(bindings),
    });
    let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(&format!("quadcpg {label} layout")),
        bind_group_layouts: &[Some(&layout)],
        immediate_size: 0,
    });
    let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(&format!("quadcpg {label}")),
        layout: Some(&pipeline_layout),
        module,
        entry_point: Some(entry),
        compilation_options: Default::default(),
        cache: None,
    });
    (layout, pipeline)
}

/// Encodes one compute pass of `pipeline` over `n` instances.
pub(super) fn dispatch(
    encoder: &mut wgpu::CommandEncoder,
    pipeline: &wgpu::ComputePipeline,
    bind_group: &wgpu::BindGroup,
    n: usize,
    label: &str,
) {
    let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
        label: Some(&format!("quadcpg {label}")),
        timestamp_writes: None,
    });
    pass.set_pipeline(pipeline);
    pass.set_bind_group(0, bind_group, &[]);
    pass.dispatch_workgroups((n as u32).div_ceil(WORKGROUP_SIZE), 1, 1);
}

/// Maps `buf` for reading once the queued work is done (`what` names the read in an error).
pub(super) fn wait_mapped(
    device: &wgpu::Device,
    buf: &wgpu::Buffer,
    what: &str,
) -> Result<(), BackendError> {
    let (tx, rx) = std::sync::mpsc::channel();
    buf.map_async(wgpu::MapMode::Read, .., move |r| {
        let _ = tx.send(r);
    });
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| device_error("waiting for the GPU", e))?;
    rx.recv()
        .map_err(|e| device_error(what, e))?
        .map_err(|e| device_error(what, e))
}

pub(super) fn unavailable(e: impl std::fmt::Display) -> BackendError {
    BackendError::Unavailable("GPU", e.to_string())
}

pub(super) fn device_error(what: &str, e: impl std::fmt::Display) -> BackendError {
    BackendError::Device(format!("{what}: {e}"))
}

/// `name (backend)`, e.g. `llvmpipe (LLVM 15.0.6, 256 bits) (Vulkan)`.
pub(super) fn describe(info: &wgpu::AdapterInfo) -> String {
    format!("{} ({:?})", info.name, info.backend)
}

/// Vulkan, Metal or DX12 (wgpu's primary backends; its OpenGL backend has no guaranteed
/// compute support and probes the display), unless `WGPU_BACKEND` names others.
pub(super) async fn request_adapter() -> Result<wgpu::Adapter, BackendError> {
    let mut desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
    desc.backends = wgpu::Backends::PRIMARY.with_env();
    let instance = wgpu::Instance::new(desc);
    instance
        .request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            ..Default::default()
        })
        .await
        .map_err(unavailable)
}

/// Whether a GPU adapter exists, and which (the description that `GpuBackend::adapter_info`
/// gives), or why not. Looked up once per process; cheap to call again.
pub fn probe_adapter() -> Result<String, String> {
    static PROBE: OnceLock<Result<String, String>> = OnceLock::new();
    PROBE
        .get_or_init(|| {
            pollster::block_on(request_adapter())
                .map(|a| describe(&a.get_info()))
                .map_err(|e| match e {
                    BackendError::Unavailable(_, m) => m,
                    e => e.to_string(),
                })
        })
        .clone()
}

/// The shader's runtime checks, from `QUADCPG_GPU_CHECKS` (a measuring knob, not a user setting;
/// `docs/src/performance.md`, "The GPU backend"):
/// - unset or `no-loop-bounding` (the default): naga's bounds checks, without the loop counters
///   naga adds to every loop. Every loop of the step ends by construction (the terrain walks
///   advance an index to the terrain's count; the step loop counts to the dispatch's steps), so
///   the counters only cost time: 10–14% on lavapipe, bitwise the same results;
/// - `checked`: naga's defaults, bounds checks and loop bounding;
/// - `unchecked`: neither. 40% faster on lavapipe but its results differ (one more crossing in
///   256 random-terrain episodes), so some access relies on the bounds checks: not used.
pub(super) fn runtime_checks() -> Result<Option<wgpu::ShaderRuntimeChecks>, BackendError> {
    let v = std::env::var("QUADCPG_GPU_CHECKS").unwrap_or_default();
    match v.as_str() {
        "checked" => Ok(None),
        "" | "no-loop-bounding" => {
            let mut c = wgpu::ShaderRuntimeChecks::checked();
            c.force_loop_bounding = false;
            Ok(Some(c))
        }
        "unchecked" => Ok(Some(wgpu::ShaderRuntimeChecks::unchecked())),
        other => Err(BackendError::BadInput(format!(
            "QUADCPG_GPU_CHECKS={other}: expected checked, no-loop-bounding or unchecked"
        ))),
    }
}
