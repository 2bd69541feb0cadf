//! Whole runs on the GPU agree with the CPU backend: 1000 steps of standing and walking robots
//! (feet in contact throughout) stay within a stated bound, and over 256 instances on random
//! terrains the crossed and fell flags and the mean distance agree.
//!
//! Why bounds and not equality: one step agrees to a few ULP (`one_step_matches_cpu`), and over
//! many steps those differences are carried and amplified by the dynamics, most at contact
//! events (a foot touching down a step earlier or later). A standing robot is a stable system,
//! so its differences stay at the one-step level; a walking one is driven by oscillators that
//! phase-lock with the ground, so its differences grow but stay bounded over 1000 steps (0.5 s).
//! Over long runs on rough terrain single episodes can part ways (a marginal stumble resolves
//! one way on one device and the other way on the other), so that test compares outcomes over a
//! population: flags for ≥ 98% of instances, mean distance within 2%.

mod common;

use common::{gpu_or_skip, model_consts};
use engine::controller::REFLEX_ALL;
use engine::state::{
    FLAG_STOP_WHEN_DECIDED, STATUS_CROSSED, STATUS_FELL, STATUS_STOOD, STATUS_STOPPED,
};
use engine::{
    Backend, ControllerKind, CpuBackend, EpisodeSetup, Gains, InstanceParams, ModelConsts,
};
use terrains::{Profile, TerrainSet};

/// Bound on |gpu − cpu| of every coordinate after 1000 steps (m, rad): 100 times the largest
/// difference measured on lavapipe (1.0e-6), for devices whose `sin`/`cos` are coarser.
const POSITION_BOUND_1000: f32 = 1e-4;
/// Bound on |gpu − cpu| of every velocity after 1000 steps (m/s, rad/s): 100 times lavapipe's
/// 1.1e-5.
const VELOCITY_BOUND_1000: f32 = 1e-3;

#[test]
fn a_thousand_steps_of_standing_and_walking_robots_agree_with_the_cpu() {
    let Some(mut gpu) = gpu_or_skip() else {
        return;
    };
    let c = model_consts();
    let set = TerrainSet::pack(&[Profile::from_spec("flat").unwrap()]);
    let mut setups = Vec::new();
    for (k, controller) in [ControllerKind::Stand, ControllerKind::Cpg]
        .into_iter()
        .enumerate()
    {
        for j in 0..8 {
            let params = InstanceParams {
                terrain: 0,
                controller: controller as u32,
                flags: 0,
                reflexes: REFLEX_ALL,
            };
            let x = 0.01 * j as f32;
            let phase = (j as f32 + 0.5 * k as f32) / 8.0;
            setups.push(EpisodeSetup::standing(
                &c,
                &set,
                params,
                Gains::default(),
                x,
                phase,
            ));
        }
    }
    let steps = 1000;
    let g = gpu.run(&c, &set, &setups, steps).unwrap();
    let r = CpuBackend::with_threads(1)
        .unwrap()
        .run(&c, &set, &setups, steps)
        .unwrap();
    let (mut dq, mut dqd) = (0f32, 0f32);
    for (i, (a, b)) in g.iter().zip(&r).enumerate() {
        assert_eq!(a.state.status, b.state.status, "instance {i}: status");
        assert_eq!(a.state.steps, steps, "instance {i} ran every step");
        assert_ne!(b.state.contacts & 0xF, 0, "instance {i}: a foot is down");
        for j in 0..a.state.q.len() {
            let e = (a.state.q[j] - b.state.q[j]).abs();
            assert!(
                e <= POSITION_BOUND_1000,
                "instance {i}: q[{j}] gpu {} cpu {}",
                a.state.q[j],
                b.state.q[j]
            );
            dq = dq.max(e);
            let e = (a.state.qd[j] - b.state.qd[j]).abs();
            assert!(
                e <= VELOCITY_BOUND_1000,
                "instance {i}: qd[{j}] gpu {} cpu {}",
                a.state.qd[j],
                b.state.qd[j]
            );
            dqd = dqd.max(e);
        }
    }
    eprintln!(
        "after {steps} steps: max |Δq| {dq:.2e} (bound {POSITION_BOUND_1000}), max |Δq̇| {dqd:.2e} \
         (bound {VELOCITY_BOUND_1000})"
    );
}

#[test]
fn on_256_random_terrains_the_outcomes_agree_with_the_cpu() {
    let Some(mut gpu) = gpu_or_skip() else {
        return;
    };
    // A short success hold, so that within the run some stand past the goal and, under
    // FLAG_STOP_WHEN_DECIDED (every other instance), stop there.
    let c = ModelConsts {
        success_hold: 0.3,
        ..model_consts()
    };
    let n = 256;
    let profiles: Vec<Profile> = (0..n)
        .map(|i| terrains::random_profile(1000 + i as u64, (i % 8) as f32 / 7.0))
        .collect();
    let set = TerrainSet::pack(&profiles);
    // Start each robot between 0.1 and 0.9 m before its goal line, over or just after the last
    // feature, so that within the run some cross, some fall and some do neither.
    let setups: Vec<EpisodeSetup> = (0..n)
        .map(|i| {
            let params = InstanceParams {
                terrain: i as u32,
                controller: ControllerKind::Cpg as u32,
                flags: if i % 2 == 0 {
                    FLAG_STOP_WHEN_DECIDED
                } else {
                    0
                },
                reflexes: REFLEX_ALL,
            };
            let back = 0.1 + 0.8 * ((i * 37) % n) as f32 / n as f32;
            let x = set.goal_x(i) - back;
            EpisodeSetup::standing(&c, &set, params, Gains::default(), x, (i % 4) as f32 / 4.0)
        })
        .collect();
    let steps = 2400;
    let g = gpu.run(&c, &set, &setups, steps).unwrap();
    let r = CpuBackend::new().run(&c, &set, &setups, steps).unwrap();
    let flag = |s: u32| s & (STATUS_CROSSED | STATUS_FELL | STATUS_STOOD | STATUS_STOPPED);
    let agree = g
        .iter()
        .zip(&r)
        .filter(|(a, b)| flag(a.state.status) == flag(b.state.status))
        .count();
    let crossed = r
        .iter()
        .filter(|e| e.state.status & STATUS_CROSSED != 0)
        .count();
    let fell = r
        .iter()
        .filter(|e| e.state.status & STATUS_FELL != 0)
        .count();
    let mean = |v: &[engine::EpisodeResult]| {
        v.iter().map(|e| e.metrics.distance as f64).sum::<f64>() / v.len() as f64
    };
    let (dg, dc) = (mean(&g), mean(&r));
    eprintln!(
        "{n} instances, {steps} steps: flags agree for {agree}; on the CPU {crossed} crossed, \
         {fell} fell; mean distance gpu {dg:.4} m, cpu {dc:.4} m"
    );
    let stopped = r
        .iter()
        .filter(|e| e.state.status & STATUS_STOPPED != 0)
        .count();
    eprintln!("{stopped} stood past the goal and stopped");
    assert!(
        crossed > 0 && crossed < n && stopped > 0,
        "the population must mix outcomes"
    );
    assert!(
        r.iter()
            .all(|e| e.state.status & STATUS_STOPPED == 0 || e.state.status & STATUS_STOOD != 0),
        "only an instance that stood is stopped"
    );
    assert!(
        agree * 100 >= 98 * n,
        "crossed/fell flags agree for only {agree} of {n}"
    );
    assert!(
        (dg - dc).abs() <= 0.02 * dc.abs(),
        "mean distance gpu {dg} vs cpu {dc}"
    );
}

#[test]
fn a_dispatch_cut_short_by_a_software_loop_limit_is_an_error_not_a_result() {
    let Some(mut gpu) = gpu_or_skip() else {
        return;
    };
    if gpu.adapter_info().device_type != wgpu::DeviceType::Cpu {
        eprintln!("skipping: {} has no loop limit to hit", gpu.adapter());
        return;
    }
    let c = model_consts();
    let set = TerrainSet::pack(&[Profile::from_spec("bumps:0.03").unwrap()]);
    let params = InstanceParams {
        terrain: 0,
        controller: ControllerKind::Stand as u32,
        flags: 0,
        reflexes: 0,
    };
    let setups = [EpisodeSetup::standing(
        &c,
        &set,
        params,
        Gains::default(),
        0.0,
        0.0,
    )];
    gpu.set_software_loop_budget(false);
    let e = gpu.run(&c, &set, &setups, 2000).unwrap_err();
    assert!(e.to_string().contains("ended a loop"), "{e}");
    gpu.set_software_loop_budget(true);
    let r = gpu.run(&c, &set, &setups, 2000).unwrap();
    assert_eq!(r[0].state.steps, 2000);
}

#[test]
fn fig_4_entrainment_on_the_gpu_is_the_cpus() {
    // `experiment entrainment --backend gpu`: the GPU's own run of the held-trunk robot, read back
    // every 4 steps, gives the CPU's half periods and amplitudes (float rounding apart).
    let Some(mut gpu) = gpu_or_skip() else {
        return;
    };
    use optimizer::experiments::section3::entrainment;
    let (model, gains) = (engine::Model::default(), engine::Gains::default());
    let k = [0.0, 8.0, 24.0];
    let on_gpu = entrainment(&mut gpu, &model, &gains, &k, 10.0).unwrap();
    let on_cpu = entrainment(&mut engine::CpuBackend::new(), &model, &gains, &k, 10.0).unwrap();
    for (g, c) in on_gpu.iter().zip(&on_cpu) {
        let (hg, hc) = (g.half_period_s.unwrap(), c.half_period_s.unwrap());
        assert!(
            (hg - hc).abs() < 1e-3 * hc,
            "k_tsr {}: gpu {hg} s, cpu {hc} s",
            c.k_tsr
        );
        assert!(
            (g.amplitude_rad - c.amplitude_rad).abs() < 1e-3,
            "k_tsr {}: gpu {} rad, cpu {} rad",
            c.k_tsr,
            g.amplitude_rad,
            c.amplitude_rad
        );
    }
}

#[test]
fn under_flag_knee_falls_a_knee_landing_is_a_fall_on_the_gpu_at_the_cpus_time() {
    use engine::model::{NDOF, NLEGS, hip_index, knee_index};
    use engine::state::FLAG_KNEE_FALLS;
    let Some(mut gpu) = gpu_or_skip() else {
        return;
    };
    let c = model_consts();
    let set = TerrainSet::pack(&[Profile::from_spec("flat").unwrap()]);
    // Passive, knees folded far back, dropped from a few centimetres: the knees land first.
    let setups: Vec<EpisodeSetup> = [0, FLAG_KNEE_FALLS]
        .iter()
        .map(|&flags| {
            let params = InstanceParams {
                terrain: 0,
                controller: ControllerKind::None as u32,
                flags,
                reflexes: 0,
            };
            let mut s = EpisodeSetup::standing(&c, &set, params, Gains::default(), 0.0, 0.0);
            s.state.q = [0.0; NDOF];
            s.state.q[1] = 0.2;
            for i in 0..NLEGS {
                s.state.q[hip_index(i)] = 0.6;
                s.state.q[knee_index(i)] = 1.9;
            }
            s.state.qd = [0.0; NDOF];
            s
        })
        .collect();
    let steps = 1000;
    let g = gpu.run(&c, &set, &setups, steps).unwrap();
    let r = CpuBackend::new().run(&c, &set, &setups, steps).unwrap();
    assert_ne!(
        r[1].state.status & STATUS_FELL,
        0,
        "the flag: a knee landing is a fall"
    );
    assert!(
        r[0].state.status & STATUS_FELL == 0 || r[0].metrics.t_fall > r[1].metrics.t_fall,
        "without it the knees are no fall"
    );
    for (a, b) in g.iter().zip(&r) {
        assert_eq!(a.state.status & STATUS_FELL, b.state.status & STATUS_FELL);
    }
    let dt = (g[1].metrics.t_fall - r[1].metrics.t_fall).abs();
    assert!(
        dt <= 2.0 * c.dt,
        "fall at {} s on the GPU, {} s on the CPU",
        g[1].metrics.t_fall,
        r[1].metrics.t_fall
    );
}
