//! However a run is cut into dispatches — by instances (device buffer and dispatch limits), by
//! steps (the per-dispatch step cap), by terrain uploads (a terrain set larger than a binding)
//! or into a trace's snapshots — the results are bitwise those of one dispatch; and a run
//! repeated on one device is bitwise the same (no atomics, no shared memory in the step).

mod common;

use common::{Draw, gpu_or_skip, model_consts, random_setup};
use engine::{Backend, EpisodeResult};
use terrains::TerrainSet;

fn setups_on_many_terrains(n: usize) -> (TerrainSet, Vec<engine::EpisodeSetup>) {
    let set = common::terrain_set(30);
    let c = model_consts();
    let mut d = Draw::new(11);
    let setups = (0..n)
        .map(|_| random_setup(&c, &set, &mut d, 0.004))
        .collect();
    (set, setups)
}

fn same(a: &[EpisodeResult], b: &[EpisodeResult]) {
    assert_eq!(a.len(), b.len());
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert_eq!(
            bytemuck::bytes_of(&x.state),
            bytemuck::bytes_of(&y.state),
            "instance {i}: state"
        );
        assert_eq!(
            bytemuck::bytes_of(&x.neural),
            bytemuck::bytes_of(&y.neural),
            "instance {i}: neural"
        );
        assert_eq!(
            bytemuck::bytes_of(&x.metrics),
            bytemuck::bytes_of(&y.metrics),
            "instance {i}: metrics"
        );
    }
}

#[test]
fn split_batches_steps_and_terrain_uploads_give_bitwise_the_same_results() {
    let Some(mut gpu) = gpu_or_skip() else {
        return;
    };
    let c = model_consts();
    let (set, setups) = setups_on_many_terrains(150);
    let steps = 300;
    let whole = gpu.run(&c, &set, &setups, steps).unwrap();
    let again = gpu.run(&c, &set, &setups, steps).unwrap();
    same(&whole, &again);

    let mut split = gpu_or_skip().unwrap();
    split.set_max_instances_per_dispatch(64);
    split.set_max_steps_per_dispatch(37);
    same(&whole, &split.run(&c, &set, &setups, steps).unwrap());

    // A binding too small for the whole terrain set: each dispatch uploads its own terrains.
    let mut small = gpu_or_skip().unwrap();
    let terrain_bytes = std::mem::size_of_val(&set.vertices[..]) as u64;
    small.set_max_binding_bytes(terrain_bytes / 2);
    assert!(small.max_instances_per_dispatch() < setups.len());
    same(&whole, &small.run(&c, &set, &setups, steps).unwrap());
}

#[test]
fn a_trace_ends_where_the_run_does() {
    let Some(mut gpu) = gpu_or_skip() else {
        return;
    };
    let c = model_consts();
    let (set, setups) = setups_on_many_terrains(4);
    let steps = 250;
    let run = gpu.run(&c, &set, &setups[..1], steps).unwrap();
    let trace = gpu.trace(&c, &set, &setups[0], steps, 40).unwrap();
    same(&run, &trace[trace.len() - 1..]);
    let ran: Vec<u32> = trace.iter().map(|r| r.state.steps).collect();
    let frozen = trace[trace.len() - 1].state.status & engine::state::STATUS_FROZEN != 0;
    if !frozen {
        assert_eq!(
            ran,
            [40, 80, 120, 160, 200, 240, 250],
            "snapshots after 40, 80, ..., 240 and 250 steps"
        );
    }
    // Every step observed: the same end, and one snapshot per step taken.
    let each = gpu.trace(&c, &set, &setups[0], steps, 1).unwrap();
    same(&run, &each[each.len() - 1..]);
    assert!(
        each.windows(2)
            .all(|w| w[1].state.steps == w[0].state.steps + 1)
            || frozen
    );
    // The CPU's trace is the CPU's run, bit for bit.
    let mut cpu = engine::CpuBackend::with_threads(1).unwrap();
    let cpu_run = cpu.run(&c, &set, &setups[..1], steps).unwrap();
    let cpu_trace = cpu.trace(&c, &set, &setups[0], steps, 40).unwrap();
    assert_eq!(cpu_trace.last(), cpu_run.first());
}

#[test]
fn an_empty_batch_and_a_bad_terrain_index_are_handled() {
    let Some(mut gpu) = gpu_or_skip() else {
        return;
    };
    let c = model_consts();
    let (set, mut setups) = setups_on_many_terrains(3);
    assert!(gpu.run(&c, &set, &[], 100).unwrap().is_empty());
    setups[1].params.terrain = set.len() as u32;
    let e = gpu.run(&c, &set, &setups, 10).unwrap_err();
    assert!(matches!(e, engine::BackendError::BadInput(_)), "{e}");
    assert_eq!(gpu.name(), "gpu");
    assert!(gpu.adapter().ends_with(')'), "{}", gpu.adapter());
}

#[test]
fn batches_stepped_in_shared_rounds_are_bitwise_each_batch_run_alone() {
    let Some(mut gpu) = gpu_or_skip() else {
        return;
    };
    // Three batches on three models (a heavier trunk, a softer ground) and two terrain sets, of
    // 40, 7 and 90 instances: a randomised campaign's many small batches.
    let mut heavy = engine::Model::default();
    heavy.trunk.mass *= 1.2;
    let mut soft = engine::Model::default();
    soft.contact.stiffness *= 0.5;
    let models = [
        model_consts(),
        engine::ModelConsts::from_model(&heavy),
        engine::ModelConsts::from_model(&soft),
    ];
    let (set_a, setups_a) = setups_on_many_terrains(137);
    let set_b = common::terrain_set(3);
    let mut d = Draw::new(5);
    let setups_b: Vec<_> = (0..7)
        .map(|_| random_setup(&models[1], &set_b, &mut d, 0.004))
        .collect();
    let runs = [
        engine::BatchRun {
            model: &models[0],
            terrains: &set_a,
            setups: &setups_a[..40],
            metrics: None,
        },
        engine::BatchRun {
            model: &models[1],
            terrains: &set_b,
            setups: &setups_b,
            metrics: None,
        },
        engine::BatchRun {
            model: &models[2],
            terrains: &set_a,
            setups: &setups_a[40..130],
            metrics: None,
        },
    ];
    let steps = 300;
    let alone: Vec<_> = runs
        .iter()
        .map(|r| gpu.run(r.model, r.terrains, r.setups, steps).unwrap())
        .collect();
    let together = gpu.run_batches(&runs, steps).unwrap();
    assert_eq!(together.len(), 3);
    for (a, t) in alone.iter().zip(&together) {
        same(a, t);
    }
    // Fewer instances resident at a time, and fewer steps per dispatch: the rounds and the
    // flushes fall elsewhere, the results do not move.
    let mut small = gpu_or_skip().unwrap();
    small.set_max_instances_per_dispatch(50);
    small.set_max_steps_per_dispatch(37);
    let split = small.run_batches(&runs, steps).unwrap();
    for (a, t) in alone.iter().zip(&split) {
        same(a, t);
    }
}

/// A run continued in pieces, each from where the last left its states, neural states and
/// metrics, on the GPU and on the CPU alike.
fn in_pieces(
    backend: &mut dyn Backend,
    c: &engine::ModelConsts,
    set: &TerrainSet,
    setups: &[engine::EpisodeSetup],
    pieces: &[u32],
) -> Vec<EpisodeResult> {
    let mut now: Vec<engine::EpisodeSetup> = setups.to_vec();
    let mut metrics: Vec<engine::Metrics> = setups
        .iter()
        .map(engine::EpisodeSetup::fresh_metrics)
        .collect();
    let mut last = Vec::new();
    for &steps in pieces {
        last = backend
            .run_continuing(c, set, &now, &metrics, steps)
            .unwrap();
        for ((s, m), r) in now.iter_mut().zip(&mut metrics).zip(&last) {
            s.state = r.state;
            s.neural = r.neural;
            *m = r.metrics;
        }
    }
    last
}

#[test]
fn a_run_continued_in_pieces_is_bitwise_one_run() {
    let c = model_consts();
    let (set, setups) = setups_on_many_terrains(40);
    let pieces = [1, 120, 79, 100];
    let mut cpu = engine::CpuBackend::new();
    let whole = cpu.run(&c, &set, &setups, 300).unwrap();
    same(&whole, &in_pieces(&mut cpu, &c, &set, &setups, &pieces));
    let Some(mut gpu) = gpu_or_skip() else {
        return;
    };
    let whole = gpu.run(&c, &set, &setups, 300).unwrap();
    same(&whole, &in_pieces(&mut gpu, &c, &set, &setups, &pieces));
    // Metrics of the wrong length are refused, not read past.
    let e = gpu
        .run_continuing(&c, &set, &setups, &[setups[0].fresh_metrics()], 1)
        .unwrap_err();
    assert!(e.to_string().contains("1 metrics for 40 setups"), "{e}");
}
