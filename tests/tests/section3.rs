//! The paper's Section 3 analyses on this model: the qualitative shapes of Figs. 4 and 6.

use engine::controller::REFLEX_TSR;
use engine::{Gains, Model};
use optimizer::experiments::section3::*;

#[test]
fn entrained_half_period_decreases_monotonically_with_k_tsr() {
    // Fig. 4 as `quadcpg experiment entrainment` runs it: the robot's leg from its held trunk,
    // stepped by the backend. The stretch reflex's inhibitory feedback shortens the period.
    let rows = entrainment(
        &mut engine::CpuBackend::new(),
        &Model::default(),
        &Gains::default(),
        &ENTRAINMENT_K,
        20.0,
    )
    .unwrap();
    let halves: Vec<f32> = rows
        .iter()
        .map(|r| r.half_period_s.expect("the pendulum swings"))
        .collect();
    for w in halves.windows(2) {
        assert!(w[1] < w[0], "half periods {halves:?}");
    }
    // Without feedback the CPG drives the pendulum at its own free period, matched to T_sw.
    let r0 = &rows[0];
    assert!(
        (r0.half_period_s.unwrap() - r0.natural_half_period_s).abs()
            < 0.01 * r0.natural_half_period_s
    );
    assert!(
        halves[halves.len() - 1] < 0.5 * halves[0],
        "k_tsr = 24 at least halves it: {halves:?}"
    );
}

#[test]
fn the_robots_entrained_leg_matches_an_independently_integrated_compound_pendulum() {
    // The backend's run (the whole robot, trunk held: a two-link leg with a stiff knee PD, the
    // engine's contact-free step at 0.5 ms) against a one-degree-of-freedom rigid pendulum with
    // its own semi-implicit integrator at 0.1 ms, both driven by the same oscillator through the
    // same hip motor (torque limit, damping, reflected inertia, end stops). Measured: half
    // periods within 0.04–0.31% of each other (the robot's longer, growing with k_tsr),
    // amplitudes within 0.16%; the knee bends by at most 0.010 rad.
    let (model, gains) = (Model::default(), Gains::default());
    let robot = entrainment(
        &mut engine::CpuBackend::new(),
        &model,
        &gains,
        &ENTRAINMENT_K,
        20.0,
    )
    .unwrap();
    let pendulum = pendulum_entrainment(&model, &gains, &ENTRAINMENT_K, 20.0);
    for (r, p) in robot.iter().zip(&pendulum) {
        let (hr, hp) = (r.half_period_s.unwrap(), p.half_period_s.unwrap());
        assert!(
            (hr - hp).abs() < 0.006 * hp,
            "k_tsr {}: robot {hr} s, pendulum {hp} s",
            r.k_tsr
        );
        assert!(
            (r.amplitude_rad - p.amplitude_rad).abs() < 0.005 * p.amplitude_rad,
            "k_tsr {}: robot {} rad, pendulum {} rad",
            r.k_tsr,
            r.amplitude_rad,
            p.amplitude_rad
        );
        assert_eq!(r.natural_half_period_s, p.natural_half_period_s);
    }
    // The held knee stays held: the leg swung as one link.
    let setup = entrainment_setup(&model, &gains, 8.0);
    let c = engine::ModelConsts::from_model(&model);
    let set = terrains::TerrainSet::pack(&[terrains::Profile::from_spec("flat").unwrap()]);
    let snaps =
        engine::Backend::trace(&mut engine::CpuBackend::new(), &c, &set, &setup, 10_000, 10)
            .unwrap();
    let knee = engine::model::knee_index(0);
    let bend = snaps
        .iter()
        .map(|r| (r.state.q[knee] - setup.gains.knee_stance).abs())
        .fold(0.0f32, f32::max);
    assert!(bend < 0.015, "the knee bent by {bend} rad");
    assert!(
        snaps.iter().all(|r| r.state.contacts == 0),
        "a foot touched the ground"
    );
}

/// Fig. 6 as `quadcpg experiment cpg-period` runs it on `model`: 16 starts × 20 s per point, and
/// the stable points (at least half the starts walk at ≥ 0.1 m/s without falling).
fn fig_6_band(model: &Model) -> Vec<WalkRow> {
    let rows = cpg_period_sweep(
        &mut engine::CpuBackend::new(),
        model,
        &Gains::default(),
        REFLEX_TSR,
        &cpg_half_periods(),
        SWEEP_STARTS,
        SWEEP_DURATION,
    )
    .unwrap();
    let band: Vec<WalkRow> = rows.into_iter().filter(|r| r.stable_rate >= 0.5).collect();
    assert!(
        band.len() >= 3,
        "a stable band of at least three points: {}",
        band.len()
    );
    // Entrainment: walking is much faster than the free oscillator (§3.2.2, point (i)).
    for r in &band {
        assert!(r.walking_half_period_s.unwrap() < 0.6 * r.free_cpg_half_period_s);
    }
    band
}

#[test]
fn walking_energy_is_least_where_the_free_cpg_period_matches_the_swing_leg() {
    // §3.2.3: "T_cpg^o close to T_sw gives the minimum energy consumption": the least Joule loss
    // per metre over the stable band lies within 0.1 s of T_sw/2 on the half-period axis. This
    // holds on the round foot alone (`Model::before_ankle`), whose band starts at T_sw/2 with the
    // minimum there: measured 54.2 J/m at 0.50 s, T_sw/2 = 0.515 s, against 57–69 J/m over the
    // rest of the band. (On the model before the refit, whose band lay at 0.75–1.05 s, the
    // minimum sat strictly inside the band, far from T_sw/2.) With the passive ankle, the
    // default, the curve is flat instead: the next test.
    let model = Model::before_ankle();
    let band = fig_6_band(&model);
    let best = band
        .iter()
        .filter(|r| r.joule_per_m.is_some())
        .min_by(|a, b| a.joule_per_m.partial_cmp(&b.joule_per_m).unwrap())
        .unwrap();
    let half_sw = 0.5 * leg_swing_period(&model);
    assert!(
        (best.free_cpg_half_period_s - half_sw).abs() < 0.1,
        "least Joule loss at {} s, T_sw/2 = {half_sw} s",
        best.free_cpg_half_period_s
    );
}

#[test]
fn with_the_passive_ankle_the_stable_band_starts_at_the_swing_leg_and_the_energy_is_flat() {
    // The default model (passive ankle): the stable band still starts within 0.1 s of T_sw/2
    // (measured 0.45 s, T_sw/2 = 0.515 s), but the Joule loss per metre is flat from there to
    // 1.05 s (57.3–59.6 J/m, against 65.8 J/m at the band's first point and 65.9–70.2 J/m
    // beyond 1.05 s), so there is no minimum near T_sw/2 to find: the paper's claim holds only
    // as "no less than anywhere else in the band".
    let model = Model::default();
    let band = fig_6_band(&model);
    let half_sw = 0.5 * leg_swing_period(&model);
    let first = band[0].free_cpg_half_period_s;
    assert!(
        (first - half_sw).abs() < 0.1,
        "the band starts at {first} s, T_sw/2 = {half_sw} s"
    );
    let plateau: Vec<f32> = band
        .iter()
        .filter(|r| (0.5..=1.05).contains(&r.free_cpg_half_period_s))
        .filter_map(|r| r.joule_per_m)
        .collect();
    assert!(
        plateau.len() >= 8,
        "{} points on the plateau",
        plateau.len()
    );
    let lo = plateau.iter().cloned().fold(f32::INFINITY, f32::min);
    let hi = plateau.iter().cloned().fold(0.0, f32::max);
    assert!(
        hi < 1.05 * lo,
        "flat within 5% over 0.5–1.05 s: {lo}–{hi} J/m"
    );
}
