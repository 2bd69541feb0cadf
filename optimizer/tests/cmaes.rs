//! CMA-ES against its classic benchmarks, its bounds and its determinism.

use optimizer::search::cmaes::{Bounds, CmaEs, CmaOptions, Ipop};

fn sphere(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum()
}

fn rosenbrock(x: &[f64]) -> f64 {
    x.windows(2)
        .map(|w| 100.0 * (w[1] - w[0] * w[0]).powi(2) + (1.0 - w[0]).powi(2))
        .sum()
}

/// Runs `opt` on `f` until the best value is below `target` or `budget` evaluations are spent;
/// returns (best value, evaluations used).
fn minimise(opt: &mut Ipop, f: fn(&[f64]) -> f64, target: f64, budget: u64) -> (f64, u64) {
    let mut best = f64::INFINITY;
    while opt.evaluations() < budget {
        let pop = opt.ask();
        let values: Vec<f64> = pop.iter().map(|x| f(x)).collect();
        best = values.iter().copied().fold(best, f64::min);
        opt.tell(&values).unwrap();
        if best < target {
            break;
        }
    }
    (best, opt.evaluations())
}

/// Budget: 3 000 evaluations (pycma needs about 1 600 with these settings).
#[test]
fn cma_es_reaches_1e_8_on_the_10d_sphere_within_3000_evaluations() {
    let mut opt = Ipop::new(&[1.0; 10], 0.5, None, CmaOptions::default(), 1, 0).unwrap();
    let (best, used) = minimise(&mut opt, sphere, 1e-8, 3000);
    assert!(best < 1e-8, "best {best:e} after {used} evaluations");
    assert!(used <= 3000, "{used}");
    eprintln!("sphere 10-D: {best:.3e} after {used} evaluations");
}

/// Budget: 20 000 evaluations with IPOP restarts (a single run with λ = 10 needs about 6 000–
/// 8 000 when it does not stall in the local minimum near x₁ = −1).
#[test]
fn cma_es_reaches_1e_6_on_the_10d_rosenbrock_within_20000_evaluations() {
    let mut opt = Ipop::new(&[0.0; 10], 0.5, None, CmaOptions::default(), 2, 9).unwrap();
    let (best, used) = minimise(&mut opt, rosenbrock, 1e-6, 20_000);
    assert!(best < 1e-6, "best {best:e} after {used} evaluations");
    eprintln!(
        "rosenbrock 10-D: {best:.3e} after {used} evaluations, {} restarts",
        opt.restarts
    );
}

#[test]
fn no_proposal_ever_leaves_the_bounds() {
    // The sphere's optimum (3, 3, ...) lies outside [-1, 1]^5: the search presses on the bounds.
    let bounds = Bounds {
        lo: vec![-1.0; 5],
        hi: vec![1.0; 5],
    };
    let f = |x: &[f64]| x.iter().map(|v| (v - 3.0).powi(2)).sum::<f64>();
    let mut opt = Ipop::new(&[0.9; 5], 2.0, Some(bounds), CmaOptions::default(), 3, 2).unwrap();
    let mut asked = 0usize;
    let mut best = f64::INFINITY;
    while opt.evaluations() < 3000 {
        let pop = opt.ask();
        for x in &pop {
            for &v in x {
                assert!(
                    (-1.0..=1.0).contains(&v),
                    "proposal {x:?} leaves the bounds"
                );
            }
        }
        asked += pop.len();
        let values: Vec<f64> = pop.iter().map(|x| f(x)).collect();
        best = values.iter().copied().fold(best, f64::min);
        opt.tell(&values).unwrap();
    }
    assert!(asked >= 3000);
    // The constrained optimum is the corner (1, ..., 1), value 5 · 4 = 20.
    assert!(best - 20.0 < 1e-6, "best {best}");
}

#[test]
fn the_same_seed_gives_the_same_sequence_and_a_restored_state_continues_it() {
    let run = |seed: u64, stop_at: Option<u64>| -> Vec<Vec<f64>> {
        let mut opt = CmaEs::new(&[0.5; 4], 0.3, None, CmaOptions::default(), seed).unwrap();
        let mut seen = Vec::new();
        for g in 0..30 {
            if stop_at == Some(g) {
                // Serialise and restore in the middle, as a checkpoint does.
                let json = serde_json::to_string(&opt).unwrap();
                opt = serde_json::from_str(&json).unwrap();
            }
            let pop = opt.ask();
            let values: Vec<f64> = pop.iter().map(|x| rosenbrock(x)).collect();
            opt.tell(&values).unwrap();
            seen.extend(pop);
        }
        seen
    };
    let a = run(7, None);
    let b = run(7, None);
    let c = run(7, Some(13));
    let d = run(8, None);
    assert_eq!(a, b, "same seed, same sequence");
    assert_eq!(a, c, "a state restored from JSON continues bit for bit");
    assert_ne!(a[0], d[0], "another seed, another sequence");
}

/// CMA-ES (one run, no restart; learning-rate adaptation on or off) for `generations` on the
/// 10-D sphere from `[3; 10]` with additive Gaussian noise of standard deviation `noise`;
/// returns the mean's distance to the optimum and η_m at the end (1 without adaptation).
fn noisy_sphere(lr_adapt: bool, noise: f64, seed: u64, generations: u32) -> (f64, f64) {
    let options = CmaOptions {
        lr_adapt,
        ..CmaOptions::default()
    };
    let mut cma = CmaEs::new(&[3.0; 10], 1.0, None, options, seed).unwrap();
    let mut rng = optimizer::search::rng::Stream::from_seed(seed ^ 0x5eed);
    for _ in 0..generations {
        let pop = cma.ask();
        let values: Vec<f64> = pop
            .iter()
            .map(|x| sphere(x) + noise * rng.normal())
            .collect();
        cma.tell(&values).unwrap();
    }
    let eta = cma.lra.as_ref().map_or(1.0, |l| l.eta_mean);
    (sphere(&cma.mean).sqrt(), eta)
}

/// What LRA-CMA-ES does on the sphere, as the reference implementation does it (CyberAgent's
/// `cmaes` 0.13.1, `CMA(lr_adapt=True)`, the same settings, seeds 1 and 2: η_m 0.048 and |m| 3–9e-3
/// after 300 noiseless generations; under noise 1, η_m 0.019 and |m| 0.09–0.16 after 600, against
/// plain CMA-ES's 0.69–0.73).
#[test]
fn learning_rate_adaptation_lowers_the_rates_under_noise_and_ends_nearer_a_noisy_optimum() {
    for seed in [1, 2] {
        // No noise: the mean's update is mostly sampling noise at n = 10, λ = 10, so η_m settles
        // low, but the run still converges (from |m| = 9.5), if more slowly than plain CMA-ES.
        let (d, eta_clean) = noisy_sphere(true, 0.0, seed, 300);
        let (d0, _) = noisy_sphere(false, 0.0, seed, 300);
        eprintln!("seed {seed}, no noise: LRA |m| {d:.2e} (eta_m {eta_clean:.3}), CMA-ES {d0:.2e}");
        assert!(d < 0.05 && d0 < 1e-6, "seed {seed}: {d:e}, {d0:e}");
        assert!(
            (0.02..0.1).contains(&eta_clean),
            "seed {seed}: eta_m {eta_clean}"
        );
        // Noise of standard deviation 1: the rates fall further, and the mean ends much nearer
        // the optimum than plain CMA-ES's, which wanders where the noise hides the slope.
        let (d, eta) = noisy_sphere(true, 1.0, seed, 600);
        let (d0, _) = noisy_sphere(false, 1.0, seed, 600);
        eprintln!("seed {seed}, noise 1: LRA |m| {d:.3} (eta_m {eta:.3}), CMA-ES {d0:.3}");
        assert!(
            eta < 0.6 * eta_clean,
            "seed {seed}: eta_m {eta} against {eta_clean}"
        );
        assert!(d < 0.5 * d0, "seed {seed}: LRA {d} against CMA-ES {d0}");
    }
}
