//! `quadcpg bench`: throughput of a backend on a batch of the default robot with the CPG
//! controller and every reflex.

use std::time::Instant;

use engine::controller::REFLEX_ALL;
use engine::{ControllerKind, Gains, InstanceParams, Model, ModelConsts};
use serde::Serialize;

use crate::args::BenchArgs;
use crate::error::CliResult;
use crate::inputs::{build_setups, build_terrains, check_backend, start_backend};
use crate::output::{print_json, print_stdout};
use crate::rng::instance_starts;

/// Instances and steps of the untimed warm-up run.
const WARMUP_BATCH: usize = 64;
const WARMUP_STEPS: u32 = 20;

#[derive(Serialize)]
struct BenchOut<'a> {
    backend: &'static str,
    adapter: String,
    batch: usize,
    steps: u32,
    wall_s: f64,
    /// Instance-steps actually taken (instances that fall or diverge stop early) per second.
    instance_steps_per_s: f64,
    /// Instance-steps actually taken.
    instance_steps: u64,
    /// Instances that fell or diverged before the last step.
    frozen: usize,
    threads: usize,
    terrain: &'a str,
    seed: u64,
}

/// Runs `bench`.
pub fn run(a: &BenchArgs) -> CliResult<()> {
    check_backend(a.backend)?;
    let n = a.batch as usize;
    let steps = a.steps as u32;
    let terrains = build_terrains("--terrain", &a.terrain, n)?;
    let model = Model::default();
    let c = ModelConsts::from_model(&model);
    let set = terrains.pack();
    let base = InstanceParams {
        terrain: 0,
        controller: ControllerKind::Cpg as u32,
        flags: 0,
        reflexes: REFLEX_ALL,
    };
    let starts = instance_starts(a.seed, n);
    let setups = build_setups(&c, &terrains, &set, base, Gains::default(), &starts, None);

    let (mut backend, threads) = start_backend(a.backend, a.threads)?;
    let warm = &setups[..n.min(WARMUP_BATCH)];
    backend
        .run(&c, &set, warm, steps.min(WARMUP_STEPS))
        .map_err(anyhow::Error::new)?;
    let t0 = Instant::now();
    let results = backend
        .run(&c, &set, &setups, steps)
        .map_err(anyhow::Error::new)?;
    let wall_s = t0.elapsed().as_secs_f64();
    std::hint::black_box(&results);

    let taken: u64 = results.iter().map(|r| u64::from(r.state.steps)).sum();
    let frozen = results
        .iter()
        .filter(|r| r.state.status & engine::state::STATUS_FROZEN != 0)
        .count();
    let out = BenchOut {
        backend: backend.name(),
        adapter: backend.adapter(),
        batch: n,
        steps,
        wall_s,
        instance_steps_per_s: taken as f64 / wall_s.max(1e-9),
        instance_steps: taken,
        frozen,
        threads,
        terrain: terrains.name(),
        seed: a.seed,
    };
    if a.json {
        return print_json(&out);
    }
    print_stdout(&format!(
        "{} ({}): {} instances x {} steps on {} in {:.3} s = {:.3e} instance-steps/s\n",
        out.backend,
        out.adapter,
        out.batch,
        out.steps,
        out.terrain,
        out.wall_s,
        out.instance_steps_per_s
    ))
}
