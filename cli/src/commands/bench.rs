//! `quadcpg bench`: throughput of a backend on a batch of the default robot with the CPG
//! controller and every reflex.

use std::time::Instant;

use engine::controller::REFLEX_ALL;
use engine::{Backend, ControllerKind, InstanceParams, Model, ModelConsts};
use serde::Serialize;

use crate::args::BackendChoice;
use crate::args::BenchArgs;
use crate::error::CliResult;
use crate::error::bad;
use crate::inputs::{
    build_setups, build_terrains, check_backend, load_gains, parse_simd, start_backend, start_cpu,
};
use crate::output::{print_json, print_stdout};
use engine::starts::instance_starts;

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
    /// Instances stepped side by side (CPU backend; 1 = the scalar path).
    #[serde(skip_serializing_if = "Option::is_none")]
    lanes: Option<usize>,
    /// The CPU backend's instruction set (`none` for the scalar path).
    #[serde(skip_serializing_if = "Option::is_none")]
    simd: Option<&'static str>,
    terrain: &'a str,
    seed: u64,
    /// The gain table's file (`null`: Table 1) …
    gains: Option<String>,
    /// … and whether it schedules its gains (a `[schedule]` or a `[blend]`).
    scheduled: bool,
    /// How the CPU path was chosen: `--simd` (named), `QUADCPG_SIMD`, or `measurement` (with
    /// each lane path's timing).
    #[serde(skip_serializing_if = "Option::is_none")]
    simd_pick: Option<SimdPick>,
    /// With `--compare`: the scalar path timed on the same batch in the same sitting.
    #[serde(skip_serializing_if = "Option::is_none")]
    compare: Option<Compare>,
}

/// `--simd auto`'s choice (see `engine::simd_pick`).
#[derive(Serialize)]
struct SimdPick {
    by: &'static str,
    picked: &'static str,
    /// s, the calibration's wall time (0 when not measured here).
    calibration_s: f64,
    /// Each lane path's fastest round, one thread (empty unless picked by measurement).
    timings: Vec<PathTimingOut>,
}

#[derive(Serialize)]
struct PathTimingOut {
    simd: &'static str,
    best_s: f64,
    instance_steps_per_s: f64,
}

impl SimdPick {
    /// What `--simd TEXT` chose: the named path, or `auto`'s pick and how it was made.
    fn of(text: &str, width: engine::LaneWidth) -> Self {
        if text.trim() != "auto" {
            return Self {
                by: "--simd",
                picked: width.name(),
                calibration_s: 0.0,
                timings: Vec::new(),
            };
        }
        if matches!(engine::simd_pick::simd_from_env(), Ok(Some(_))) {
            return Self {
                by: engine::simd_pick::SIMD_ENV,
                picked: width.name(),
                calibration_s: 0.0,
                timings: Vec::new(),
            };
        }
        let cal = engine::simd_pick::calibration();
        Self {
            by: cal.by.name(),
            picked: cal.picked.name(),
            calibration_s: cal.wall_s,
            timings: cal
                .timings
                .iter()
                .map(|t| PathTimingOut {
                    simd: t.simd.name(),
                    best_s: t.best_s,
                    instance_steps_per_s: t.instance_steps_per_s,
                })
                .collect(),
        }
    }
}

/// The scalar path beside the lanes (`bench --compare`).
#[derive(Serialize)]
struct Compare {
    scalar_wall_s: f64,
    scalar_instance_steps_per_s: f64,
    /// Lanes over scalar, instance-steps/s.
    lanes_vs_scalar: f64,
    /// Every instance's final state, neural state and metrics bitwise equal on both paths.
    identical: bool,
}

/// Times one run of `setups` (after an untimed warm-up); returns the results and the wall time.
fn timed(
    backend: &mut dyn Backend,
    c: &ModelConsts,
    set: &terrains::TerrainSet,
    setups: &[engine::EpisodeSetup],
    steps: u32,
) -> CliResult<(Vec<engine::EpisodeResult>, f64)> {
    let warm = &setups[..setups.len().min(WARMUP_BATCH)];
    backend
        .run(c, set, warm, steps.min(WARMUP_STEPS))
        .map_err(anyhow::Error::new)?;
    let t0 = Instant::now();
    let results = backend
        .run(c, set, setups, steps)
        .map_err(anyhow::Error::new)?;
    let wall_s = t0.elapsed().as_secs_f64();
    std::hint::black_box(&results);
    Ok((results, wall_s))
}

/// The words of one episode's result, for the bitwise comparison.
fn result_words(r: &engine::EpisodeResult) -> Vec<u8> {
    let mut v = bytemuck::bytes_of(&r.state).to_vec();
    v.extend_from_slice(bytemuck::bytes_of(&r.neural));
    v.extend_from_slice(bytemuck::bytes_of(&r.metrics));
    v
}

/// Runs `bench`.
pub fn run(a: &BenchArgs) -> CliResult<()> {
    check_backend(a.device.backend)?;
    let n = a.batch as usize;
    let steps = a.steps as u32;
    let model = Model::default();
    let terrains = build_terrains("--terrain", &a.terrain, n, &model)?;
    let c = ModelConsts::from_model(&model);
    let set = terrains.pack();
    let base = InstanceParams {
        terrain: 0,
        controller: ControllerKind::Cpg as u32,
        flags: 0,
        reflexes: REFLEX_ALL,
    };
    let starts = instance_starts(a.seed, n);
    let gains = load_gains(a.gains.as_deref())?;
    let scheduled = engine::schedule::flags_for(0, &gains) != 0;
    let setups = build_setups(&c, &terrains, &set, base, gains, &starts, None);

    let cpu_only = a.simd.trim() != "auto" || a.compare;
    if cpu_only && a.device.backend != BackendChoice::Cpu {
        return Err(bad(format!(
            "{}: applies to the CPU backend; add --backend cpu",
            if a.compare { "--compare" } else { "--simd" }
        )));
    }
    let lanes = parse_simd(&a.simd)?;
    let (mut backend, threads, cpu_path): (Box<dyn Backend>, usize, Option<engine::LaneWidth>) =
        if a.device.backend == BackendChoice::Cpu {
            let (cpu, threads) = start_cpu(a.device.threads, lanes)?;
            (Box::new(cpu), threads, Some(lanes))
        } else {
            let (b, threads) = start_backend(a.device.backend, a.device.threads)?;
            (b, threads, None)
        };
    // With --compare the scalar path runs first, then the lanes, in the same sitting.
    let compare_scalar = if a.compare {
        let (mut scalar, _) = start_cpu(a.device.threads, engine::LaneWidth::Scalar)?;
        Some(timed(&mut scalar, &c, &set, &setups, steps)?)
    } else {
        None
    };
    let (results, wall_s) = timed(backend.as_mut(), &c, &set, &setups, steps)?;

    let taken: u64 = results.iter().map(|r| u64::from(r.state.steps)).sum();
    let frozen = results
        .iter()
        .filter(|r| r.state.status & engine::state::STATUS_FROZEN != 0)
        .count();
    let rate = taken as f64 / wall_s.max(1e-9);
    let compare = compare_scalar.map(|(sr, sw)| {
        let s_taken: u64 = sr.iter().map(|r| u64::from(r.state.steps)).sum();
        let s_rate = s_taken as f64 / sw.max(1e-9);
        Compare {
            scalar_wall_s: sw,
            scalar_instance_steps_per_s: s_rate,
            lanes_vs_scalar: rate / s_rate.max(1e-9),
            identical: sr.len() == results.len()
                && sr
                    .iter()
                    .zip(&results)
                    .all(|(x, y)| result_words(x) == result_words(y)),
        }
    });
    let out = BenchOut {
        backend: backend.name(),
        adapter: backend.adapter(),
        batch: n,
        steps,
        wall_s,
        instance_steps_per_s: rate,
        instance_steps: taken,
        frozen,
        threads,
        lanes: cpu_path.map(|p| p.lanes()),
        simd: cpu_path.map(|p| p.name()),
        simd_pick: cpu_path.map(|p| SimdPick::of(&a.simd, p)),
        terrain: terrains.name(),
        seed: a.seed,
        gains: a.gains.as_ref().map(|p| p.display().to_string()),
        scheduled,
        compare,
    };
    if a.json {
        return print_json(&out);
    }
    let table = match (&out.gains, out.scheduled) {
        (None, _) => String::new(),
        (Some(f), true) => format!(" with {f} (scheduled)"),
        (Some(f), false) => format!(" with {f}"),
    };
    let mut text = format!(
        "{} ({}): {} instances x {} steps on {}{table} in {:.3} s = {:.3e} instance-steps/s\n",
        out.backend,
        out.adapter,
        out.batch,
        out.steps,
        out.terrain,
        out.wall_s,
        out.instance_steps_per_s
    );
    if let Some(pick) = out.simd_pick.as_ref().filter(|p| !p.timings.is_empty()) {
        let each: Vec<String> = pick
            .timings
            .iter()
            .map(|t| format!("{} {:.3e}", t.simd, t.instance_steps_per_s))
            .collect();
        text.push_str(&format!(
            "--simd auto picked {} by measurement ({:.0} ms, one thread: {} instance-steps/s)\n",
            pick.picked,
            pick.calibration_s * 1e3,
            each.join(", ")
        ));
    }
    if let Some(cmp) = &out.compare {
        text.push_str(&format!(
            "scalar path, same batch, same sitting: {:.3} s = {:.3e} instance-steps/s; lanes/scalar = {:.2}; results {}\n",
            cmp.scalar_wall_s,
            cmp.scalar_instance_steps_per_s,
            cmp.lanes_vs_scalar,
            if cmp.identical {
                "bitwise identical"
            } else {
                "DIFFER"
            }
        ));
    }
    print_stdout(&text)
}
