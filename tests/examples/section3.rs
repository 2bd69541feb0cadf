//! Prints the Section 3 sweeps (for exploring; `quadcpg experiment` writes them to files).
use engine::controller::*;
use engine::experiments::*;
use engine::*;
fn main() {
    let m = Model::default();
    let g = Gains::default();
    let hs: Vec<f32> = (0..14).map(|i| 0.7 + 0.03 * i as f32).collect();
    for r in cpg_period_sweep(&m, &g, REFLEX_ALL, &hs, 8, 10.0) {
        println!(
            "{:.3} stable {:.2} half_walk {:?} J/m {:?}",
            r.free_cpg_half_period_s, r.stable_rate, r.walking_half_period_s, r.joule_per_m
        );
    }
    for r in cpg_period_sweep(&m, &g, REFLEX_TSR, &hs, 8, 10.0) {
        println!(
            "tsr {:.3} stable {:.2} half_walk {:?} J/m {:?}",
            r.free_cpg_half_period_s, r.stable_rate, r.walking_half_period_s, r.joule_per_m
        );
    }
}
