//! The paper's Section 3 analyses on this model: the qualitative shapes of Figs. 4 and 6.

use engine::controller::REFLEX_TSR;
use engine::experiments::*;
use engine::{Gains, Model};

#[test]
fn entrained_half_period_decreases_monotonically_with_k_tsr() {
    // Fig. 4: the stretch reflex's inhibitory feedback shortens the entrained period.
    let rows = entrainment(&Model::default(), &Gains::default(), &ENTRAINMENT_K, 20.0);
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
fn walking_energy_has_its_minimum_inside_the_stable_band_of_cpg_periods() {
    // Fig. 6 as `quadcpg experiment cpg-period` runs it: 16 starts × 20 s per point. A point is
    // stable when at least half its starts walk without falling; the Joule loss per metre must
    // be least strictly inside the stable band, not at its edges.
    let rows = cpg_period_sweep(
        &Model::default(),
        &Gains::default(),
        REFLEX_TSR,
        &cpg_half_periods(),
        SWEEP_STARTS,
        SWEEP_DURATION,
    );
    let band: Vec<&WalkRow> = rows.iter().filter(|r| r.stable_rate >= 0.5).collect();
    assert!(
        band.len() >= 3,
        "a stable band of at least three points: {}",
        band.len()
    );
    let first = rows.iter().position(|r| r.stable_rate >= 0.5).unwrap();
    let last = rows.iter().rposition(|r| r.stable_rate >= 0.5).unwrap();
    let (best, _) = (first..=last)
        .filter_map(|i| rows[i].joule_per_m.map(|j| (i, j)))
        .min_by(|a, b| a.1.partial_cmp(&b.1).unwrap())
        .unwrap();
    assert!(
        best > first && best < last,
        "minimum at index {best} of band {first}..={last}"
    );
    // Entrainment: walking is much faster than the free oscillator (§3.2.2, point (i)).
    for r in &band {
        assert!(r.walking_half_period_s.unwrap() < 0.6 * r.free_cpg_half_period_s);
    }
}
