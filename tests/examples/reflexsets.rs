//! Ablation by reflex set for one set of unstated model values: `MODEL_VALUES` is
//! tg,hip_damping,reflected_inertia,knee_damping,knee_kp,knee_kd,mu,thigh_mass,contact_damping.
#![allow(clippy::field_reassign_with_default)]
use engine::controller::*;
use engine::terrains::{Profile, TerrainSet};
use engine::*;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let v: Vec<f32> = args[1].split(',').map(|s| s.parse().unwrap()).collect();
    let (tg, hd, arm, kdm, kp, kd, mu, thigh, cd) =
        (v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8]);
    let dur: f32 = args.get(2).map(|s| s.parse().unwrap()).unwrap_or(20.0);
    let spec = args.get(3).cloned().unwrap_or("flat".into());
    let set = TerrainSet::pack(&[Profile::from_spec(&spec).unwrap()]);
    let mut m = Model::default();
    m.hip_motor.damping = hd;
    m.hip_motor.rotor_inertia = arm / 1600.0;
    m.knee_motor.rotor_inertia = arm / 1600.0;
    m.knee_motor.damping = kdm;
    m.contact.friction = mu;
    m.leg.thigh_mass = thigh;
    m.trunk.mass = 5.2 - 4.0 * (thigh + 0.15);
    m.contact.damping = cd;
    let c = ModelConsts::from_model(&m);
    let mut g = Gains::default();
    g.torque_gain = tg;
    g.knee_kp = kp;
    g.knee_kd = kd;
    for refl in [
        "tsr",
        "tsr,vsr",
        "tsr,vsr,tr",
        "tsr,vsr,er,fr",
        "tsr,vsr,fr",
        "tsr,vsr,er",
        "all",
    ] {
        let p = InstanceParams {
            terrain: 0,
            controller: 2,
            flags: 0,
            reflexes: parse_reflexes(refl).unwrap(),
        };
        let setups: Vec<_> = (0..16)
            .map(|k| EpisodeSetup::standing(&c, &set, p, g, 0.0, k as f32 / 16.0))
            .collect();
        let r = CpuBackend::new()
            .run(&c, &set, &setups, (dur / c.dt) as u32)
            .unwrap();
        let eps: Vec<Episode> = r.iter().map(|r| r.episode(&c)).collect();
        let up = eps.iter().filter(|e| !e.fell).count();
        let crossed = eps.iter().filter(|e| e.crossed).count();
        let v: f32 = eps
            .iter()
            .filter(|e| !e.fell)
            .map(|e| e.speed_mps)
            .sum::<f32>()
            / up.max(1) as f32;
        let t: f32 = eps.iter().filter_map(|e| e.period_s).sum::<f32>()
            / eps.iter().filter(|e| e.period_s.is_some()).count().max(1) as f32;
        println!("{refl:16} up {up:2}/16 crossed {crossed:2} v(up) {v:.3} T {t:.2}");
    }
}
