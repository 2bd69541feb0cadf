//! Batch stepping: bitwise determinism whatever the thread count, and divergence isolation.

use engine::controller::REFLEX_ALL;
use engine::state::STATUS_DIVERGED;
use engine::terrains::{Profile, TerrainSet, random_profile};
use engine::{
    Backend, ControllerKind, CpuBackend, EpisodeResult, EpisodeSetup, Gains, InstanceParams, Model,
    ModelConsts,
};
use quadcpg_tests::TestRng;

fn mixed_batch(c: &ModelConsts, n: usize) -> (TerrainSet, Vec<EpisodeSetup>) {
    let mut profiles: Vec<Profile> = (0..4).map(|s| random_profile(s, 0.7)).collect();
    profiles.push(Profile::from_spec("course").unwrap());
    let set = TerrainSet::pack(&profiles);
    let mut rng = TestRng(99);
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
