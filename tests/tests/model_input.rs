//! Model and gain-table files: defaults, round trips, and bad input named by field.

use engine::{Gains, Model};

#[test]
fn default_model_weighs_the_papers_5_2_kg_and_stands_about_its_33_cm() {
    let m = Model::default();
    assert!((m.total_mass() - 5.2).abs() < 1e-4, "{}", m.total_mass());
    // Foot to the top of the trunk with straight legs: 34.7 cm, the paper's 33 cm within 2 cm.
    let height = m.leg_length() + 0.5 * m.trunk.height;
    assert!((height - 0.33).abs() < 0.02, "{height}");
    assert_eq!(m.trunk.length, 0.36);
    assert_eq!(m.hip_motor.gear_ratio, 40.0);
    m.validate().unwrap();
}

#[test]
fn model_toml_round_trips_and_partial_files_keep_defaults() {
    let m = Model::default();
    assert_eq!(Model::from_toml_str(&m.to_toml_string()).unwrap(), m);
    let partial = Model::from_toml_str("[trunk]\nmass = 4.5\n").unwrap();
    assert_eq!(partial.trunk.mass, 4.5);
    assert_eq!(partial.leg, m.leg);
}

fn field_of(text: &str) -> String {
    let e = Model::from_toml_str(text).expect_err("must be refused");
    assert!(!e.to_string().contains('\n'), "one line: {e}");
    e.field
}

#[test]
fn bad_model_files_name_the_field() {
    assert_eq!(field_of("[trunk]\nmass = -1.0\n"), "trunk.mass");
    assert_eq!(
        field_of("[leg]\nthigh_mass = \"heavy\"\n"),
        "leg.thigh_mass"
    );
    let unknown = Model::from_toml_str("[trunk]\nmas = 4.0\n").unwrap_err();
    assert!(unknown.to_string().contains("mas"), "{unknown}");
    assert_eq!(
        field_of("[contact]\nstiffness = 1e6\n[sim]\ndt = 0.002\n"),
        "contact.stiffness"
    );
    assert_eq!(
        field_of("[knee_limits]\nmin = 1.0\nmax = 0.5\n"),
        "knee_limits.min"
    );
    assert_eq!(field_of("[sim]\ndt = nan\n"), "sim.dt");
    let syntax = Model::from_toml_str("[trunk\nmass = 1").unwrap_err();
    assert!(!syntax.to_string().contains('\n'));
}

#[test]
fn contact_stability_check_accepts_default_and_refuses_thirty_times_stiffer() {
    let mut m = Model::default();
    m.validate().unwrap();
    m.contact.stiffness *= 30.0;
    let e = m.validate().unwrap_err();
    assert_eq!(e.field, "contact.stiffness");
    assert!(e.message.contains("dt"), "{}", e.message);
    // The same stiffness passes at a smaller time step.
    m.sim.dt = 1e-4;
    m.validate().unwrap();
}

#[test]
fn gain_table_defaults_are_table_1() {
    let g = Gains::default();
    let table1 = [
        ("u0", 8.5),
        ("tau", 0.05),
        ("tau_prime", 0.6),
        ("beta", 1.5),
        ("w_fe", -2.0),
        ("p_f", 0.075),
        ("p_e", 0.12),
        ("k_tsr", 8.0),
        ("k_tr", 5.8),
        ("k_er", 5.0),
        ("k_fr", 50.0),
    ];
    for (name, v) in table1 {
        let id = engine::GainId::parse(name).unwrap();
        assert_eq!(g.get(id), v, "{name}");
    }
    assert_eq!(g.w_ij.abs(), 1.0);
    assert!((g.stumble_threshold - 1.5 * 9.80665).abs() < 0.01);
    g.validate().unwrap();
}

#[test]
fn bad_gain_tables_name_the_field() {
    let e = Gains::parse("tau = -0.05\n", false).unwrap_err();
    assert_eq!(e.field, "tau");
    let e = Gains::parse("{\"k_tsr\": 1000.0}", true).unwrap_err();
    assert_eq!(e.field, "k_tsr");
    let e = Gains::parse("u0 = nan\n", false).unwrap_err();
    assert_eq!(e.field, "u0");
    let e = Gains::parse("k_xyz = 1.0\n", false).unwrap_err();
    assert!(e.to_string().contains("k_xyz"), "{e}");
    let e = Gains::parse("{\"p_e\": \"big\"}", true).unwrap_err();
    assert_eq!(e.field, "p_e");
    let round = Gains::parse(&serde_json::to_string(&Gains::default()).unwrap(), true).unwrap();
    assert_eq!(round, Gains::default());
}

#[test]
fn hip_stops_are_checked_for_order_and_stability() {
    assert_eq!(
        field_of("[hip_limits]\nmin = 0.5\nmax = -0.5\n"),
        "hip_limits.min"
    );
    // The default stop (50 N·m/rad) is far inside the bound; a million times stiffer is not.
    assert_eq!(
        field_of("[hip_limits]\nstiffness = 5.0e7\n"),
        "hip_limits.stiffness"
    );
    Model::from_toml_str("[hip_limits]\nmin = -1.2\nmax = 1.2\n").unwrap();
}

#[test]
fn a_table_given_in_part_keeps_the_default_models_other_values() {
    let d = Model::default();
    // The knee motor keeps the knee's damping, not Motor::default()'s (the hip's).
    let m = Model::from_toml_str("[knee_motor]\ntorque_limit = 2.6\n").unwrap();
    assert_eq!(m.knee_motor.torque_limit, 2.6);
    assert_eq!(m.knee_motor.damping, d.knee_motor.damping);
    assert_ne!(m.knee_motor.damping, d.hip_motor.damping);
    // The hip stops keep the hip's range, not JointLimits::default()'s (the knee's).
    let m = Model::from_toml_str("[hip_limits]\nstiffness = 60.0\n").unwrap();
    assert_eq!(
        (m.hip_limits.min, m.hip_limits.max),
        (d.hip_limits.min, d.hip_limits.max)
    );
    assert_eq!(m.hip_limits.stiffness, 60.0);
    // Everything left out is the default model; the empty text is the default model.
    let m = Model::from_toml_str("[leg]\nfoot_mass = 0.02\n").unwrap();
    assert_eq!(
        Model {
            leg: d.leg.clone(),
            ..m.clone()
        },
        d
    );
    assert_eq!(Model::from_toml_str("").unwrap(), d);
    // Unknown fields and wrong types are still named by their path.
    assert_eq!(
        field_of("[knee_motor]\ntorque_limt = 2.6\n"),
        "knee_motor.torque_limt"
    );
    assert_eq!(
        field_of("[knee_motor]\ntorque_limit = \"big\"\n"),
        "knee_motor.torque_limit"
    );
    assert_eq!(field_of("knee_motor = 3\n"), "knee_motor");
}

#[test]
fn ankle_stability_check_accepts_the_default_and_refuses_a_damper_the_step_cannot_hold() {
    // The ankle's damper acts explicitly on the shank; at 0.5 ms the knee's effective inertia
    // (about 5e-3 kg·m²) bounds it near 10 N·m·s/rad. The default's 0.06 is far inside.
    let mut m = Model::default();
    m.validate().unwrap();
    m.ankle.damping = 20.0;
    let e = m.validate().unwrap_err();
    assert_eq!(e.field, "ankle.damping");
    assert!(e.message.contains("dt"), "{}", e.message);
    m.sim.dt = 1e-4;
    m.validate().unwrap();
    // Without the ankle (heel = toe = 0) its values are not used and not checked.
    let mut m = Model::before_ankle();
    m.ankle.damping = 20.0;
    m.validate().unwrap();
}
