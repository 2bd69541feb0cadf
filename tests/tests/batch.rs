//! Batch stepping: bitwise determinism whatever the thread count, divergence isolation, and the
//! episode's decision (success = crossed and still standing `sim.success_hold` s later).

use engine::controller::REFLEX_ALL;
use engine::state::{
    FLAG_STOP_WHEN_DECIDED, STATUS_CROSSED, STATUS_DIVERGED, STATUS_FELL, STATUS_FROZEN,
    STATUS_STOOD, STATUS_STOPPED,
};
use engine::step::check_status;
use engine::terrains::{Profile, TerrainSet, random_profile};
use engine::{
    Backend, ControllerKind, CpuBackend, Episode, EpisodeResult, EpisodeSetup, Gains,
    InstanceParams, Metrics, Model, ModelConsts, TerrainView,
};
use quadcpg_tests::TestRng;

fn mixed_batch(c: &ModelConsts, n: usize) -> (TerrainSet, Vec<EpisodeSetup>) {
    let mut profiles: Vec<Profile> = (0..4).map(|s| random_profile(s, 0.7)).collect();
    profiles.push(Profile::from_spec("course").unwrap());
    let set = TerrainSet::pack(&profiles);
    let mut rng = TestRng::new(99);
    let setups = (0..n)
        .map(|i| {
            let controller = if i % 3 == 0 {
                ControllerKind::Stand
            } else {
                ControllerKind::Cpg
            };
            let params = InstanceParams {
                terrain: (i % profiles.len()) as u32,
                controller: controller as u32,
                flags: 0,
                reflexes: REFLEX_ALL,
            };
            let gains = Gains {
                torque_gain: rng.uniform(0.8, 2.5),
                ..Gains::default()
            };
            EpisodeSetup::standing(
                c,
                &set,
                params,
                gains,
                rng.uniform(-0.05, 0.05),
                rng.uniform(0.0, 1.0),
            )
        })
        .collect();
    (set, setups)
}

fn bytes(results: &[EpisodeResult]) -> Vec<u8> {
    let mut out = Vec::new();
    for r in results {
        out.extend_from_slice(bytemuck::bytes_of(&r.state));
        out.extend_from_slice(bytemuck::bytes_of(&r.neural));
        out.extend_from_slice(bytemuck::bytes_of(&r.metrics));
    }
    out
}

#[test]
fn thread_count_determinism_one_and_two_threads_bitwise_identical() {
    let c = ModelConsts::from_model(&Model::default());
    let (set, setups) = mixed_batch(&c, 24);
    let one = CpuBackend::with_threads(1)
        .unwrap()
        .run(&c, &set, &setups, 3000)
        .unwrap();
    let two = CpuBackend::with_threads(2)
        .unwrap()
        .run(&c, &set, &setups, 3000)
        .unwrap();
    assert_eq!(one.len(), 24);
    assert!(
        one.iter().any(|r| r.metrics.distance.abs() > 0.01),
        "the batch moved"
    );
    assert_eq!(bytes(&one), bytes(&two));
}

#[test]
fn divergence_isolation_nan_instance_is_frozen_others_bitwise_unchanged() {
    let c = ModelConsts::from_model(&Model::default());
    let (set, setups) = mixed_batch(&c, 8);
    let mut poisoned = setups.clone();
    poisoned[3].state.q[0] = f32::NAN;
    poisoned[5].state.qd[4] = f32::INFINITY;
    let mut backend = CpuBackend::with_threads(2).unwrap();
    let clean = backend.run(&c, &set, &setups, 2000).unwrap();
    let dirty = backend.run(&c, &set, &poisoned, 2000).unwrap();
    for i in [3, 5] {
        assert_ne!(
            dirty[i].state.status & STATUS_DIVERGED,
            0,
            "instance {i} flagged diverged"
        );
        assert_eq!(dirty[i].state.steps, 0, "instance {i} frozen at once");
        assert_eq!(
            bytemuck::bytes_of(&dirty[i].state.slip),
            bytemuck::bytes_of(&poisoned[i].state.slip)
        );
    }
    for i in [0, 1, 2, 4, 6, 7] {
        assert_eq!(
            bytes(&clean[i..=i]),
            bytes(&dirty[i..=i]),
            "instance {i} unchanged"
        );
        assert_eq!(clean[i].state.status & STATUS_DIVERGED, 0);
    }
}

#[test]
fn blown_up_state_is_flagged_and_the_last_finite_state_kept() {
    // A velocity beyond the model's blow-up bound after a step marks the instance diverged; the
    // step's result is discarded, so the state stays the last sane one.
    let mut m = Model::default();
    m.sim.blowup = 50.0;
    let c = ModelConsts::from_model(&m);
    let (set, mut setups) = mixed_batch(&c, 2);
    setups[1].state.q[1] = 10.0; // high in the air, falling at 49.99 m/s: gravity tips it over
    setups[1].state.qd[1] = -49.99;
    let out = CpuBackend::new().run(&c, &set, &setups, 400).unwrap();
    assert_ne!(out[1].state.status & STATUS_DIVERGED, 0);
    assert_eq!(
        out[1].state.steps, 2,
        "frozen on the third step, whose result would exceed 50"
    );
    assert!(
        out[1]
            .state
            .qd
            .iter()
            .all(|v| v.is_finite() && v.abs() <= 50.0)
    );
    assert_eq!(out[0].state.status & STATUS_DIVERGED, 0);
}

fn walker_near_the_goal(c: &ModelConsts, set: &TerrainSet, flags: u32) -> EpisodeSetup {
    let params = InstanceParams {
        terrain: 0,
        controller: ControllerKind::Cpg as u32,
        flags,
        reflexes: REFLEX_ALL,
    };
    EpisodeSetup::standing(c, set, params, Gains::default(), 0.0, 0.0)
}

#[test]
fn an_episode_succeeds_when_it_stands_past_the_goal_and_stops_there_only_when_asked() {
    let c = ModelConsts::from_model(&Model::default());
    let set = TerrainSet::pack(&[Profile::from_spec("flat").unwrap()]);
    let setups = [
        walker_near_the_goal(&c, &set, 0),
        walker_near_the_goal(&c, &set, FLAG_STOP_WHEN_DECIDED),
    ];
    let steps = (8.0 / c.dt).round() as u32;
    let out = CpuBackend::new().run(&c, &set, &setups, steps).unwrap();
    let (full, stopped) = (&out[0], &out[1]);
    for r in [full, stopped] {
        assert_eq!(
            r.state.status & (STATUS_CROSSED | STATUS_STOOD | STATUS_FELL),
            STATUS_CROSSED | STATUS_STOOD,
            "status {:#x}",
            r.state.status
        );
    }
    // The same dynamics up to the decision: the same crossing time, bit for bit.
    assert_eq!(
        full.metrics.t_cross.to_bits(),
        stopped.metrics.t_cross.to_bits()
    );
    assert!(full.metrics.t_cross > 1.0 && full.metrics.t_cross < 5.5);
    // Stopped within one step of t_cross + success_hold; the other ran all its steps.
    assert_ne!(stopped.state.status & STATUS_STOPPED, 0);
    assert_eq!(full.state.status & STATUS_STOPPED, 0);
    let decided = full.metrics.t_cross + c.success_hold;
    assert!(
        (stopped.state.time - decided).abs() <= 1.01 * c.dt,
        "stopped at {} s, decided at {decided} s",
        stopped.state.time
    );
    assert_eq!(full.state.steps, steps);
    assert!(stopped.state.steps < steps);
    let e = Episode::from_metrics(&c, &stopped.state, &stopped.metrics);
    assert!(e.success && e.crossed && !e.fell);
}

#[test]
fn crossing_and_then_falling_within_the_hold_is_not_a_success() {
    let c = ModelConsts::from_model(&Model::default());
    let set = TerrainSet::pack(&[Profile::from_spec("flat").unwrap()]);
    let terrain = TerrainView::of(&set, 0);
    let params = walker_near_the_goal(&c, &set, FLAG_STOP_WHEN_DECIDED).params;
    let mut state = walker_near_the_goal(&c, &set, 0).state;
    let mut m = Metrics::new(state.q[0]);
    // Past the goal line at t = 1 s: crossed.
    state.q[0] = set.goal_x(0) + 0.01;
    state.time = 1.0;
    check_status(&c, terrain.goal_x, &params, &mut state, &mut m, true);
    assert_eq!(state.status, STATUS_CROSSED);
    assert_eq!(m.t_cross, 1.0);
    // Still up just before the hold ends: undecided.
    state.time = 1.0 + 0.99 * c.success_hold;
    check_status(&c, terrain.goal_x, &params, &mut state, &mut m, true);
    assert_eq!(state.status & (STATUS_STOOD | STATUS_FROZEN), 0);
    // The trunk pitches past the limit before the hold ends: a fall, never a success.
    state.q[2] = 1.1 * c.pitch_limit;
    check_status(&c, terrain.goal_x, &params, &mut state, &mut m, true);
    state.q[2] = 0.0;
    state.time = 1.0 + 2.0 * c.success_hold;
    check_status(&c, terrain.goal_x, &params, &mut state, &mut m, true);
    assert_eq!(state.status & STATUS_STOOD, 0, "status {:#x}", state.status);
    assert_ne!(state.status & STATUS_FELL, 0);
    let e = Episode::from_metrics(&c, &state, &m);
    assert!(e.crossed && e.fell && !e.success);
}

#[test]
fn batches_run_side_by_side_give_what_each_gives_alone() {
    // `Backend::run_batches` on the CPU spreads several batches, each with its own model and
    // terrains, over the threads; each batch's results are bitwise what `run` gives for it.
    use engine::{Backend, BatchRun, CpuBackend, EpisodeSetup};
    let mut stiff = engine::Model::default();
    stiff.hip_motor.damping *= 1.2;
    let models = [
        engine::ModelConsts::from_model(&engine::Model::default()),
        engine::ModelConsts::from_model(&stiff),
    ];
    let sets = [
        terrains::TerrainSet::pack(&[terrains::Profile::from_spec("step:0.03").unwrap()]),
        terrains::TerrainSet::pack(&[
            terrains::Profile::from_spec("flat").unwrap(),
            terrains::Profile::from_spec("bumps:0.03").unwrap(),
        ]),
    ];
    let params = |terrain| engine::InstanceParams {
        terrain,
        controller: engine::ControllerKind::Cpg as u32,
        flags: engine::state::FLAG_STOP_WHEN_DECIDED,
        reflexes: engine::controller::REFLEX_ALL,
    };
    let setups: Vec<Vec<EpisodeSetup>> = (0..5)
        .map(|b| {
            let (m, t) = (&models[b % 2], &sets[b % 2]);
            (0..(3 + 7 * b))
                .map(|i| {
                    let g = engine::Gains {
                        k_tsr: 6.0 + i as f32 * 0.3,
                        ..Default::default()
                    };
                    let terrain = (i % t.len()) as u32;
                    EpisodeSetup::standing(
                        m,
                        t,
                        params(terrain),
                        g,
                        0.01 * i as f32,
                        0.1 * b as f32,
                    )
                })
                .collect()
        })
        .collect();
    let runs: Vec<BatchRun> = setups
        .iter()
        .enumerate()
        .map(|(b, s)| BatchRun {
            model: &models[b % 2],
            terrains: &sets[b % 2],
            setups: s,
            metrics: None,
        })
        .collect();
    let steps = 6000;
    let together = CpuBackend::with_threads(2)
        .unwrap()
        .run_batches(&runs, steps)
        .unwrap();
    let mut one = CpuBackend::with_threads(1).unwrap();
    let mut falls = 0;
    for (b, r) in runs.iter().enumerate() {
        let alone = one.run(r.model, r.terrains, r.setups, steps).unwrap();
        assert_eq!(together[b], alone, "batch {b}");
        falls += alone
            .iter()
            .filter(|e| e.state.status & engine::state::STATUS_FELL != 0)
            .count();
    }
    // The models differ: the same set-ups on the other model end elsewhere.
    let swapped = one.run(&models[1], &sets[0], &setups[0], steps).unwrap();
    assert_ne!(swapped, together[0]);
    // Some episodes fall and stop early (measured: 20 of 85), so batches end unevenly.
    assert!(falls > 0);
}
