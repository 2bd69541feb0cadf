//! The command line's inputs: [`engine::inputs`] under the flags' names, and the backend. Every
//! failure is bad input naming the file, field or flag; nothing here writes anything.

use std::path::Path;

use engine::inputs::{self as input, DtOverride};
use engine::terrains::{BatchTerrains, TerrainSet};
use engine::{Backend, CpuBackend, EpisodeSetup, Gains, InstanceParams, Model, ModelConsts, State};

use crate::args::BackendChoice;
use crate::error::{CliResult, bad, one_line};
use crate::output::note;
use engine::starts::Start;

/// The model: the built-in one or `--model FILE`, with `--dt` overriding `sim.dt` (see
/// [`input::load_model`]).
pub fn load_model(path: Option<&Path>, dt: Option<f32>) -> CliResult<Model> {
    let dt = dt.map(|dt| DtOverride { what: "--dt", dt });
    Ok(input::load_model("--model", path, dt)?)
}

/// The gain table: Table 1 or `--gains FILE` (JSON if it ends in `.json`, else TOML).
pub fn load_gains(path: Option<&Path>) -> CliResult<Gains> {
    Ok(input::load_gains("--gains", path)?)
}

/// `--reflexes LIST` as reflex bits.
pub fn parse_reflex_flag(list: &str) -> CliResult<u32> {
    Ok(input::reflexes("--reflexes", list)?)
}

/// `--init-state FILE` (see [`input::load_init_state`]).
pub fn load_init_state(path: &Path, model: &Model) -> CliResult<State> {
    Ok(input::load_init_state("--init-state", path, model)?)
}

/// The terrains of a batch (see [`BatchTerrains`]).
pub type Terrains = BatchTerrains;

/// Builds the terrains for `n` instances from `--terrain SPEC` (given with `flag`).
pub fn build_terrains(flag: &str, spec: &str, n: usize, model: &Model) -> CliResult<Terrains> {
    Ok(input::terrains(flag, spec, n, model)?)
}

/// `--backend` as the library's choice.
fn choice(c: BackendChoice) -> kernels::choice::BackendChoice {
    match c {
        BackendChoice::Cpu => kernels::choice::BackendChoice::Cpu,
        BackendChoice::Gpu => kernels::choice::BackendChoice::Gpu,
        BackendChoice::Auto => kernels::choice::BackendChoice::Auto,
    }
}

fn start_error(e: kernels::choice::StartError) -> crate::error::CliError {
    match e {
        kernels::choice::StartError::NoAdapter(_) => bad(e.message("--backend gpu")),
        kernels::choice::StartError::Device(e) => {
            anyhow::Error::new(e).context("starting the backend").into()
        }
    }
}

/// Checks `--backend` ([`kernels::choice::check`]): `gpu` needs a GPU adapter (bad input when
/// there is none); `cpu` and `auto` always pass.
pub fn check_backend(c: BackendChoice) -> CliResult<()> {
    kernels::choice::check(choice(c)).map_err(start_error)
}

/// The backend to run on, once every input is checked, and how many CPU threads it uses
/// ([`kernels::choice::start`]): `auto`'s fallback to the CPU is said in one line on stderr.
pub fn start_backend(
    c: BackendChoice,
    threads: Option<u64>,
) -> CliResult<(Box<dyn Backend>, usize)> {
    let s = kernels::choice::start(choice(c), threads.map(|n| n as usize), auto_simd()?)
        .map_err(start_error)?;
    if let Some(n) = &s.note {
        note(&one_line(n));
    }
    Ok((s.backend, s.threads))
}

/// The CPU backend on `threads` threads (default: all cores) stepping `lanes` instances side by
/// side; returns it with its thread count.
pub fn start_cpu(threads: Option<u64>, lanes: engine::LaneWidth) -> CliResult<(CpuBackend, usize)> {
    kernels::choice::start_cpu(threads.map(|n| n as usize), lanes)
        .map_err(|e| anyhow::Error::new(e).into())
}

/// `--simd auto`'s path (see [`input::auto_lane_width`]).
pub fn auto_simd() -> CliResult<engine::LaneWidth> {
    Ok(input::auto_lane_width()?)
}

/// Parses `--simd`: `auto`, `none` (the scalar path), or `sse2`, `avx2`, `avx512` that this CPU
/// runs.
pub fn parse_simd(text: &str) -> CliResult<engine::LaneWidth> {
    Ok(input::lane_width("--simd", text)?)
}

/// round(duration / dt) steps of `--duration`, at least one, fitting a u32.
pub fn steps_for(duration: f32, dt: f32) -> CliResult<u32> {
    Ok(input::steps_for("--duration", duration, dt)?)
}

/// The disturbances of `--friction`, `--payload` and `--push DV[@T]`, parsed (checked against the
/// model and the duration by [`engine::disturbance::DisturbanceSpec::check`]).
pub fn parse_disturbances(
    friction: Option<f32>,
    payload: Option<f32>,
    push: Option<&str>,
) -> CliResult<engine::disturbance::DisturbanceSpec> {
    Ok(input::disturbances(friction, payload, push, "--push")?)
}

/// The episode setups of a batch: instance i standing at `starts[i]` on its terrain, with the
/// shared parameters and gains; `init` replaces every instance's mechanical state.
pub fn build_setups(
    c: &ModelConsts,
    terrains: &Terrains,
    set: &TerrainSet,
    base: InstanceParams,
    gains: Gains,
    starts: &[Start],
    init: Option<&State>,
) -> Vec<EpisodeSetup> {
    let mut setups = engine::episode::standing_setups(c, set, base, gains, starts, |i| {
        terrains.index_of(i) as u32
    });
    if let Some(state) = init {
        for setup in &mut setups {
            setup.state = *state;
        }
    }
    setups
}
