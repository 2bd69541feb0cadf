//! A batch on the device: buffers, the chunks it is cut into (resident, each one dispatch wide),
//! their rounds of dispatches and their read-back; the loop budget of software adapters.

use super::GpuBackend;
use super::device::{describe, device_error, dispatch, wait_mapped};
use crate::layout::{RunParams, STATUS_LOOP_CUT, uniform_bytes};
use crate::reflect::BindingKind;
use engine::{
    BackendError, Disturbance, EpisodeResult, EpisodeSetup, Gains, InstanceParams, Metrics,
    ModelConsts, NeuralState, State,
};
use terrains::{TerrainHeader, TerrainSet, Vertex};
use wgpu::util::DeviceExt;

impl GpuBackend {
    pub(super) fn storage(&self, label: &str, bytes: &[u8], writable: bool) -> wgpu::Buffer {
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

    pub(super) fn uniform(&self, label: &str, bytes: &[u8]) -> wgpu::Buffer {
        self.device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: bytes,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            })
    }

    /// The whole terrain set on the device, if it fits one binding (else each chunk uploads the
    /// terrains it uses).
    pub(super) fn global_terrain(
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
    pub(super) fn chunk_ranges(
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

    pub(super) fn fits<T>(&self, items: &[T]) -> bool {
        (std::mem::size_of_val(items) as u64) <= self.max_binding_bytes
    }

    pub(super) fn upload_chunk(
        &self,
        model: &ModelConsts,
        terrains: &TerrainSet,
        global: Option<&(wgpu::Buffer, wgpu::Buffer)>,
        setups: &[EpisodeSetup],
        metrics: Option<&[Metrics]>,
    ) -> Result<Chunk, BackendError> {
        self.upload_chunk_with(
            model,
            terrains,
            global,
            setups,
            metrics,
            (&self.facts.bindings, &self.bind_layout),
            None,
        )
    }

    /// [`Self::upload_chunk`] for a pipeline of other bindings; `probe` is the buffer bound to a
    /// `probe` variable (the per-stage parity tests'). `metrics`: where each episode's metrics
    /// stand (`None`: fresh).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn upload_chunk_with(
        &self,
        model: &ModelConsts,
        terrains: &TerrainSet,
        global: Option<&(wgpu::Buffer, wgpu::Buffer)>,
        setups: &[EpisodeSetup],
        metrics: Option<&[Metrics]>,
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
        let metrics: Vec<Metrics> = match metrics {
            Some(m) => m.to_vec(),
            None => setups.iter().map(EpisodeSetup::fresh_metrics).collect(),
        };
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

    /// Queues `steps` steps of every instance of each chunk, each in dispatches of at most its
    /// own steps per dispatch: a round of dispatches, one per chunk with steps left, per queue
    /// submission. A chunk's dispatches are the same whichever chunks share its rounds.
    pub(super) fn advance(&self, chunks: &[(&Chunk, u32)], steps: u32) {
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
    pub(super) fn read_back(&self, chunk: &Chunk) -> Result<Vec<EpisodeResult>, BackendError> {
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

impl GpuBackend {
    /// Steps the resident chunks `steps` steps and appends each one's results to its batch's.
    pub(super) fn finish(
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

/// One dispatchable slice of a batch, resident on the device.
pub(super) struct Chunk {
    pub(super) n: usize,
    pub(super) run_buf: wgpu::Buffer,
    pub(super) bind_group: wgpu::BindGroup,
    /// States, neural states, metrics.
    pub(super) outputs: [wgpu::Buffer; 3],
    pub(super) sizes: [u64; 3],
    pub(super) readback: wgpu::Buffer,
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
pub(super) fn max_in_window(points: &[Vertex], w: f32) -> u64 {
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
pub(super) fn instances_per_binding(bytes: u64) -> usize {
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
pub(super) fn pack_points(set: &TerrainSet, used: &[u32]) -> (Vec<TerrainHeader>, Vec<Vertex>) {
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
