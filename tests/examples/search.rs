#![allow(clippy::field_reassign_with_default)]
//! Random search over the model's unstated mechanical values (and the actuator gain) for flat
//! walking with Table 1 gains: prints the best draws.
use engine::controller::*;
use engine::terrains::{Profile, TerrainSet};
use engine::*;
use quadcpg_tests::TestRng;
use rayon::prelude::*;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).map(|s| s.parse().unwrap()).unwrap_or(200);
    let dur: f32 = args.get(2).map(|s| s.parse().unwrap()).unwrap_or(10.0);
    let tg_fixed: Option<f32> = args.get(3).and_then(|s| s.parse().ok());
    let reflexes = parse_reflexes(args.get(4).map(|s| s.as_str()).unwrap_or("tsr,vsr")).unwrap();
    let set = TerrainSet::pack(&[Profile::from_spec("flat").unwrap()]);
    let mut rng = TestRng::new(12345);
    let draws: Vec<(Model, Gains, String)> = (0..n).map(|_| {
        let mut m = Model::default();
        let mut g = Gains::default();
        g.torque_gain = tg_fixed.unwrap_or_else(|| rng.uniform(1.0, 3.0));
        m.hip_motor.damping = rng.uniform(0.03, 0.2);
        let arm = rng.uniform(0.5e-3, 3e-3);
        m.hip_motor.rotor_inertia = arm / 1600.0;
        m.knee_motor.rotor_inertia = arm / 1600.0;
        m.knee_motor.damping = rng.uniform(0.03, 0.2);
        g.knee_kp = rng.uniform(2.0, 10.0);
        g.knee_kd = rng.uniform(0.0, 0.2);
        m.contact.friction = rng.uniform(0.7, 0.95);
        let thigh = rng.uniform(0.15, 0.35);
        m.trunk.mass = 5.2 - 4.0 * (thigh + 0.15);
        m.leg.thigh_mass = thigh;
        m.contact.damping = rng.uniform(40.0, 140.0);
        let label = format!("tg {:.2} hd {:.3} arm {:.2e} kd_m {:.3} kp {:.1} kd {:.2} mu {:.2} thigh {:.2} cd {:.0}",
            g.torque_gain, m.hip_motor.damping, arm, m.knee_motor.damping, g.knee_kp, g.knee_kd, m.contact.friction, thigh, m.contact.damping);
        (m, g, label)
    }).collect();
    let steps = (dur / 5e-4) as u32;
    let mut results: Vec<(f32, String)> = draws
        .par_iter()
        .filter_map(|(m, g, l)| {
            if m.validate().is_err() {
                return None;
            }
            let c = ModelConsts::from_model(m);
            let p = InstanceParams {
                terrain: 0,
                controller: 2,
                flags: 0,
                reflexes,
            };
            let mut total = 0.0;
            let mut desc = String::new();
            for phase in [0.0f32, 0.37] {
                let s = EpisodeSetup::standing(&c, &set, p, *g, 0.0, phase);
                let r = CpuBackend::new()
                    .run(&c, &set, std::slice::from_ref(&s), steps)
                    .unwrap();
                let e = r[0].episode(&c);
                let score = if e.fell {
                    e.distance_m / dur - 1.0
                } else {
                    e.speed_mps
                };
                total += score;
                desc += &format!(
                    " | fell {} v {:.3} T {:.2} duty {:.2}",
                    e.fell as u8,
                    e.speed_mps,
                    e.period_s.unwrap_or(0.0),
                    e.duty_factor.unwrap_or(0.0)
                );
            }
            Some((total / 2.0, format!("{l}{desc}")))
        })
        .collect();
    results.sort_by(|a, b| b.0.partial_cmp(&a.0).unwrap());
    for (s, l) in results.iter().take(15) {
        println!("{s:.3} {l}");
    }
    let ok = results.iter().filter(|r| r.0 > 0.0).count();
    println!("{ok}/{} draws stayed up", results.len());
}
