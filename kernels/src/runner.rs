//! The host side of the step kernel: adapter and device, buffers, dispatches, readback.

use std::sync::OnceLock;

use engine::backend::{BatchRun, check_batches, check_setups, run_as_one_batch};
use engine::{
    Backend, BackendError, Disturbance, EpisodeResult, EpisodeSetup, Gains, InstanceParams,
    Metrics, ModelConsts, NeuralState, State,
};
use terrains::{TerrainHeader, TerrainSet, Vertex};
use wgpu::util::DeviceExt;

use crate::layout::{RunParams, STATUS_LOOP_CUT, uniform_bytes};
use crate::reflect::{BindingKind, ShaderFacts, shader_facts};
use crate::{ENTRY_POINT, WORKGROUP_SIZE, shader_source};

/// Steps per dispatch unless set otherwise: short enough that no dispatch runs for long.
const DEFAULT_MAX_STEPS_PER_DISPATCH: u32 = 2000;

/// Mesa's llvmpipe (lavapipe) ends every loop of an invocation, silently, once the invocation
/// has run this many loop iterations in all (back-edges of every loop, nested or not).
const SOFTWARE_LOOP_LIMIT: u64 = 65535;

/// The bind group layout of `bindings` (compute stage, whole buffers).
fn layout_entries(bindings: &[crate::reflect::Binding]) -> Vec<wgpu::BindGroupLayoutEntry> {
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
fn compute_pipeline(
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
fn dispatch(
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
fn wait_mapped(device: &wgpu::Device, buf: &wgpu::Buffer, what: &str) -> Result<(), BackendError> {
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

fn unavailable(e: impl std::fmt::Display) -> BackendError {
    BackendError::Unavailable("GPU", e.to_string())
}

fn device_error(what: &str, e: impl std::fmt::Display) -> BackendError {
    BackendError::Device(format!("{what}: {e}"))
}

/// `name (backend)`, e.g. `llvmpipe (LLVM 15.0.6, 256 bits) (Vulkan)`.
fn describe(info: &wgpu::AdapterInfo) -> String {
    format!("{} ({:?})", info.name, info.backend)
}

/// Vulkan, Metal or DX12 (wgpu's primary backends; its OpenGL backend has no guaranteed
/// compute support and probes the display), unless `WGPU_BACKEND` names others.
async fn request_adapter() -> Result<wgpu::Adapter, BackendError> {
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

/// Whether a GPU adapter exists, and which (the description [`GpuBackend::adapter`] gives), or
/// why not. Looked up once per process; cheap to call again.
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

    fn storage(&self, label: &str, bytes: &[u8], writable: bool) -> wgpu::Buffer {
        let mut usage = wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST;
        if writable {
            usage |= wgpu::BufferUsages::COPY_SRC;
        }
        // A binding may not be empty.
        let padded;
        let contents = if bytes.is_empty() {
            padded = [0u8; 16];
            &padded[..]
        } else {
            bytes
        };
        self.device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents,
                usage,
            })
    }

    fn uniform(&self, label: &str, bytes: &[u8]) -> wgpu::Buffer {
        self.device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: bytes,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            })
    }

    /// The whole terrain set on the device, if it fits one binding (else each chunk uploads the
    /// terrains it uses).
    fn global_terrain(
        &self,
        terrains: &TerrainSet,
    ) -> Result<Option<(wgpu::Buffer, wgpu::Buffer)>, BackendError> {
        let all: Vec<u32> = (0..terrains.len() as u32).collect();
        let (headers, points) = pack_points(terrains, &all);
        if self.fits(&headers) && self.fits(&points) {
            Ok(Some((
                self.storage("terrain headers", bytemuck::cast_slice(&headers), false),
                self.storage("terrain points", bytemuck::cast_slice(&points), false),
            )))
        } else {
            Ok(None)
        }
    }

    /// The batch cut into dispatches: at most `max_instances_per_dispatch` instances each and,
    /// when the terrain set is not on the device as a whole, few enough distinct terrains that
    /// each dispatch's own terrain upload fits one binding.
    fn chunk_ranges(
        &self,
        terrains: &TerrainSet,
        setups: &[EpisodeSetup],
        global_terrain: bool,
    ) -> Result<Vec<std::ops::Range<usize>>, BackendError> {
        let max = self.max_instances_per_dispatch;
        if global_terrain {
            return Ok((0..setups.len())
                .step_by(max)
                .map(|a| a..(a + max).min(setups.len()))
                .collect());
        }
        let point = std::mem::size_of::<Vertex>() as u64;
        let header = std::mem::size_of::<TerrainHeader>() as u64;
        let mut ranges = Vec::new();
        let mut start = 0;
        let mut used = std::collections::HashSet::new();
        let (mut points, mut headers) = (0u64, 0u64);
        for (i, s) in setups.iter().enumerate() {
            let t = s.params.terrain as usize;
            let cost =
                point * (terrains.vertices_of(t).len() + terrains.corners_of(t).len()) as u64;
            if cost > self.max_binding_bytes {
                return Err(BackendError::BadInput(format!(
                    "instance {i}: terrain {t} takes {cost} bytes, more than the device's \
                     {}-byte storage binding",
                    self.max_binding_bytes
                )));
            }
            let new = !used.contains(&t);
            let full = i - start == max
                || (new
                    && (points + cost > self.max_binding_bytes
                        || headers + header > self.max_binding_bytes));
            if full {
                ranges.push(start..i);
                start = i;
                used.clear();
                (points, headers) = (0, 0);
            }
            if used.insert(t) {
                points += cost;
                headers += header;
            }
        }
        if start < setups.len() {
            ranges.push(start..setups.len());
        }
        Ok(ranges)
    }

    fn fits<T>(&self, items: &[T]) -> bool {
        (std::mem::size_of_val(items) as u64) <= self.max_binding_bytes
    }

    fn upload_chunk(
        &self,
        model: &ModelConsts,
        terrains: &TerrainSet,
        global: Option<&(wgpu::Buffer, wgpu::Buffer)>,
        setups: &[EpisodeSetup],
    ) -> Result<Chunk, BackendError> {
        self.upload_chunk_with(
            model,
            terrains,
            global,
            setups,
            (&self.facts.bindings, &self.bind_layout),
            None,
        )
    }

    /// [`Self::upload_chunk`] for a pipeline of other bindings; `probe` is the buffer bound to a
    /// `probe` variable (the per-stage parity tests').
    fn upload_chunk_with(
        &self,
        model: &ModelConsts,
        terrains: &TerrainSet,
        global: Option<&(wgpu::Buffer, wgpu::Buffer)>,
        setups: &[EpisodeSetup],
        (bindings, layout): (&[crate::reflect::Binding], &wgpu::BindGroupLayout),
        probe: Option<&wgpu::Buffer>,
    ) -> Result<Chunk, BackendError> {
        let n = setups.len();
        let mut params: Vec<InstanceParams> = setups.iter().map(|s| s.params).collect();
        let local;
        let (headers, points) = match global {
            Some((h, p)) => (h, p),
            None => {
                // Only this chunk's terrains, renumbered.
                let mut used: Vec<u32> = params.iter().map(|p| p.terrain).collect();
                used.sort_unstable();
                used.dedup();
                for p in &mut params {
                    p.terrain = used.binary_search(&p.terrain).unwrap_or(0) as u32;
                }
                let (h, v) = pack_points(terrains, &used);
                if !self.fits(&h) || !self.fits(&v) {
                    return Err(BackendError::BadInput(format!(
                        "the terrains of {n} instances take {} bytes, more than the device's \
                         {}-byte storage binding",
                        std::mem::size_of_val(&v[..]),
                        self.max_binding_bytes
                    )));
                }
                local = (
                    self.storage("terrain headers", bytemuck::cast_slice(&h), false),
                    self.storage("terrain points", bytemuck::cast_slice(&v), false),
                );
                (&local.0, &local.1)
            }
        };
        let gains: Vec<Gains> = setups.iter().map(|s| s.gains).collect();
        let disturbances: Vec<Disturbance> = setups.iter().map(|s| s.disturbance).collect();
        let states: Vec<State> = setups.iter().map(|s| s.state).collect();
        let neural: Vec<NeuralState> = setups.iter().map(|s| s.neural).collect();
        let metrics: Vec<Metrics> = setups.iter().map(EpisodeSetup::fresh_metrics).collect();
        let model_buf = self.uniform("model", &uniform_bytes(model));
        let run_buf = self.uniform("run", &uniform_bytes(&RunParams::default()));
        let params_buf = self.storage("params", bytemuck::cast_slice(&params), false);
        let gains_buf = self.storage("gains", bytemuck::cast_slice(&gains), false);
        let disturbances_buf =
            self.storage("disturbances", bytemuck::cast_slice(&disturbances), false);
        let states_buf = self.storage("states", bytemuck::cast_slice(&states), true);
        let neural_buf = self.storage("neural", bytemuck::cast_slice(&neural), true);
        let metrics_buf = self.storage("metrics", bytemuck::cast_slice(&metrics), true);
        // Each buffer bound to the shader variable of its name, at the shader's binding number.
        let buffer_of = |name: &str| -> Option<(&wgpu::Buffer, BindingKind)> {
            Some(match name {
                "c" => (&model_buf, BindingKind::Uniform),
                "run" => (&run_buf, BindingKind::Uniform),
                "params" => (&params_buf, BindingKind::ReadOnly),
                "gains" => (&gains_buf, BindingKind::ReadOnly),
                "disturbances" => (&disturbances_buf, BindingKind::ReadOnly),
                "states" => (&states_buf, BindingKind::ReadWrite),
                "neurals" => (&neural_buf, BindingKind::ReadWrite),
                "metrics" => (&metrics_buf, BindingKind::ReadWrite),
                "terrain_headers" => (headers, BindingKind::ReadOnly),
                "terrain_points" => (points, BindingKind::ReadOnly),
                "probe" => (probe?, BindingKind::ReadWrite),
                _ => return None,
            })
        };
        let mut entries = Vec::with_capacity(bindings.len());
        for b in bindings {
            let (buffer, kind) = buffer_of(&b.name).ok_or_else(|| {
                BackendError::Device(format!(
                    "the step shader binds {:?} (binding {}), which the runner does not supply",
                    b.name, b.binding
                ))
            })?;
            if kind != b.kind {
                return Err(BackendError::Device(format!(
                    "the step shader declares {:?} as {:?}; the runner supplies {kind:?}",
                    b.name, b.kind
                )));
            }
            entries.push(wgpu::BindGroupEntry {
                binding: b.binding,
                resource: buffer.as_entire_binding(),
            });
        }
        let bind_group = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("quadcpg step"),
            layout,
            entries: &entries,
        });
        let sizes = [
            std::mem::size_of_val(&states[..]) as u64,
            std::mem::size_of_val(&neural[..]) as u64,
            std::mem::size_of_val(&metrics[..]) as u64,
        ];
        let readback = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size: sizes.iter().sum::<u64>().max(16),
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Ok(Chunk {
            n,
            run_buf,
            bind_group,
            outputs: [states_buf, neural_buf, metrics_buf],
            sizes,
            readback,
        })
    }

    /// Runs the test-only entry point `entry` of `source` (the step shader, [`shader_source`],
    /// with WGSL appended that declares `@group(0) @binding(9) var<storage, read_write> probe:
    /// array<f32>`) once per instance, and returns `probe`: `words` values per instance. The
    /// per-stage parity tests call the shader's stage functions this way, on the inputs of
    /// `setups`.
    #[doc(hidden)]
    #[allow(clippy::too_many_arguments)]
    pub fn probe(
        &mut self,
        source: &str,
        entry: &str,
        words: usize,
        model: &ModelConsts,
        terrains: &TerrainSet,
        setups: &[EpisodeSetup],
    ) -> Result<Vec<f32>, BackendError> {
        check_setups(terrains, setups)?;
        let source = source.to_string();
        let facts = shader_facts(&source, ENTRY_POINT)
            .map_err(|e| BackendError::BadInput(format!("the probe shader: {e}")))?;
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let module = self
            .device
            .create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("quadcpg probe"),
                source: wgpu::ShaderSource::Wgsl(source.into()),
            });
        let (layout, pipeline) =
            compute_pipeline(&self.device, &module, &facts.bindings, entry, "probe");
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(device_error("compiling the probe kernel", e));
        }
        let bytes = (setups.len() * words * 4).max(16) as u64;
        let probe = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("probe"),
            size: bytes,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let global = self.global_terrain(terrains)?;
        let chunk = self.upload_chunk_with(
            model,
            terrains,
            global.as_ref(),
            setups,
            (&facts.bindings, &layout),
            Some(&probe),
        )?;
        let run = RunParams {
            count: setups.len() as u32,
            steps: 1,
            _pad: [0; 2],
        };
        self.queue
            .write_buffer(&chunk.run_buf, 0, bytemuck::bytes_of(&run));
        let readback = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("probe readback"),
            size: bytes,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("quadcpg probe"),
            });
        dispatch(
            &mut encoder,
            &pipeline,
            &chunk.bind_group,
            setups.len(),
            "probe",
        );
        encoder.copy_buffer_to_buffer(&probe, 0, &readback, 0, bytes);
        self.queue.submit([encoder.finish()]);
        wait_mapped(&self.device, &readback, "reading the probe back")?;
        let view = readback
            .get_mapped_range(..)
            .map_err(|e| device_error("reading the probe back", e))?;
        let bytes: &[u8] = &view;
        Ok(bytemuck::cast_slice(&bytes[..setups.len() * words * 4]).to_vec())
    }

    /// Queues `steps` steps of every instance of each chunk, each in dispatches of at most its
    /// own steps per dispatch: a round of dispatches, one per chunk with steps left, per queue
    /// submission. A chunk's dispatches are the same whichever chunks share its rounds.
    fn advance(&self, chunks: &[(&Chunk, u32)], steps: u32) {
        let mut left: Vec<u32> = chunks
            .iter()
            .map(|(c, _)| if c.n == 0 { 0 } else { steps })
            .collect();
        while left.iter().any(|&l| l > 0) {
            let mut encoder = self
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("quadcpg steps"),
                });
            for ((chunk, per_dispatch), left) in chunks.iter().zip(&mut left) {
                if *left == 0 {
                    continue;
                }
                let s = (*left).min(*per_dispatch);
                let run = RunParams {
                    count: chunk.n as u32,
                    steps: s,
                    _pad: [0; 2],
                };
                // Applied before the next submission, after the previous ones.
                self.queue
                    .write_buffer(&chunk.run_buf, 0, bytemuck::bytes_of(&run));
                dispatch(
                    &mut encoder,
                    &self.pipeline,
                    &chunk.bind_group,
                    chunk.n,
                    "steps",
                );
                *left -= s;
            }
            self.queue.submit([encoder.finish()]);
        }
    }

    /// Copies the chunk's states, neural states and metrics back.
    fn read_back(&self, chunk: &Chunk) -> Result<Vec<EpisodeResult>, BackendError> {
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("quadcpg readback"),
            });
        let mut at = 0;
        for (buf, &size) in chunk.outputs.iter().zip(&chunk.sizes) {
            encoder.copy_buffer_to_buffer(buf, 0, &chunk.readback, at, size);
            at += size;
        }
        self.queue.submit([encoder.finish()]);
        wait_mapped(&self.device, &chunk.readback, "reading results back")?;
        let out: Vec<EpisodeResult> = {
            let view = chunk
                .readback
                .get_mapped_range(..)
                .map_err(|e| device_error("reading results back", e))?;
            let bytes: &[u8] = &view;
            let [s, n, _] = chunk.sizes.map(|x| x as usize);
            let states: &[State] = bytemuck::cast_slice(&bytes[..s]);
            let neural: &[NeuralState] = bytemuck::cast_slice(&bytes[s..s + n]);
            let metrics: &[Metrics] =
                bytemuck::cast_slice(&bytes[s + n..s + n + chunk.sizes[2] as usize]);
            (0..chunk.n)
                .map(|i| EpisodeResult {
                    state: states[i],
                    neural: neural[i],
                    metrics: metrics[i],
                })
                .collect()
        };
        chunk.readback.unmap();
        if let Some(i) = out
            .iter()
            .position(|r| r.state.status & STATUS_LOOP_CUT != 0)
        {
            return Err(BackendError::Device(format!(
                "{}: the device ended a loop of the step kernel early (instance {i} of a \
                 dispatch, after {} steps): its loop-iteration budget per dispatch was \
                 underestimated; lower the steps per dispatch",
                describe(&self.info),
                out[i].state.steps
            )));
        }
        Ok(out)
    }
}

/// One dispatchable slice of a batch, resident on the device.
struct Chunk {
    n: usize,
    run_buf: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    /// States, neural states, metrics.
    outputs: [wgpu::Buffer; 3],
    sizes: [u64; 3],
    readback: wgpu::Buffer,
}

/// An upper bound on one step's loop iterations on the terrains of `set`: the fixed loops (`fixed`,
/// counted from the shader's IR by [`crate::reflect`]), and
/// for each of the 12 circle queries (feet, knees, trunk corners) a binary search over the
/// vertices plus a scan of the vertices within the circle's reach, and for each of the 4 shank
/// queries a binary search over the corners plus a scan of the corners within the shank's reach.
pub(crate) fn loop_iterations_per_step(fixed: u64, c: &ModelConsts, set: &TerrainSet) -> u64 {
    let bits = |n: usize| u64::from(usize::BITS - n.leading_zeros());
    let circle_reach = 2.0 * c.foot_radius.max(c.knee_radius);
    let shank_reach = c.thigh_length + c.shank_length + 2.0 * c.shank_radius;
    let mut worst = 0;
    for t in 0..set.len() {
        let v = set.vertices_of(t);
        let k = set.corners_of(t);
        let circle = bits(v.len()) + 2 + max_in_window(v, circle_reach);
        let shank = bits(k.len()) + 1 + max_in_window(k, shank_reach);
        worst = worst.max(12 * circle + 4 * shank);
    }
    fixed + worst
}

/// The most points (sorted by x) with x in any closed window of width `w`.
fn max_in_window(points: &[Vertex], w: f32) -> u64 {
    let mut best = 0;
    let mut lo = 0;
    for hi in 0..points.len() {
        while points[hi].x - points[lo].x > w {
            lo += 1;
        }
        best = best.max(hi + 1 - lo);
    }
    best as u64
}

/// How many instances' structs fit one storage binding of `bytes` (at least 1).
fn instances_per_binding(bytes: u64) -> usize {
    use std::mem::size_of;
    let largest = size_of::<State>()
        .max(size_of::<NeuralState>())
        .max(size_of::<Metrics>())
        .max(size_of::<Gains>())
        .max(size_of::<InstanceParams>());
    ((bytes / largest as u64) as usize).max(1)
}

/// Headers and points (vertices, then corners) of the terrains `used`, in that order, with
/// offsets into the one points array (see `bindings.wgsl`).
fn pack_points(set: &TerrainSet, used: &[u32]) -> (Vec<TerrainHeader>, Vec<Vertex>) {
    let mut headers = Vec::with_capacity(used.len());
    let mut vertices: Vec<Vertex> = Vec::new();
    let mut corners: Vec<Vertex> = Vec::new();
    for &t in used {
        let t = t as usize;
        let v = set.vertices_of(t);
        let c = set.corners_of(t);
        headers.push(TerrainHeader {
            vertex_offset: vertices.len() as u32,
            vertex_count: v.len() as u32,
            corner_offset: corners.len() as u32,
            corner_count: c.len() as u32,
            goal_x: set.goal_x(t),
            _pad: [0.0; 3],
        });
        vertices.extend_from_slice(v);
        corners.extend_from_slice(c);
    }
    let nv = vertices.len() as u32;
    for h in &mut headers {
        h.corner_offset += nv;
    }
    vertices.extend_from_slice(&corners);
    (headers, vertices)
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
        let chunk = self.upload_chunk(model, terrains, global.as_ref(), setups)?;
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

    fn run(
        &mut self,
        model: &ModelConsts,
        terrains: &TerrainSet,
        setups: &[EpisodeSetup],
        steps: u32,
    ) -> Result<Vec<EpisodeResult>, BackendError> {
        run_as_one_batch(self, model, terrains, setups, steps)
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
                let chunk =
                    self.upload_chunk(b.model, b.terrains, global.as_ref(), &b.setups[range])?;
                resident.push((k, chunk, per_dispatch));
            }
            globals.push(global);
        }
        self.finish(&mut resident, steps, &mut out)?;
        Ok(out)
    }
}

impl GpuBackend {
    /// Steps the resident chunks `steps` steps and appends each one's results to its batch's.
    fn finish(
        &self,
        resident: &mut Vec<(usize, Chunk, u32)>,
        steps: u32,
        out: &mut [Vec<EpisodeResult>],
    ) -> Result<(), BackendError> {
        let chunks: Vec<(&Chunk, u32)> = resident.iter().map(|(_, c, p)| (c, *p)).collect();
        self.advance(&chunks, steps);
        for (k, chunk, _) in resident.drain(..) {
            out[k].extend(self.read_back(&chunk)?);
        }
        Ok(())
    }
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
fn runtime_checks() -> Result<Option<wgpu::ShaderRuntimeChecks>, BackendError> {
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
