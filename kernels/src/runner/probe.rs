//! The stage-parity tests' entry: a test-only entry point of the step shader run once per
//! instance, its probe buffer read back.

use super::GpuBackend;
use super::device::{compute_pipeline, device_error, dispatch, wait_mapped};
use crate::ENTRY_POINT;
use crate::layout::RunParams;
use crate::reflect::shader_facts;
use engine::backend::check_setups;
use engine::{BackendError, EpisodeSetup, ModelConsts};
use terrains::TerrainSet;

impl GpuBackend {
    /// Runs the test-only entry point `entry` of `source` (the step shader, [`crate::shader_source`],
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
            None,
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
}
