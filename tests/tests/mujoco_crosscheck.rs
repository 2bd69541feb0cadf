//! An independent engine: MuJoCo, on the model `quadcpg model --mjcf` exports, must give the same
//! joint-space mass matrix and bias forces (Coriolis, centrifugal, gravity) at random states.
//! Runs `scripts/mujoco_crosscheck.py` when Python's `mujoco` is installed; without it the test
//! skips with a message, unless QUADCPG_REQUIRE_MUJOCO=1.

use engine::dynamics::{dense_mass_matrix, mass_matrix_and_bias};
use engine::kinematics::kinematics;
use engine::mjcf::{to_mjcf, to_mjcf_with_ankle};
use engine::model::{COORDINATE_NAMES, hip_index, knee_index};
use engine::{Model, ModelConsts, NDOF};
use quadcpg_tests::TestRng;
use std::process::Command;

#[test]
fn mujoco_mass_matrix_and_bias_forces_match_the_engine() {
    if !mujoco_available() {
        return;
    }
    let model = Model::default();
    let c = ModelConsts::from_model(&model);
    let mut rng = TestRng::new(2024);
    let mut cases = Vec::new();
    for _ in 0..8 {
        let mut q = [0.0f32; NDOF];
        let mut qd = [0.0f32; NDOF];
        q[0] = rng.uniform(-1.0, 1.0);
        q[1] = rng.uniform(0.1, 0.5);
        q[2] = rng.uniform(-0.5, 0.5);
        for v in &mut qd[..3] {
            *v = rng.uniform(-1.0, 1.0);
        }
        for i in 0..4 {
            q[hip_index(i)] = rng.uniform(-0.8, 0.8);
            q[knee_index(i)] = rng.uniform(0.0, 1.5);
            qd[hip_index(i)] = rng.uniform(-4.0, 4.0);
            qd[knee_index(i)] = rng.uniform(-4.0, 4.0);
        }
        let kin = kinematics(&c, &q, &qd);
        let (mm, bias) = mass_matrix_and_bias(&c, 0.0, &kin);
        let dense = dense_mass_matrix(&mm);
        cases.push(serde_json::json!({"q": q, "qd": qd, "M": dense, "bias": bias}));
    }
    // Both exports: `--mjcf` (quadcpg's 11 joints, qpos = q) and `--mjcf-ankle` (the passive
    // ankles as four more joints, quadcpg's found by name).
    for (mjcf, nv) in [(to_mjcf(&model), 11), (to_mjcf_with_ankle(&model), 15)] {
        let file = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
            .join(format!("mujoco_cases_{nv}.json"));
        std::fs::write(
            &file,
            serde_json::json!({"mjcf": mjcf, "coordinates": COORDINATE_NAMES, "cases": cases})
                .to_string(),
        )
        .unwrap();
        let v = run_script("mujoco_crosscheck.py", &file);
        assert_eq!(v["nv"], nv, "MuJoCo's degrees of freedom");
        assert_eq!(
            v["matched"], NDOF,
            "every quadcpg coordinate is a MuJoCo joint"
        );
        // f32 against MuJoCo's f64: agreement to about 1e-5 of the largest entry.
        assert!(
            v["M_rel"].as_f64().unwrap() < 1e-4,
            "mass matrix differs: {v}"
        );
        assert!(
            v["bias_rel"].as_f64().unwrap() < 1e-4,
            "bias forces differ: {v}"
        );
    }
}

/// Runs `scripts/NAME` on the cases file and returns the one JSON object it prints.
fn run_script(name: &str, cases: &std::path::Path) -> serde_json::Value {
    let script = format!("{}/../scripts/{name}", env!("CARGO_MANIFEST_DIR"));
    let out = Command::new("python3")
        .arg(&script)
        .arg(cases)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{name}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

/// Whether Python's `mujoco` is importable; panics if it is missing and QUADCPG_REQUIRE_MUJOCO=1.
fn mujoco_available() -> bool {
    let required = std::env::var("QUADCPG_REQUIRE_MUJOCO").is_ok_and(|v| v == "1");
    let probe = Command::new("python3")
        .args(["-c", "import mujoco, numpy"])
        .output();
    if probe.is_ok_and(|o| o.status.success()) {
        return true;
    }
    assert!(
        !required,
        "QUADCPG_REQUIRE_MUJOCO=1 but Python's mujoco is missing"
    );
    eprintln!(
        "skipping: Python's mujoco is not installed (pip install mujoco numpy; set QUADCPG_REQUIRE_MUJOCO=1 to fail instead)"
    );
    false
}

/// A passive flight (zero torques, high above the ground) from random joint angles and rates:
/// after 300 steps MuJoCo's state must match quadcpg's. This holds the whole exported model, the
/// knee range's unit among it, against a trajectory, not only the mass matrix at one instant: with
/// the knee range read in degrees (no `<compiler angle="radian"/>`), MuJoCo's knee stops act on
/// every bent knee and the two part by tenths of a radian.
#[test]
fn mujoco_passive_flight_trajectory_matches_the_engine() {
    if !mujoco_available() {
        return;
    }
    use engine::{ControllerKind, EpisodeSetup};
    let model = Model::default();
    let c = ModelConsts::from_model(&model);
    let set = quadcpg_tests::terrain("flat");
    let steps = 300;
    let mut rng = TestRng::new(77);
    let mut cases = Vec::new();
    for _ in 0..6 {
        let mut q = [0.0f32; NDOF];
        let mut qd = [0.0f32; NDOF];
        q[1] = 2.0;
        q[2] = rng.uniform(-0.3, 0.3);
        qd[0] = rng.uniform(-0.5, 0.5);
        qd[1] = rng.uniform(-0.5, 0.5);
        qd[2] = rng.uniform(-1.0, 1.0);
        for i in 0..4 {
            q[hip_index(i)] = rng.uniform(-0.6, 0.6);
            // Well inside the knee range, so that neither engine's end stop engages.
            q[knee_index(i)] = rng.uniform(0.3, 1.4);
            qd[hip_index(i)] = rng.uniform(-2.0, 2.0);
            qd[knee_index(i)] = rng.uniform(-1.0, 1.0);
        }
        let setup: EpisodeSetup =
            quadcpg_tests::setup_with_state(quadcpg_tests::params(ControllerKind::None, 0), q, qd);
        let (end, _) = quadcpg_tests::run_watching(&c, &set, &setup, steps, |_, _| {});
        assert_eq!(end.state.contacts, 0, "the flight touches nothing");
        cases.push(serde_json::json!({"q0": q, "qd0": qd, "q": end.state.q, "qd": end.state.qd}));
    }
    for (mjcf, nv) in [(to_mjcf(&model), 11), (to_mjcf_with_ankle(&model), 15)] {
        let file = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
            .join(format!("mujoco_flight_{nv}.json"));
        std::fs::write(
            &file,
            serde_json::json!({"mjcf": mjcf, "dt": model.sim.dt, "steps": steps,
                "coordinates": COORDINATE_NAMES, "cases": cases})
            .to_string(),
        )
        .unwrap();
        let v = run_script("mujoco_flight.py", &file);
        assert_eq!(v["nv"], nv, "MuJoCo's degrees of freedom");
        let range = v["knee_range"].as_array().unwrap();
        assert!(
            (range[1].as_f64().unwrap() - c.knee_max as f64).abs() < 1e-6,
            "MuJoCo reads the knee range as quadcpg's radians: {v}"
        );
        let hip = v["hip_range"].as_array().unwrap();
        assert!(
            (hip[0].as_f64().unwrap() - c.hip_min as f64).abs() < 1e-6
                && (hip[1].as_f64().unwrap() - c.hip_max as f64).abs() < 1e-6,
            "MuJoCo has quadcpg's hip range: {v}"
        );
        // f32 against f64 over 300 steps of 0.5 ms: the two agree to about 1e-5.
        assert!(v["q_abs"].as_f64().unwrap() < 1e-4, "q differs: {v}");
        assert!(v["qd_abs"].as_f64().unwrap() < 1e-3, "qd differs: {v}");
    }
}
