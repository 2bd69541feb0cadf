//! The host side of the step kernel: [`GpuBackend`], its settings and its [`Backend`] face.
//! `device` opens the adapter and compiles the pipeline, `chunks` uploads a batch in dispatchable
//! chunks, steps and reads them back, `probe` runs the stage-parity tests' entry point.

mod chunks;
mod device;
mod probe;

use engine::backend::{BatchRun, check_batches, check_setups};
use engine::{Backend, BackendError, EpisodeResult, EpisodeSetup, ModelConsts};
use terrains::TerrainSet;

use crate::reflect::{ShaderFacts, shader_facts};
use crate::{ENTRY_POINT, WORKGROUP_SIZE, shader_source};

use chunks::{Chunk, instances_per_binding, loop_iterations_per_step};
use device::{
    compute_pipeline, describe, device_error, request_adapter, runtime_checks, unavailable,
};

pub use device::probe_adapter;

/// Steps per dispatch unless set otherwise: short enough that no dispatch runs for long.
const DEFAULT_MAX_STEPS_PER_DISPATCH: u32 = 2000;

/// Mesa's llvmpipe (lavapipe) ends every loop of an invocation, silently, once the invocation
/// has run this many loop iterations in all (back-edges of every loop, nested or not).
const SOFTWARE_LOOP_LIMIT: u64 = 65535;

/// The GPU backend: the step kernel compiled for one wgpu device.
pub struct GpuBackend {
    device: wgpu::Device,
    queue: wgpu::Queue,
    pipeline: wgpu::ComputePipeline,
    bind_layout: wgpu::BindGroupLayout,
    info: wgpu::AdapterInfo,
    /// The shader's facts, read from its IR: bindings, loop iterations per step.
    facts: ShaderFacts,
    /// A software (CPU) adapter, whose compiler may cap an invocation's loop iterations.
    loop_limited: bool,
    max_instances_per_dispatch: usize,
    max_binding_bytes: u64,
    max_steps_per_dispatch: u32,
}

impl GpuBackend {
    /// Opens the first high-performance adapter wgpu finds (`WGPU_BACKEND`, `WGPU_ADAPTER_NAME`
    /// and the other wgpu environment variables apply) and compiles the step kernel for it.
    /// [`BackendError::Unavailable`] when there is no adapter.
    pub fn new() -> Result<Self, BackendError> {
        pollster::block_on(Self::new_async())
    }

    async fn new_async() -> Result<Self, BackendError> {
        let adapter = request_adapter().await?;
        let info = adapter.get_info();
        let limits = adapter.limits();
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("quadcpg"),
                required_features: wgpu::Features::empty(),
                required_limits: limits.clone(),
                ..Default::default()
            })
            .await
            .map_err(|e| unavailable(format!("{}: cannot open a device: {e}", describe(&info))))?;

        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let desc = wgpu::ShaderModuleDescriptor {
            label: Some("quadcpg step"),
            source: wgpu::ShaderSource::Wgsl(shader_source().into()),
        };
        let module = match runtime_checks()? {
            None => device.create_shader_module(desc),
            // SAFETY: without loop bounding, every loop of the shader still ends (see
            // `runtime_checks`); `unchecked` (no bounds checks either) only on request, for
            // measuring.
            Some(checks) => unsafe { device.create_shader_module_trusted(desc, checks) },
        };
        // The bind group layout from the shader's own declarations.
        let facts = shader_facts(&shader_source(), ENTRY_POINT)
            .map_err(|e| BackendError::Device(format!("the step shader: {e}")))?;
        let (bind_layout, pipeline) =
            compute_pipeline(&device, &module, &facts.bindings, ENTRY_POINT, "step");
        if let Some(e) = scope.pop().await {
            return Err(device_error("compiling the step kernel", e));
        }

        let max_binding_bytes = limits
            .max_storage_buffer_binding_size
            .min(limits.max_buffer_size);
        let max_dispatch_instances =
            limits.max_compute_workgroups_per_dimension as usize * WORKGROUP_SIZE as usize;
        let loop_limited = info.device_type == wgpu::DeviceType::Cpu;
        Ok(Self {
            device,
            queue,
            pipeline,
            bind_layout,
            facts,
            loop_limited,
            info,
            max_instances_per_dispatch: instances_per_binding(max_binding_bytes)
                .min(max_dispatch_instances),
            max_binding_bytes,
            max_steps_per_dispatch: DEFAULT_MAX_STEPS_PER_DISPATCH,
        })
    }

    /// Whether the adapter is a software rasteriser on the CPU (Mesa's llvmpipe, say).
    pub fn is_software(&self) -> bool {
        self.info.device_type == wgpu::DeviceType::Cpu
    }

    /// The adapter's wgpu description.
    pub fn adapter_info(&self) -> &wgpu::AdapterInfo {
        &self.info
    }

    /// Instances per dispatch: the most that the device's storage-buffer and dispatch limits
    /// allow. Larger batches run as several dispatches.
    pub fn max_instances_per_dispatch(&self) -> usize {
        self.max_instances_per_dispatch
    }

    /// Lowers (never raises) the instances per dispatch (at least 1): for tests of batch
    /// splitting, or to bound memory.
    pub fn set_max_instances_per_dispatch(&mut self, n: usize) {
        self.max_instances_per_dispatch = self.max_instances_per_dispatch.min(n.max(1));
    }

    /// The largest storage binding, in bytes, that the backend plans with: the device's limit.
    pub fn max_binding_bytes(&self) -> u64 {
        self.max_binding_bytes
    }

    /// Lowers (never raises) the storage binding size the backend plans with, and the instances
    /// per dispatch with it. A terrain set larger than it is uploaded per dispatch, each with
    /// only the terrains its instances use: for tests of that path, or to bound memory.
    pub fn set_max_binding_bytes(&mut self, bytes: u64) {
        self.max_binding_bytes = self.max_binding_bytes.min(bytes);
        self.set_max_instances_per_dispatch(instances_per_binding(self.max_binding_bytes));
    }

    /// Steps one dispatch takes at most (a longer run is several dispatches).
    pub fn max_steps_per_dispatch(&self) -> u32 {
        self.max_steps_per_dispatch
    }

    /// Whether dispatches are kept under a software adapter's loop limit (on by default for CPU
    /// adapters such as lavapipe). Off, a long dispatch there is cut short and `run` returns
    /// [`BackendError::Device`] rather than a wrong result: for testing that check.
    pub fn set_software_loop_budget(&mut self, on: bool) {
        self.loop_limited = on && self.info.device_type == wgpu::DeviceType::Cpu;
    }

    /// Steps per dispatch on `terrains` for `model`: [`Self::max_steps_per_dispatch`], and on a
    /// software adapter (lavapipe) few enough that no invocation reaches llvmpipe's loop limit,
    /// from a bound on one step's loop iterations on these terrains.
    pub fn steps_per_dispatch(&self, model: &ModelConsts, terrains: &TerrainSet) -> u32 {
        if !self.loop_limited {
            return self.max_steps_per_dispatch;
        }
        let per_step =
            loop_iterations_per_step(self.facts.fixed_loop_iterations_per_step, model, terrains);
        let budget = SOFTWARE_LOOP_LIMIT * 9 / 10;
        ((budget / per_step).max(1) as u32).min(self.max_steps_per_dispatch)
    }

    /// Sets the steps per dispatch (at least 1).
    pub fn set_max_steps_per_dispatch(&mut self, steps: u32) {
        self.max_steps_per_dispatch = steps.max(1);
    }
}

impl Backend for GpuBackend {
    fn name(&self) -> &'static str {
        "gpu"
    }

    fn adapter(&self) -> String {
        describe(&self.info)
    }

    fn capabilities(&self) -> engine::backend::Capabilities {
        engine::backend::Capabilities {
            bitwise_reference: false,
        }
    }

    fn trace(
        &mut self,
        model: &ModelConsts,
        terrains: &TerrainSet,
        setup: &EpisodeSetup,
        steps: u32,
        every: u32,
    ) -> Result<Vec<EpisodeResult>, BackendError> {
        // One instance on the device, read back at each snapshot.
        let setups = std::slice::from_ref(setup);
        check_setups(terrains, setups)?;
        let every = every.max(1);
        let global = self.global_terrain(terrains)?;
        let chunk = self.upload_chunk(model, terrains, global.as_ref(), setups, None)?;
        let per_dispatch = self.steps_per_dispatch(model, terrains);
        let mut out = Vec::new();
        let mut done = 0;
        while done < steps {
            let s = every.min(steps - done);
            self.advance(&[(&chunk, per_dispatch)], s);
            done += s;
            let snap = self.read_back(&chunk)?;
            let frozen = snap
                .iter()
                .any(|r| r.state.status & engine::state::STATUS_FROZEN != 0);
            out.extend(snap);
            if frozen {
                break;
            }
        }
        Ok(out)
    }

    /// Every batch's chunks resident on the device (up to `max_instances_per_dispatch`
    /// instances at a time), stepped in shared rounds of dispatches, then read back: many small
    /// batches (one per model of a randomised campaign) fill the device together instead of
    /// one after another. Bitwise each batch's [`Backend::run`].
    fn run_batches(
        &mut self,
        batches: &[BatchRun<'_>],
        steps: u32,
    ) -> Result<Vec<Vec<EpisodeResult>>, BackendError> {
        check_batches(batches)?;
        let mut out: Vec<Vec<EpisodeResult>> = batches
            .iter()
            .map(|b| Vec::with_capacity(b.setups.len()))
            .collect();
        // (batch, chunk, its steps per dispatch), and the terrain buffers they bind.
        let mut resident: Vec<(usize, Chunk, u32)> = Vec::new();
        let mut globals = Vec::new();
        let mut resident_n = 0;
        for (k, b) in batches.iter().enumerate() {
            let global = self.global_terrain(b.terrains)?;
            let per_dispatch = self.steps_per_dispatch(b.model, b.terrains);
            for range in self.chunk_ranges(b.terrains, b.setups, global.is_some())? {
                if resident_n + range.len() > self.max_instances_per_dispatch {
                    self.finish(&mut resident, steps, &mut out)?;
                    globals.clear();
                    resident_n = 0;
                }
                resident_n += range.len();
                let chunk = self.upload_chunk(
                    b.model,
                    b.terrains,
                    global.as_ref(),
                    &b.setups[range.clone()],
                    b.metrics.map(|m| &m[range]),
                )?;
                resident.push((k, chunk, per_dispatch));
            }
            globals.push(global);
        }
        self.finish(&mut resident, steps, &mut out)?;
        Ok(out)
    }
}
