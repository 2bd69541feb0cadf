//! The `quadcpg` binary against its user-facing contract (shared/design/INTERFACE.md): command
//! names, flags, exit codes, one-line errors and JSON keys. Every run is short (≤ 1 s simulated,
//! batches ≤ 4).

use std::path::PathBuf;
use std::process::{Command, Output};

use serde_json::Value;

mod common;
use common::{csv_numbers, quadcpg, scheduled_walk, stderr, stdout};

/// A fresh scratch directory for one test.
fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("cli-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn write(dir: &std::path::Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_string_lossy().into_owned()
}

/// Runs and asserts success; returns stdout parsed as exactly one JSON value.
fn json_of(args: &[&str]) -> Value {
    let o = quadcpg(args);
    assert!(o.status.success(), "{args:?} failed: {}", stderr(&o));
    serde_json::from_str(&stdout(&o)).unwrap_or_else(|e| {
        panic!(
            "stdout of {args:?} is not one JSON value: {e}\n{}",
            stdout(&o)
        )
    })
}

/// Asserts exit status 2, exactly one stderr line starting `quadcpg: ` that contains every
/// needle, and no panic.
fn assert_bad_input(o: &Output, needles: &[&str]) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "expected exit 2, stderr: {err}");
    assert_eq!(
        err.lines().count(),
        1,
        "expected one stderr line, got: {err}"
    );
    assert!(err.starts_with("quadcpg: "), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    for n in needles {
        assert!(err.contains(n), "stderr does not name {n:?}: {err}");
    }
}

const INSTANCE_KEYS: [&str; 11] = [
    "fell",
    "diverged",
    "crossed",
    "t_fall_s",
    "distance_m",
    "speed_mps",
    "period_s",
    "stride_m",
    "duty_factor",
    "joule_loss_j",
    "cost_of_transport",
];
const SUMMARY_KEYS: [&str; 5] = [
    "count",
    "crossed_rate",
    "fell_rate",
    "mean_speed_mps",
    "backend",
];

#[test]
fn simulate_json_is_one_object_with_every_interface_key() {
    let v = json_of(&[
        "simulate",
        "--duration",
        "0.5",
        "--batch",
        "3",
        "--backend",
        "cpu",
        "--json",
    ]);
    let obj = v.as_object().expect("a JSON object");
    let instances = obj["instances"].as_array().expect("instances is an array");
    assert_eq!(instances.len(), 3, "--batch 3 gives 3 instances");
    for (i, inst) in instances.iter().enumerate() {
        for k in INSTANCE_KEYS {
            assert!(inst.get(k).is_some(), "instance {i} lacks {k}: {inst}");
        }
        assert_eq!(inst["index"], i);
        assert_eq!(inst["terrain"], "flat");
    }
    let s = &obj["summary"];
    for k in SUMMARY_KEYS {
        assert!(s.get(k).is_some(), "summary lacks {k}: {s}");
    }
    assert_eq!(s["count"], 3);
    assert_eq!(s["backend"], "cpu");
    assert_eq!(s["steps"], 1000);
    assert_eq!(s["controller"], "cpg");
    assert_eq!(s["reflexes"], "all");
}

#[test]
fn a_batch_is_spread_deterministically_from_the_seed() {
    let run = |seed: &str| {
        let v = json_of(&[
            "simulate",
            "--duration",
            "0.2",
            "--batch",
            "3",
            "--seed",
            seed,
            "--json",
        ]);
        v["instances"].clone()
    };
    let a = run("5");
    assert_eq!(a, run("5"), "the same seed gives the same instances");
    assert_ne!(
        a,
        run("6"),
        "another seed spreads the instances differently"
    );
    assert_eq!(a[0]["x_start_m"], 0.0, "instance 0 starts at x = 0");
    assert_eq!(a[0]["phase"], 0.0, "instance 0 starts at phase 0");
    for i in 1..3 {
        let x = a[i]["x_start_m"].as_f64().unwrap();
        assert!((-0.05..=0.05).contains(&x), "instance {i} starts at {x}");
        assert_ne!(a[i]["phase"], 0.0);
    }
}

#[test]
fn a_random_terrain_gives_instance_i_the_seed_plus_i() {
    let v = json_of(&[
        "simulate",
        "--terrain",
        "random:3:0.4",
        "--batch",
        "3",
        "--duration",
        "0.1",
        "--json",
    ]);
    let names: Vec<&str> = v["instances"]
        .as_array()
        .unwrap()
        .iter()
        .map(|i| i["terrain"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["random:3:0.4", "random:4:0.4", "random:5:0.4"]);
}

#[test]
fn bad_model_files_exit_2_naming_the_field() {
    let dir = scratch("model-errors");
    let cases = [
        ("neg.toml", "[trunk]\nmass = -1\n", "trunk.mass"),
        ("unknown.toml", "[trunk]\nmasss = 4.0\n", "masss"),
        ("type.toml", "[trunk]\nmass = \"heavy\"\n", "trunk.mass"),
        (
            "stiff.toml",
            "[sim]\ndt = 0.002\n[contact]\nstiffness = 1e6\n",
            "contact.stiffness",
        ),
        ("syntax.toml", "[trunk\nmass = 4.0\n", "line 1"),
    ];
    for (name, text, field) in cases {
        let path = write(&dir, name, text);
        let o = quadcpg(&["simulate", "--model", &path, "--duration", "0.1"]);
        assert_bad_input(&o, &[name, field]);
        assert!(stdout(&o).is_empty(), "{name}: nothing on stdout");
    }
    let o = quadcpg(&["simulate", "--model", "/nonexistent/model.toml"]);
    assert_bad_input(&o, &["--model", "/nonexistent/model.toml"]);
}

#[test]
fn dt_is_checked_against_the_model_and_can_rescue_a_stiff_one() {
    let o = quadcpg(&["simulate", "--dt", "0.003", "--duration", "0.1"]);
    assert_bad_input(&o, &["--dt", "sim.dt"]);
    let dir = scratch("dt");
    let path = write(
        &dir,
        "stiff.toml",
        "[sim]\ndt = 0.002\n[contact]\nstiffness = 1e6\n",
    );
    let v = json_of(&[
        "simulate",
        "--model",
        &path,
        "--dt",
        "0.0001",
        "--duration",
        "0.05",
        "--json",
    ]);
    assert_eq!(v["summary"]["steps"], 500);
}

#[test]
fn bad_gains_and_reflexes_exit_2_naming_the_field() {
    let dir = scratch("gain-errors");
    let cases = [
        ("nan.toml", "tau = nan\n", "tau"),
        ("negative.toml", "tau = -0.1\n", "tau"),
        ("bounds.json", "{\"k_fr\": 1e6}", "k_fr"),
        ("unknown.json", "{\"k_frr\": 1}", "k_frr"),
    ];
    for (name, text, field) in cases {
        let path = write(&dir, name, text);
        let o = quadcpg(&["simulate", "--gains", &path, "--duration", "0.1"]);
        assert_bad_input(&o, &[name, field]);
    }
    let o = quadcpg(&["simulate", "--reflexes", "tsr,bogus", "--duration", "0.1"]);
    assert_bad_input(&o, &["--reflexes", "bogus"]);
}

#[test]
fn bad_schedules_and_blends_exit_2_naming_the_field() {
    let dir = scratch("schedule-errors");
    let cases = [
        ("gain.toml", "[schedule]\nu00 = { pitch = 1.0 }\n", "u00"),
        ("signal.toml", "[schedule]\nu0 = { pich = 1.0 }\n", "pich"),
        (
            "nan.toml",
            "[schedule]\nu0 = { pitch = nan }\n",
            "schedule.u0.pitch",
        ),
        (
            "range.toml",
            "[schedule]\nu0 = { pitch = 1e6 }\n",
            "schedule.u0.pitch",
        ),
        (
            "switch.toml",
            "[schedule]\nknee_touchdown = { stumble = 0.1 }\n",
            "schedule.knee_touchdown.stumble",
        ),
        (
            "gate.toml",
            "[blend.0]\ngate = { bias = 1e3 }\nshift = { u0 = 1.0 }\n",
            "blend.0.gate.bias",
        ),
    ];
    for (name, text, field) in cases {
        let path = write(&dir, name, text);
        let simulate = quadcpg(&["simulate", "--gains", &path, "--duration", "0.1"]);
        assert_bad_input(&simulate, &[name, field]);
        let evaluate = quadcpg(&["evaluate", "--gains", &path, "--episodes", "1"]);
        assert_bad_input(&evaluate, &[name, field]);
    }
    // Tools that run no sensed robot refuse a schedule rather than ignore it, naming its Δ.
    let scheduled = write(&dir, "ok.toml", "[schedule]\nu0 = { pitch = 1.0 }\n");
    let o = quadcpg(&["cpg", "--gains", &scheduled, "--duration", "0.1"]);
    assert_bad_input(&o, &["schedule.u0.pitch", "cpg"]);
    let out = dir.join("entrainment");
    let o = quadcpg(&[
        "experiment",
        "entrainment",
        "--gains",
        &scheduled,
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_bad_input(&o, &["schedule.u0.pitch", "entrainment"]);
    assert!(!out.exists(), "nothing written for refused input");
}

#[test]
fn the_gpu_backend_runs_or_is_one_line_of_bad_input() {
    // With an adapter (lavapipe in CI) `--backend gpu` runs; without one it is bad input.
    let o = quadcpg(&[
        "simulate",
        "--backend",
        "gpu",
        "--duration",
        "0.1",
        "--json",
    ]);
    if o.status.success() {
        let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
        assert_eq!(v["summary"]["backend"], "gpu");
    } else {
        assert_bad_input(&o, &["--backend"]);
    }
}

#[test]
fn an_init_state_with_the_wrong_length_exits_2_naming_q() {
    let dir = scratch("init-state");
    let path = write(&dir, "s.json", "{\"q\": [0,0,0,0,0,0,0,0,0,0]}");
    let o = quadcpg(&["simulate", "--init-state", &path, "--duration", "0.1"]);
    assert_bad_input(&o, &["q", "11", "10"]);
}

#[test]
fn an_init_state_replaces_every_instance_s_start() {
    let dir = scratch("init-state-ok");
    let q = "[0.3, 0.21, 0, 0, 0.07, 0, 0.07, 0, 0.07, 0, 0.07]";
    let path = write(&dir, "s.json", &format!("{{\"q\": {q}}}"));
    let v = json_of(&[
        "simulate",
        "--init-state",
        &path,
        "--batch",
        "2",
        "--duration",
        "0.1",
        "--json",
    ]);
    for inst in v["instances"].as_array().unwrap() {
        let x = inst["x_start_m"].as_f64().unwrap();
        assert!((x - 0.3).abs() < 1e-6, "{x}");
    }
}

#[test]
fn the_trace_has_a_header_and_one_row_per_step() {
    let dir = scratch("trace");
    let path = dir.join("t.csv");
    let p = path.to_str().unwrap();
    let o = quadcpg(&["simulate", "--duration", "0.1", "--trace", p, "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!stderr(&o).contains("differently"), "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["summary"]["steps"], 200);
    let text = std::fs::read_to_string(&path).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 1 + 200, "header + one row per step");
    let header: Vec<&str> = lines[0].split(',').collect();
    assert_eq!(header[0], "time");
    assert!(header.contains(&"q_RH_knee") && header.contains(&"LF_ntr"));
    assert!(header.contains(&"LF_fz") && header.contains(&"RH_feed_f"));
    for row in &lines[1..] {
        assert_eq!(row.split(',').count(), header.len());
    }
    let last: Vec<f64> = lines[200].split(',').map(|x| x.parse().unwrap()).collect();
    assert!((last[0] - 0.1).abs() < 1e-4, "the last row is at t = 0.1 s");
    let distance = v["instances"][0]["distance_m"].as_f64().unwrap();
    assert_eq!(
        last[1] as f32, distance as f32,
        "the traced instance ends where the batch's instance 0 does"
    );
}

#[test]
fn a_trace_into_a_missing_directory_exits_2_before_running() {
    let o = quadcpg(&[
        "simulate",
        "--trace",
        "/nonexistent-dir/t.csv",
        "--duration",
        "0.1",
    ]);
    assert_bad_input(&o, &["--trace", "does not exist"]);
}

#[test]
fn terrain_json_lists_the_convex_corners_of_a_step() {
    let v = json_of(&["terrain", "step:0.03", "--json"]);
    assert_eq!(v["name"], "step:0.03");
    assert!(v["goal_x_m"].as_f64().unwrap() > 0.0);
    assert!(v["vertices"].as_array().unwrap().len() >= 4);
    let corners = v["convex_corners"].as_array().unwrap();
    assert_eq!(
        corners.len(),
        2,
        "a step has two convex corners: {corners:?}"
    );
    for c in corners {
        assert!((c[1].as_f64().unwrap() - 0.03).abs() < 1e-6);
    }
}

#[test]
fn a_bad_terrain_spec_exits_2_and_clobbers_nothing() {
    assert_bad_input(&quadcpg(&["terrain", "nonsense"]), &["nonsense"]);
    assert_bad_input(
        &quadcpg(&["simulate", "--terrain", "step:9", "--duration", "0.1"]),
        &["--terrain", "step:9"],
    );
    let dir = scratch("svg");
    let existing = write(&dir, "keep.svg", "keep");
    let o = quadcpg(&["terrain", "nonsense", "--svg", &existing]);
    assert_bad_input(&o, &["nonsense"]);
    assert_eq!(std::fs::read_to_string(&existing).unwrap(), "keep");
    let missing = dir.join("no-such-dir").join("x.svg");
    let o = quadcpg(&["terrain", "step:0.03", "--svg", missing.to_str().unwrap()]);
    assert_bad_input(&o, &["--svg", "does not exist"]);
    let o = quadcpg(&["terrain", "step:0.03", "--svg", &existing]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        std::fs::read_to_string(&existing)
            .unwrap()
            .starts_with("<svg")
    );
}

#[test]
fn model_mjcf_has_its_11_joints_in_the_coordinate_order_and_mjcf_ankle_a_passive_ankle_after_each_knee()
 {
    let joints_of = |args: &[&str]| -> Vec<String> {
        let o = quadcpg(args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        stdout(&o)
            .lines()
            .filter(|l| l.trim_start().starts_with("<joint"))
            .map(|l| {
                let rest = &l[l.find("name=\"").expect("a named joint") + 6..];
                rest[..rest.find('"').unwrap()].to_string()
            })
            .collect()
    };
    let coords = json_of(&["model", "--json"])["coordinates"].clone();
    let coords: Vec<String> = coords
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.as_str().unwrap().to_string())
        .collect();
    assert_eq!(coords.len(), 11);
    // `--mjcf` keeps the contract: exactly the coordinates, in order (qpos = q).
    assert_eq!(joints_of(&["model", "--mjcf"]), coords);
    // `--mjcf-ankle` adds the passive ankles (not quadcpg coordinates: its foot is massless),
    // one after each knee.
    let joints = joints_of(&["model", "--mjcf-ankle"]);
    let (ankles, rest): (Vec<String>, Vec<String>) =
        joints.iter().cloned().partition(|j| j.ends_with("_ankle"));
    assert_eq!(rest, coords);
    assert_eq!(ankles, ["LF_ankle", "RF_ankle", "LH_ankle", "RH_ankle"]);
    for leg in ["LF", "RF", "LH", "RH"] {
        let knee = joints.iter().position(|j| *j == format!("{leg}_knee"));
        assert_eq!(joints[knee.unwrap() + 1], format!("{leg}_ankle"));
    }
    // Without the ankle ([ankle] heel = toe = 0) both exports are the 11 coordinates.
    let dir = std::env::temp_dir().join(format!("quadcpg-mjcf-round-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("round-foot.toml");
    std::fs::write(&file, "[ankle]\nheel = 0.0\ntoe = 0.0\n").unwrap();
    let f = file.to_str().unwrap();
    assert_eq!(joints_of(&["model", "--mjcf-ankle", "--model", f]), coords);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn model_json_derives_the_paper_s_total_mass() {
    let v = json_of(&["model", "--json"]);
    let d = &v["derived"];
    assert!((d["total_mass_kg"].as_f64().unwrap() - 5.2).abs() < 1e-3);
    for k in [
        "leg_length_m",
        "standing_height_m",
        "leg_natural_period_s",
        "hip_reflected_inertia_kgm2",
        "knee_reflected_inertia_kgm2",
        "smallest_contact_effective_mass_kg",
    ] {
        assert!(d[k].as_f64().unwrap() > 0.0, "{k}: {}", d[k]);
    }
    // The trunk carries what the four legs leave of the 5.2 kg.
    let p = &v["parameters"];
    let leg: f64 = ["thigh_mass", "shank_mass", "foot_mass"]
        .iter()
        .map(|k| p["leg"][k].as_f64().unwrap())
        .sum();
    assert!((p["trunk"]["mass"].as_f64().unwrap() + 4.0 * leg - 5.2).abs() < 1e-4);
}

#[test]
fn model_toml_is_a_template_that_loads_back_unchanged() {
    let dir = scratch("model-toml");
    let o = quadcpg(&["model", "--toml"]);
    assert!(o.status.success());
    let path = write(&dir, "m.toml", &stdout(&o));
    let a = json_of(&["model", "--model", &path, "--json"]);
    let b = json_of(&["model", "--json"]);
    assert_eq!(a, b);
}

#[test]
fn cpg_with_table_1_oscillates_and_with_strong_mutual_inhibition_does_not() {
    let v = json_of(&["cpg", "--json"]);
    assert_eq!(v["oscillates"], true);
    assert!(v["period_s"].as_f64().unwrap() > 0.0);
    assert!(v["y_max"].as_f64().unwrap() > 0.0);
    assert!(v["ntr_min"].as_f64().unwrap() < 0.0 && v["ntr_max"].as_f64().unwrap() > 0.0);
    assert!(
        v["network_period_s"].as_f64().unwrap() > v["period_s"].as_f64().unwrap(),
        "the trot links slow the network: {v}"
    );
    // The oscillator's equations are invariant under scaling both time constants together:
    // twice τ and τ' give twice the period.
    let (tau, tau_prime) = (
        v["gains"]["tau"].as_f64().unwrap(),
        v["gains"]["tau_prime"].as_f64().unwrap(),
    );
    let slow = json_of(&[
        "cpg",
        "--tau",
        &(2.0 * tau).to_string(),
        "--tau-prime",
        &(2.0 * tau_prime).to_string(),
        "--duration",
        "20",
        "--json",
    ]);
    let ratio = slow["period_s"].as_f64().unwrap() / v["period_s"].as_f64().unwrap();
    assert!((ratio - 2.0).abs() < 0.02, "period ratio {ratio}: {slow}");
    let v = json_of(&["cpg", "--w-fe", "-3", "--json"]);
    assert_eq!(v["oscillates"], false, "|w_fe| > 1 + beta: {v}");
    assert_eq!(v["period_s"], Value::Null);
    assert_eq!(v["network_period_s"], Value::Null);
    assert_eq!(v["gains"]["w_fe"], -3.0);
    assert_bad_input(&quadcpg(&["cpg", "--tau", "-1"]), &["--tau", "tau"]);
}

#[test]
fn bench_reports_its_throughput() {
    let v = json_of(&[
        "bench",
        "--batch",
        "8",
        "--steps",
        "50",
        "--backend",
        "cpu",
        "--json",
    ]);
    assert_eq!(v["batch"], 8);
    assert_eq!(v["steps"], 50);
    assert_eq!(v["backend"], "cpu");
    assert!(v["adapter"].is_string());
    // Eight robots walking on flat ground for 50 steps: none freezes, so every step is taken,
    // and the rate is the steps over the wall time.
    assert_eq!(v["frozen"], 0);
    assert_eq!(v["instance_steps"], 8 * 50);
    let wall = v["wall_s"].as_f64().unwrap();
    assert!(wall > 0.0);
    let rate = v["instance_steps_per_s"].as_f64().unwrap();
    assert!(
        (rate * wall - 400.0).abs() < 1e-6 * 400.0,
        "{rate} × {wall} s"
    );
}

/// `bench --compare` of 20 robots for 300 steps on random terrain on the SSE2 lanes, with
/// `extra` arguments.
fn bench_compare_sse2(extra: &[&str]) -> Value {
    let mut args = vec![
        "bench",
        "--batch",
        "20",
        "--steps",
        "300",
        "--backend",
        "cpu",
        "--simd",
        "sse2",
        "--compare",
        "--terrain",
        "random:3:0.8",
        "--json",
    ];
    args.extend_from_slice(extra);
    json_of(&args)
}

#[test]
fn bench_compare_times_the_scalar_path_beside_the_lanes_with_identical_results() {
    let v = bench_compare_sse2(&[]);
    assert_eq!(v["lanes"], 16);
    assert_eq!(v["simd"], "sse2");
    assert!(v["adapter"].as_str().unwrap().contains("16 lanes (SSE2)"));
    let c = &v["compare"];
    assert_eq!(c["identical"], true, "{v}");
    assert!(c["scalar_instance_steps_per_s"].as_f64().unwrap() > 0.0);
    let ratio = c["lanes_vs_scalar"].as_f64().unwrap();
    let want = v["instance_steps_per_s"].as_f64().unwrap()
        / c["scalar_instance_steps_per_s"].as_f64().unwrap();
    assert!((ratio - want).abs() <= 1e-9 * want, "{ratio} vs {want}");
    // --simd none is the scalar path itself.
    let v = json_of(&[
        "bench",
        "--batch",
        "4",
        "--steps",
        "20",
        "--backend",
        "cpu",
        "--simd",
        "none",
        "--json",
    ]);
    assert_eq!(v["lanes"], 1);
    assert_eq!(v["simd"], "none");
    assert!(v["adapter"].as_str().unwrap().contains("scalar"));
}

#[test]
fn bench_times_a_scheduled_table_and_its_lanes_match_the_scalar_path() {
    let dir = scratch("bench-gains");
    let gains = write(
        &dir,
        "scheduled.toml",
        "[schedule]\nu0 = { pitch = 5.0, stumble = 1.0 }\n[blend.0]\ngate = { bias = 0.5, pitch = 2.0 }\nshift = { k_tsr = 3.0 }\n",
    );
    let v = bench_compare_sse2(&["--gains", &gains]);
    assert_eq!(v["scheduled"], true, "{v}");
    assert_eq!(v["gains"], gains.as_str());
    assert_eq!(v["compare"]["identical"], true, "{v}");
    let plain = json_of(&[
        "bench",
        "--batch",
        "4",
        "--steps",
        "20",
        "--backend",
        "cpu",
        "--json",
    ]);
    assert_eq!(plain["scheduled"], false);
    assert!(plain["gains"].is_null());
    let bad = write(&dir, "bad.toml", "[schedule]\nu0 = { pich = 1.0 }\n");
    assert_bad_input(
        &quadcpg(&["bench", "--backend", "cpu", "--gains", &bad]),
        &["bad.toml", "schedule.u0.pich"],
    );
}

#[test]
fn bench_simd_and_compare_bad_input_exits_2_naming_the_flag() {
    assert_bad_input(
        &quadcpg(&["bench", "--backend", "cpu", "--simd", "neon"]),
        &["--simd neon", "auto, none, sse2, avx2 or avx512"],
    );
    assert_bad_input(
        &quadcpg(&["bench", "--backend", "gpu", "--compare"]),
        &["--compare", "--backend cpu"],
    );
    assert_bad_input(
        &quadcpg(&["bench", "--simd", "avx2"]),
        &["--simd", "--backend cpu"],
    );
}

#[test]
fn simd_auto_picks_the_fastest_timed_path_and_quadcpg_simd_overrides_it() {
    let v = json_of(&[
        "bench",
        "--batch",
        "8",
        "--steps",
        "20",
        "--backend",
        "cpu",
        "--json",
    ]);
    let pick = &v["simd_pick"];
    assert_eq!(pick["by"], "measurement", "{v}");
    let timings = pick["timings"].as_array().unwrap();
    assert!(!timings.is_empty(), "{v}");
    // The widest path (listed last) unless another's fastest round takes under 0.75 of its.
    let best = |t: &Value| t["best_s"].as_f64().unwrap();
    let widest = timings.last().unwrap();
    let fastest = timings
        .iter()
        .min_by(|a, b| best(a).total_cmp(&best(b)))
        .unwrap();
    let want = if best(fastest) < 0.75 * best(widest) {
        fastest
    } else {
        widest
    };
    assert_eq!(pick["picked"], want["simd"], "{v}");
    assert_eq!(v["simd"], pick["picked"]);
    // The environment names the path without timing; --simd names it over the environment.
    let env = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_quadcpg"))
            .args(args)
            .env("QUADCPG_SIMD", "sse2")
            .output()
            .unwrap()
    };
    let o = env(&[
        "bench",
        "--batch",
        "4",
        "--steps",
        "10",
        "--backend",
        "cpu",
        "--json",
    ]);
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["simd"], "sse2");
    assert_eq!(v["simd_pick"]["by"], "QUADCPG_SIMD");
    assert!(v["simd_pick"]["timings"].as_array().unwrap().is_empty());
    let o = env(&[
        "bench",
        "--batch",
        "4",
        "--steps",
        "10",
        "--backend",
        "cpu",
        "--simd",
        "none",
        "--json",
    ]);
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["simd"], "none");
    assert_eq!(v["simd_pick"]["by"], "--simd");
    let o = Command::new(env!("CARGO_BIN_EXE_quadcpg"))
        .args(["bench", "--batch", "4", "--steps", "10", "--backend", "cpu"])
        .env("QUADCPG_SIMD", "neon")
        .output()
        .unwrap();
    assert_bad_input(
        &o,
        &["QUADCPG_SIMD=neon", "auto, none, sse2, avx2 or avx512"],
    );
}

#[test]
fn section3_experiments_refuse_flags_they_cannot_honour_and_write_nothing() {
    let dir = std::env::temp_dir().join(format!("quadcpg-s3-refuse-{}", std::process::id()));
    let out = dir.to_str().unwrap();
    for name in ["entrainment", "leg-length", "cpg-period"] {
        let o = quadcpg(&["experiment", name, "--seed", "3", "--out", out]);
        assert_bad_input(&o, &["--seed 3", name, "takes no seed"]);
    }
    assert!(!dir.exists(), "a refused experiment created {out}");
}

#[test]
fn experiment_entrainment_runs_on_the_chosen_backend_and_honours_threads() {
    // Fig. 4 steps the robot through the backend (no pendulum of its own): `--threads` and
    // `--backend cpu` are taken, and the JSON rows are the same for 1 and 2 threads.
    let rows = |threads: &str| {
        let dir = scratch(&format!("entrain-{threads}"));
        let v = json_of(&[
            "experiment",
            "entrainment",
            "--backend",
            "cpu",
            "--threads",
            threads,
            "--duration",
            "10",
            "--out",
            dir.join("e").to_str().unwrap(),
            "--json",
        ]);
        v["rows"].clone()
    };
    let one = rows("1");
    assert_eq!(one, rows("2"));
    let halves: Vec<f64> = one
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["half_period_s"].as_f64().unwrap())
        .collect();
    assert_eq!(halves.len(), 9);
    assert!(halves.windows(2).all(|w| w[1] < w[0]), "{halves:?}");
}

#[test]
fn usage_errors_exit_2_on_one_line() {
    let o = quadcpg(&["simulate", "--fix-bse"]);
    assert_bad_input(&o, &["--fix-bse"]);
    let o = quadcpg(&["simulate", "--duration", "nan"]);
    assert_bad_input(&o, &["--duration"]);
    assert_bad_input(&quadcpg(&[]), &["simulate"]);
}

#[test]
fn experiment_ablation_json_has_a_row_per_reflex_set_and_terrain() {
    let v = json_of(&[
        "experiment",
        "ablation",
        "--starts",
        "2",
        "--duration",
        "0.5",
        "--json",
    ]);
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 4 * 7);
    for r in rows {
        for k in ["reflexes", "terrain", "crossed_rate", "mean_time_s"] {
            assert!(r.get(k).is_some(), "row lacks {k}: {r}");
        }
        let rate = r["crossed_rate"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&rate));
        // Half a second is too short to reach any goal line (the nearest is 1.8 m away).
        assert_eq!(rate, 0.0);
        assert!(r["mean_time_s"].is_null());
    }
    assert_eq!(rows[0]["reflexes"], "tsr");
    assert_eq!(rows[27]["reflexes"], "all");
    assert_eq!(rows[27]["terrain"], "course");
}

#[test]
fn experiment_ablation_takes_its_rows_and_columns_and_each_cell_is_simulates_batch() {
    // Eight seconds: flat ground is crossed and held; the 5 cm step makes some starts fall and
    // leaves others standing in front of it.
    let v = json_of(&[
        "experiment",
        "ablation",
        "--starts",
        "4",
        "--duration",
        "8",
        "--seed",
        "3",
        "--backend",
        "cpu",
        "--terrain",
        "flat",
        "--terrain",
        "step:0.05",
        "--terrain",
        "random:5:0.6",
        "--reflex-set",
        "tsr",
        "--reflex-set",
        "tsr,vsr,tr",
        "--json",
    ]);
    assert_eq!(
        v["terrains"],
        serde_json::json!(["flat", "step:0.05", "random:5:0.6"])
    );
    assert_eq!(v["reflex_sets"], serde_json::json!(["tsr", "tsr,vsr,tr"]));
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 6);
    let cell = |k: usize| (rows[k]["reflexes"].clone(), rows[k]["terrain"].clone());
    assert_eq!(
        cell(1),
        (serde_json::json!("tsr"), serde_json::json!("step:0.05"))
    );
    assert_eq!(
        cell(3),
        (serde_json::json!("tsr,vsr,tr"), serde_json::json!("flat"))
    );
    for r in rows {
        let f = |k: &str| r[k].as_f64().unwrap();
        let successes = r["successes"].as_u64().unwrap();
        assert_eq!(f("success_rate"), successes as f64 / 4.0, "{r}");
        let [lo, hi] = [
            r["ci95"][0].as_f64().unwrap(),
            r["ci95"][1].as_f64().unwrap(),
        ];
        assert!(
            lo <= f("success_rate") && f("success_rate") <= hi && hi - lo > 0.2,
            "{r}"
        );
        // A start succeeds, falls, or is left standing (none diverges here).
        let sum = f("success_rate") + f("fell_rate") + f("stalled_rate");
        assert!((sum - 1.0).abs() < 1e-6, "{r}");
        // The cell is `simulate` on the same starts.
        let sim = json_of(&[
            "simulate",
            "--batch",
            "4",
            "--seed",
            "3",
            "--duration",
            "8",
            "--backend",
            "cpu",
            "--terrain",
            r["terrain"].as_str().unwrap(),
            "--reflexes",
            r["reflexes"].as_str().unwrap(),
            "--json",
        ]);
        assert_eq!(
            sim["summary"]["success_rate"].as_f64().unwrap(),
            f("success_rate"),
            "{r}"
        );
        // One Wilson interval: simulate reports the ablation's, count and bounds alike.
        assert_eq!(sim["summary"]["successes"], r["successes"], "{r}");
        assert_eq!(sim["summary"]["ci95"], r["ci95"], "{r}");
        // And the crossing times, which differ between any two terrains a start could walk (a
        // random column gives start i its own terrain, as simulate does). The ablation stops an
        // episode once it is decided, so distances and late falls are not compared.
        let times: Vec<f64> = sim["instances"]
            .as_array()
            .unwrap()
            .iter()
            .filter_map(|i| i["t_cross_s"].as_f64())
            .collect();
        match r["mean_time_s"].as_f64() {
            None => assert!(times.is_empty(), "{times:?} vs {r}"),
            Some(t) => {
                let mean = times.iter().sum::<f64>() / times.len() as f64;
                assert!((mean - t).abs() < 1e-4, "{times:?} vs {r}");
            }
        }
    }
    assert_eq!(rows[3]["success_rate"], 1.0, "tsr,vsr,tr on flat ground");
    let any = |k: &str| rows.iter().any(|r| r[k].as_f64().unwrap() > 0.0);
    assert!(any("fell_rate") && any("stalled_rate"), "{rows:?}");
    assert_bad_input(
        &quadcpg(&["experiment", "ablation", "--terrain", "stairs:3"]),
        &["--terrain", "stairs:3"],
    );
    assert_bad_input(
        &quadcpg(&["experiment", "ablation", "--reflex-set", "tsr,nope"]),
        &["--reflex-set", "nope"],
    );
    assert_bad_input(
        &quadcpg(&["experiment", "entrainment", "--terrain", "flat"]),
        &["--terrain", "ablation"],
    );
}

#[test]
fn experiment_with_an_unknown_name_is_bad_input() {
    let o = quadcpg(&["experiment", "nonsense"]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn experiment_sensitivity_writes_its_files_and_the_tornado_maps_back_to_the_json() {
    let dir = scratch("sensitivity");
    let out = dir.join("sens");
    let out_s = out.to_string_lossy().into_owned();
    // Six seconds: long enough for instance 0 to cross flat ground (4.4 s), not the course.
    let v = json_of(&[
        "experiment",
        "sensitivity",
        "--values",
        "hip_motor.damping",
        "--lhs",
        "3",
        "--starts",
        "1",
        "--duration",
        "6",
        "--span",
        "0.3",
        "--backend",
        "cpu",
        "--out",
        &out_s,
        "--json",
    ]);
    let sweep = &v["values"][0];
    assert_eq!(sweep["name"], "hip_motor.damping");
    assert_eq!(sweep["factors"].as_array().unwrap().len(), 7);
    assert_eq!(v["baseline"]["flat_rate"], 1.0, "instance 0 crosses flat");
    assert_eq!(
        v["baseline"]["course_rate"], 0.0,
        "6 s is too short for the course"
    );
    assert!(sweep["course_range"].is_null());
    // The hip damping's knife-edge: ±10% already loses the gait.
    let range = sweep["flat_range"].as_array().unwrap();
    let (lo, hi) = (range[0].as_f64().unwrap(), range[1].as_f64().unwrap());
    assert!(
        lo <= 1.0 && hi >= 1.0,
        "the range holds the default: {range:?}"
    );
    assert_eq!(v["lhs"].as_array().unwrap().len(), 3);
    let csv = std::fs::read_to_string(out.join("sensitivity.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 7, "header + one row per factor");
    let svg = std::fs::read_to_string(out.join("sensitivity.svg")).unwrap();
    let needle = format!(
        "data-value=\"hip_motor.damping\" data-range=\"{} {}\"",
        range[0].as_f64().unwrap() as f32,
        range[1].as_f64().unwrap() as f32
    );
    assert!(
        svg.contains(&needle),
        "the SVG's bar is the JSON's range: {needle}"
    );
    let summary = std::fs::read_to_string(out.join("summary.md")).unwrap();
    let row = format!("| `hip_motor.damping` | {} |", sweep["default"]);
    assert!(summary.contains(&row), "{row} in {summary}");
    assert_eq!(
        std::fs::read_to_string(out.join("lhs.csv"))
            .unwrap()
            .lines()
            .count(),
        1 + 3
    );
}

#[test]
fn sensitivity_flags_are_checked_and_refused_elsewhere() {
    assert_bad_input(
        &quadcpg(&["experiment", "sensitivity", "--values", "trunk.colour"]),
        &["--values", "trunk.colour", "hip_motor.damping"],
    );
    assert_bad_input(
        &quadcpg(&["experiment", "sensitivity", "--span", "1.5"]),
        &["--span", "(0, 1)"],
    );
    assert_bad_input(
        &quadcpg(&["experiment", "ablation", "--lhs", "4"]),
        &["--lhs", "sensitivity"],
    );
}

/// The `values` list of the `<animate>` inside the element with `id`.
fn animated_values(svg: &str, id: &str) -> Vec<Vec<(f64, f64)>> {
    let at = svg.find(&format!("id=\"{id}\"")).expect("element present");
    let rest = &svg[at..];
    let v = rest.find("values=\"").expect("animated") + 8;
    let end = rest[v..].find('"').unwrap();
    rest[v..v + end]
        .split(';')
        .map(|frame| {
            frame
                .split_whitespace()
                .map(|p| {
                    let (x, y) = p.split_once(',').unwrap();
                    (x.parse().unwrap(), y.parse().unwrap())
                })
                .collect()
        })
        .collect()
}

/// The trace row of each keyframe of an animation (`data-frame-steps`).
fn frame_steps(svg: &str) -> Vec<usize> {
    attr(svg, "data-frame-steps")
        .split(' ')
        .map(|s| s.parse().unwrap())
        .collect()
}

fn attr<'a>(svg: &'a str, name: &str) -> &'a str {
    let a = svg.find(&format!("{name}=\"")).expect("attribute present") + name.len() + 2;
    &svg[a..a + svg[a..].find('"').unwrap()]
}

#[test]
fn simulate_animate_keyframes_map_back_to_the_trace() {
    let dir = scratch("animate");
    let svg_path = dir.join("walk.svg");
    let csv_path = dir.join("walk.csv");
    let o = quadcpg(&[
        "simulate",
        "--terrain",
        "step:0.02",
        "--duration",
        "1.0",
        "--backend",
        "cpu",
        "--animate",
        svg_path.to_str().unwrap(),
        "--trace",
        csv_path.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let svg = std::fs::read_to_string(&svg_path).unwrap();
    assert!(svg.starts_with("<svg xmlns=\"http://www.w3.org/2000/svg\""));
    assert!(svg.trim_end().ends_with("</svg>"));
    let (header, rows) = csv_numbers(&std::fs::read_to_string(&csv_path).unwrap());
    let col = |n: &str| header.iter().position(|h| h == n).unwrap();
    let steps = frame_steps(&svg);
    let times: Vec<f64> = attr(&svg, "data-frame-times")
        .split(' ')
        .map(|s| s.parse().unwrap())
        .collect();
    // 1 s at 0.04 s per frame: 25 keyframes, every 80th step of 0.5 ms.
    assert_eq!(steps.len(), 25);
    assert_eq!(steps[1] - steps[0], 80);
    let trunk = animated_values(&svg, "trunk");
    let legs: Vec<_> = ["LF", "RF", "LH", "RH"]
        .iter()
        .map(|l| animated_values(&svg, &format!("leg-{l}")))
        .collect();
    assert_eq!(trunk.len(), steps.len());
    for (k, &r) in steps.iter().enumerate() {
        let row = &rows[r];
        assert!((times[k] - row[col("time")]).abs() < 1e-4, "frame {k} time");
        // The trunk's centre is (q_x, q_z) (SVG y = -z), its long side has the trunk's pitch.
        let c = trunk[k]
            .iter()
            .fold((0.0, 0.0), |a, p| (a.0 + p.0 / 4.0, a.1 + p.1 / 4.0));
        assert!((c.0 - row[col("q_x")]).abs() < 2e-4, "frame {k}: x {c:?}");
        assert!((-c.1 - row[col("q_z")]).abs() < 2e-4, "frame {k}: z {c:?}");
        let (front, rear) = (trunk[k][0], trunk[k][3]);
        let pitch = (-(front.1 - rear.1)).atan2(front.0 - rear.0);
        assert!(
            (pitch.abs() - row[col("q_pitch")].abs()).abs() < 2e-3,
            "frame {k}: pitch {pitch} vs {}",
            row[col("q_pitch")]
        );
        // Each leg is hip, knee, foot: a 0.15 m thigh and a 0.15 m shank.
        for leg in &legs {
            let p = &leg[k];
            assert_eq!(p.len(), 3);
            let d =
                |a: (f64, f64), b: (f64, f64)| ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt();
            assert!((d(p[0], p[1]) - 0.15).abs() < 5e-4 && (d(p[1], p[2]) - 0.15).abs() < 5e-4);
        }
    }
    // Bad output path: exit 2, nothing written.
    let o = quadcpg(&[
        "simulate",
        "--duration",
        "0.1",
        "--animate",
        dir.join("no/such/dir/a.svg").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--animate"), "{}", stderr(&o));
}

/// The `values` of the `<animate attributeName="{attribute}">` inside the element with `id`.
fn animated_numbers(svg: &str, id: &str, attribute: &str) -> Vec<f64> {
    let at = svg.find(&format!("id=\"{id}\"")).expect("element present");
    let rest = &svg[at..at + rest_end(&svg[at..])];
    let a = rest
        .find(&format!("attributeName=\"{attribute}\""))
        .expect("attribute animated");
    let v = rest[a..].find("values=\"").unwrap() + a + 8;
    let end = rest[v..].find('"').unwrap();
    rest[v..v + end]
        .split(';')
        .map(|x| x.parse().unwrap())
        .collect()
}

/// Where the element starting `svg` closes.
fn rest_end(svg: &str) -> usize {
    svg.find("</rect>").unwrap_or(svg.len())
}

#[test]
fn the_animations_bars_show_each_signal_and_each_scheduled_gain_as_the_trace_says() {
    use optimizer::plot::animation::{BAR_W, BAR_X};
    let dir = scratch("animate-bars");
    let (svg_path, csv_path) = (dir.join("walk.svg"), dir.join("walk.csv"));
    scheduled_walk(
        &dir,
        &[
            "--animate",
            svg_path.to_str().unwrap(),
            "--trace",
            csv_path.to_str().unwrap(),
        ],
    );
    let svg = std::fs::read_to_string(&svg_path).unwrap();
    let (header, rows) = csv_numbers(&std::fs::read_to_string(&csv_path).unwrap());
    let col = |n: &str| header.iter().position(|h| h == n).unwrap();
    let steps = frame_steps(&svg);
    assert_eq!(svg.matches("data-signal=").count(), 7, "a bar per signal");
    assert_eq!(
        svg.matches("data-gain=").count(),
        2,
        "a bar per moved gain, no other"
    );
    // A gain's bar is its value within its bounds, a full bar at the upper one.
    let u0 = animated_numbers(&svg, "bar-gain-u0", "width");
    assert_eq!(u0.len(), steps.len());
    let (lo, hi) = engine::GainId::u0.bounds();
    for (k, &r) in steps.iter().enumerate() {
        let shown = f64::from(lo) + u0[k] / f64::from(BAR_W) * f64::from(hi - lo);
        let ran = rows[r][col("gain_u0")];
        assert!(
            (shown - ran).abs() < 1e-3,
            "frame {k}: u0 {shown} against {ran}"
        );
    }
    assert!(
        u0.iter().any(|w| (w - u0[0]).abs() > 1e-3),
        "the step ahead moves the drive's bar"
    );
    // A signal's bar runs from the centre line, right when positive, as its value over its
    // scale.
    let pitch = engine::senses::SIGNALS[engine::senses::SignalId::Pitch as usize];
    let (xs, ws) = (
        animated_numbers(&svg, "bar-signal-pitch", "x"),
        animated_numbers(&svg, "bar-signal-pitch", "width"),
    );
    let centre = f64::from(BAR_X + 0.5 * BAR_W);
    for (k, &r) in steps.iter().enumerate() {
        let signed = if xs[k] < centre - 1e-6 { -ws[k] } else { ws[k] };
        let shown = signed / (0.5 * f64::from(BAR_W)) * f64::from(pitch.scale);
        let sensed =
            rows[r][col("sensed_pitch")].clamp(-f64::from(pitch.scale), f64::from(pitch.scale));
        assert!(
            (shown - sensed).abs() < 1e-4 * f64::from(pitch.scale) + 1e-4,
            "frame {k}: pitch {shown} against {sensed}"
        );
    }
}

#[test]
fn a_trace_on_the_gpu_backend_is_the_gpu_run() {
    let dir = scratch("gpu-trace");
    let trace = |backend: &str| {
        let csv = dir.join(format!("{backend}.csv"));
        let o = quadcpg(&[
            "simulate",
            "--backend",
            backend,
            "--duration",
            "0.3",
            "--json",
            "--trace",
            csv.to_str().unwrap(),
        ]);
        (o, csv)
    };
    let (o, gpu_csv) = trace("gpu");
    if o.status.code() == Some(2) && stderr(&o).contains("--backend") {
        assert!(
            !std::env::var("QUADCPG_REQUIRE_GPU").is_ok_and(|v| v == "1"),
            "QUADCPG_REQUIRE_GPU=1 but no adapter: {}",
            stderr(&o)
        );
        eprintln!("skipped: no GPU adapter");
        return;
    }
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("show the gpu run"), "{}", stderr(&o));
    assert!(!stderr(&o).contains("ended differently"), "{}", stderr(&o));
    let (c, cpu_csv) = trace("cpu");
    assert!(c.status.success(), "{}", stderr(&c));
    let last = |path: &std::path::Path| -> Vec<f64> {
        let text = std::fs::read_to_string(path).unwrap();
        assert_eq!(text.lines().count(), 1 + 600, "a row per step");
        let row = text.lines().last().unwrap();
        row.split(',').map(|v| v.parse().unwrap()).collect()
    };
    let (g, cpu) = (last(&gpu_csv), last(&cpu_csv));
    // The trace ends where the GPU's batch run ended: its trunk x (column 1, instance 0 starts at
    // x = 0) is the distance the GPU's JSON reports.
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let gpu_distance = v["instances"][0]["distance_m"].as_f64().unwrap();
    assert_eq!(g[1] as f32, gpu_distance as f32);
    let cv: serde_json::Value = serde_json::from_slice(&c.stdout).unwrap();
    assert_eq!(
        cpu[1] as f32,
        cv["instances"][0]["distance_m"].as_f64().unwrap() as f32
    );
    // Both walk the same gait, within the parity tolerances.
    for (k, (a, b)) in g.iter().zip(&cpu).enumerate().skip(1).take(22) {
        assert!((a - b).abs() < 1e-2, "column {k}: gpu {a} cpu {b}");
    }
}

#[test]
fn a_push_shows_in_the_trace_in_its_window_and_pushes_the_robot_forward() {
    let dir = scratch("push");
    let path = dir.join("t.csv");
    let p = path.to_str().unwrap();
    let o = quadcpg(&[
        "simulate",
        "--duration",
        "3",
        "--push",
        "0.8@2",
        "--trace",
        p,
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["summary"]["push"]["dv"], 0.8);
    assert_eq!(v["summary"]["push"]["at"], 2.0);
    let text = std::fs::read_to_string(&path).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let header: Vec<&str> = lines[0].split(',').collect();
    let col = header.iter().position(|h| *h == "push_force").unwrap();
    let pushed: Vec<f64> = lines[1..]
        .iter()
        .map(|r| r.split(',').nth(col).unwrap().parse::<f64>().unwrap())
        .collect();
    // Row k is after step k + 1 (steps taken before it: k): the window is steps 4000..4200.
    let on: Vec<usize> = (0..pushed.len()).filter(|&k| pushed[k] != 0.0).collect();
    assert_eq!(on.len(), 200, "0.1 s of pushing");
    assert_eq!(on[0], 4000);
    let mass = 5.2;
    assert!(
        (pushed[4000] - mass * 0.8 / 0.1).abs() < 0.05,
        "{}",
        pushed[4000]
    );
    // A push of zero is the run without one, bit for bit.
    let plain = json_of(&["simulate", "--duration", "3", "--json"]);
    let zero = json_of(&["simulate", "--duration", "3", "--push", "0@2", "--json"]);
    assert_eq!(plain["instances"], zero["instances"]);
}

#[test]
fn pushes_friction_and_payload_change_the_walk_per_instance_from_the_seed() {
    let base = [
        "simulate",
        "--duration",
        "4",
        "--batch",
        "3",
        "--seed",
        "5",
        "--json",
    ];
    let plain = json_of(&base);
    for extra in [
        vec!["--push", "-0.6"],
        vec!["--friction", "0.2"],
        vec!["--payload", "1.5"],
    ] {
        let args: Vec<&str> = base.iter().copied().chain(extra.iter().copied()).collect();
        let v = json_of(&args);
        let d0 = plain["instances"][1]["distance_m"].as_f64().unwrap();
        let d1 = v["instances"][1]["distance_m"].as_f64().unwrap();
        assert!(
            (d0 - d1).abs() > 1e-4,
            "{extra:?} changed nothing: {d0} vs {d1}"
        );
    }
    // A drawn push time is instance i's whatever the batch: instance 1 of 3 is instance 1 of 2.
    let two = json_of(&[
        "simulate",
        "--duration",
        "4",
        "--batch",
        "2",
        "--seed",
        "5",
        "--push",
        "-0.6",
        "--json",
    ]);
    let three = json_of(&[
        "simulate",
        "--duration",
        "4",
        "--batch",
        "3",
        "--seed",
        "5",
        "--push",
        "-0.6",
        "--json",
    ]);
    assert_eq!(
        two["instances"][1]["distance_m"],
        three["instances"][1]["distance_m"]
    );
}

#[test]
fn bad_pushes_friction_and_payloads_exit_2_naming_the_flag() {
    for (args, needles) in [
        (vec!["--push", "abc"], vec!["--push", "DV[@T]"]),
        (vec!["--push", "0.5@x"], vec!["--push", "after '@'"]),
        (
            vec!["--push", "0.5@9.95", "--duration", "10"],
            vec!["--push", "outside the episode"],
        ),
        (
            vec!["--push", "0.5", "--duration", "2"],
            vec!["--push", "drawn from [2, 3] s"],
        ),
        (vec!["--friction", "0"], vec!["--friction", "positive"]),
        (vec!["--friction", "-0.3"], vec!["--friction", "positive"]),
        (vec!["--payload", "-4"], vec!["--payload", "no mass"]),
        // A typo of a power of ten is refused, not run: 1e9 for 1.0.
        (vec!["--push", "1e9"], vec!["--push", "outside [-3, 3] m/s"]),
        (
            vec!["--push", "-3.5@2"],
            vec!["--push", "outside [-3, 3] m/s"],
        ),
        (
            vec!["--friction", "80"],
            vec!["--friction", "outside [0.01, 2]"],
        ),
        (
            vec!["--payload", "1e6"],
            vec!["--payload", "outside [", "times the"],
        ),
        (
            vec!["--terrain", "step:2"],
            vec!["--terrain", "outside (0, 0.15] m"],
        ),
    ] {
        let mut a = vec!["simulate"];
        a.extend(args.iter().copied());
        let o = quadcpg(&a);
        assert_bad_input(&o, &needles);
    }
    // Heights against the leg: a 15 cm step is ground for the model's 30 cm leg, not for a
    // 10 cm one.
    let dir = scratch("short-leg");
    let short = dir.join("short.toml");
    std::fs::write(&short, "[leg]\nthigh_length = 0.05\nshank_length = 0.05\n").unwrap();
    let short = short.to_str().unwrap();
    for (terrain, refused) in [
        ("step:0.15", true),
        ("drop:0.12", true),
        ("step:0.08", false),
    ] {
        let o = quadcpg(&[
            "simulate",
            "--model",
            short,
            "--terrain",
            terrain,
            "--duration",
            "0.1",
        ]);
        if refused {
            assert_bad_input(
                &o,
                &["--terrain", terrain, "more than the model's leg", "0.1 m"],
            );
        } else {
            assert!(o.status.success(), "{terrain}: {}", stderr(&o));
        }
    }
}

#[test]
fn an_animation_draws_the_push_while_it_acts_and_not_otherwise() {
    let dir = scratch("animate-push");
    let svg = dir.join("a.svg");
    let o = quadcpg(&[
        "simulate",
        "--duration",
        "3",
        "--push",
        "-0.8@2",
        "--animate",
        svg.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&svg).unwrap();
    let at = text.find("data-push-frames=\"").expect("a push line") + 18;
    let frames: Vec<usize> = text[at..text[at..].find('"').unwrap() + at]
        .split(' ')
        .map(|k| k.parse().unwrap())
        .collect();
    // Keyframes every 0.04 s: the push from 2.0 s for 0.1 s is on in frames 50, 51, 52.
    assert_eq!(frames, [50, 51, 52]);
    let lines = animated_values(&text, "push");
    for (k, pts) in lines.iter().enumerate() {
        let len = pts[1].0 - pts[0].0;
        if frames.contains(&k) {
            assert!(len < -0.05, "frame {k}: a backward push points back: {len}");
        } else {
            assert_eq!(len, 0.0, "frame {k}: no push, no line");
        }
    }
    // Without a push there is no push line at all.
    let plain = dir.join("b.svg");
    let o = quadcpg(&[
        "simulate",
        "--duration",
        "1",
        "--animate",
        plain.to_str().unwrap(),
    ]);
    assert!(o.status.success());
    assert!(
        !std::fs::read_to_string(&plain)
            .unwrap()
            .contains("id=\"push\"")
    );
}

#[test]
fn docs_wilson_is_the_interval_every_table_reports() {
    // Known values of the Wilson score interval at z = 1.96 (Newcombe 1998, Table I: 0/10 and
    // 5/10), clamped to [0, 1].
    let v = json_of(&["docs", "wilson", "5", "10"]);
    let ci: Vec<f64> = serde_json::from_value(v["ci95"].clone()).unwrap();
    assert!(
        (ci[0] - 0.2366).abs() < 1e-4 && (ci[1] - 0.7634).abs() < 1e-4,
        "{v}"
    );
    let v = json_of(&["docs", "wilson", "0", "10"]);
    assert_eq!(v["ci95"][0].as_f64(), Some(0.0));
    assert!(
        (v["ci95"][1].as_f64().unwrap() - 0.2775).abs() < 1e-4,
        "{v}"
    );
    // The same interval simulate gives its count.
    let sim = json_of(&[
        "simulate",
        "--batch",
        "6",
        "--duration",
        "6",
        "--backend",
        "cpu",
        "--json",
    ]);
    let k = sim["summary"]["successes"].as_u64().unwrap().to_string();
    let w = json_of(&["docs", "wilson", &k, "6"]);
    assert_eq!(w["ci95"], sim["summary"]["ci95"]);
    for bad in [["3", "2"], ["1", "0"]] {
        assert_bad_input(
            &quadcpg(&["docs", "wilson", bad[0], bad[1]]),
            &["docs wilson", "SUCCESSES <= N"],
        );
    }
}
