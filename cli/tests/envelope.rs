//! `quadcpg experiment envelope`: its points are `simulate`'s on the same starts, the same on any
//! thread count; a grid that still holds at its end is widened to the edge or the family's
//! limit; bad input is one line and exit 2 before anything runs.

use std::process::{Command, Output};

use serde_json::Value;

fn quadcpg(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_quadcpg"))
        .args(args)
        .env("NODEVICE_SELECT", "1")
        .output()
        .expect("the binary runs")
}

fn json_of(args: &[&str]) -> Value {
    let o = quadcpg(args);
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&o.stdout).expect("one JSON object")
}

const STARTS: &str = "6";
const DURATION: &str = "8";

/// `experiment envelope --json` of `families` on 2-point default grids, `STARTS` starts of
/// `duration` s each.
fn envelope_args<'a>(families: &[&'a str], duration: &'a str) -> Vec<&'a str> {
    let mut a = vec![
        "experiment",
        "envelope",
        "--starts",
        STARTS,
        "--points",
        "2",
        "--duration",
        duration,
        "--backend",
        "cpu",
        "--json",
    ];
    for f in families {
        a.extend(["--family", *f]);
    }
    a
}

/// The envelope of `families` on 2-point default grids, kept fixed (`--fixed-grid`).
fn envelope(families: &[&str], extra: &[&str]) -> Value {
    let mut a = envelope_args(families, DURATION);
    a.push("--fixed-grid");
    a.extend(extra);
    json_of(&a)
}

#[test]
fn every_familys_points_are_simulates_on_the_same_starts() {
    let all = [
        "step",
        "drop",
        "slope-up",
        "slope-down",
        "bumps",
        "rough",
        "push-forward",
        "push-backward",
        "friction",
        "payload",
    ];
    let v = envelope(&all, &[]);
    let curves = v["curves"].as_array().unwrap();
    assert_eq!(curves.len(), all.len(), "one table, every family");
    let mut checked = 0;
    for c in curves {
        for p in c["points"].as_array().unwrap() {
            let terrain = p["terrain"].as_str().unwrap();
            let mut a = vec![
                "simulate".to_string(),
                "--terrain".into(),
                terrain.into(),
                "--batch".into(),
                STARTS.into(),
                "--seed".into(),
                "0".into(),
                "--duration".into(),
                DURATION.into(),
                "--backend".into(),
                "cpu".into(),
                "--json".into(),
            ];
            let d = &p["disturbance"];
            if let Some(mu) = d["friction"].as_f64() {
                a.extend(["--friction".into(), format!("{}", mu as f32)]);
            }
            if let Some(kg) = d["payload"].as_f64() {
                a.extend(["--payload".into(), format!("{}", kg as f32)]);
            }
            if let Some(dv) = d["push"]["dv"].as_f64() {
                assert!(
                    d["push"]["at"].is_null(),
                    "the envelope draws its push times"
                );
                a.extend(["--push".into(), format!("{}", dv as f32)]);
            }
            let args: Vec<&str> = a.iter().map(String::as_str).collect();
            let s = json_of(&args);
            let inst = s["instances"].as_array().unwrap();
            let successes = inst.iter().filter(|i| i["success"] == true).count();
            assert_eq!(
                p["successes"].as_u64().unwrap() as usize,
                successes,
                "{} at {}: envelope against simulate {args:?}",
                c["family"],
                p["value"]
            );
            let times: Vec<f64> = inst
                .iter()
                .filter_map(|i| i["t_cross_s"].as_f64())
                .collect();
            let mean = (!times.is_empty()).then(|| times.iter().sum::<f64>() / times.len() as f64);
            match (p["mean_time_s"].as_f64(), mean) {
                (Some(a), Some(b)) => {
                    assert!(
                        (a - b).abs() <= 1e-6 * b,
                        "{}: mean crossing {a} against {b}",
                        c["family"]
                    )
                }
                (None, None) => {}
                (a, b) => panic!("{}: crossing times {a:?} against {b:?}", c["family"]),
            }
            checked += 1;
        }
    }
    assert_eq!(checked, 2 * all.len());
}

#[test]
fn the_envelope_is_the_same_on_one_thread_and_two() {
    let one = envelope(&["push-backward", "rough"], &["--threads", "1"]);
    let two = envelope(&["push-backward", "rough"], &["--threads", "2"]);
    assert_eq!(one["curves"], two["curves"]);
}

#[test]
fn a_second_table_is_labelled_and_its_curves_follow_table_1s() {
    let dir = std::env::temp_dir().join(format!("quadcpg-envelope-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let g = dir.join("reach.toml");
    std::fs::write(&g, "knee_swing_offset = 0.7\n").unwrap();
    let arg = format!("reach={}", g.display());
    let svg = dir.join("e.svg");
    let csv = dir.join("e.csv");
    let v = envelope(
        &["step"],
        &[
            "--gains",
            &arg,
            "--svg",
            svg.to_str().unwrap(),
            "--csv",
            csv.to_str().unwrap(),
        ],
    );
    let labels: Vec<&str> = v["curves"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["table"].as_str().unwrap())
        .collect();
    assert_eq!(labels, ["Table 1", "reach"]);
    let text = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(
        text.lines().count(),
        1 + 2 * 2,
        "header, 2 tables × 2 points"
    );
    let svg = std::fs::read_to_string(&svg).unwrap();
    assert!(
        svg.contains("data-series=\"Table 1/step\"") && svg.contains("data-series=\"reach/step\"")
    );
    assert!(
        svg.contains("data-paper=\"3\""),
        "the paper's 3 cm obstacle is marked"
    );
    // Each curve's 90% edge is marked on it, with its value as the JSON gives it.
    for c in v["curves"].as_array().unwrap() {
        let series = format!("{}/step", c["table"].as_str().unwrap());
        let e = &c["edge90"];
        let mark = format!(
            "data-edge=\"{series}\" data-threshold=\"90\" data-value=\"{}\"",
            e["value"].as_f64().unwrap()
        );
        assert!(svg.contains(&mark), "{mark} in the SVG");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_grid_still_holding_at_its_end_widens_to_the_edge_or_to_the_familys_limit() {
    let best = concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/frontier-best.toml");
    // 20 s: a robot carrying +150 % walks slower, and must cross in time.
    const DURATION: &str = "20";
    let base = envelope_args(&["payload"], DURATION);
    let mut a = base.clone();
    let arg = format!("best={best}");
    a.extend(["--gains", &arg]);
    let v = json_of(&a);
    let curves = v["curves"].as_array().unwrap();
    let values = |c: &Value| -> Vec<f64> {
        c["points"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| p["value"].as_f64().unwrap())
            .collect()
    };
    // 0 and 150 %, both holding for the shipped table: one more point, at the +200 % limit.
    for c in curves {
        assert_eq!(values(c), [0.0, 150.0, 200.0], "{}", c["table"]);
    }
    let (t1, best) = (&curves[0], &curves[1]);
    assert_eq!(
        t1["edge50"]["beyond"],
        Value::Null,
        "Table 1's edge is found"
    );
    assert!(t1["points"][2]["success_rate"].as_f64().unwrap() < 0.5);
    assert_eq!(best["edge90"]["beyond"], "limit", "{}", best["edge90"]);
    assert_eq!(
        v["episodes"].as_u64().unwrap(),
        2 * 3 * STARTS.parse::<u64>().unwrap()
    );
    // The widened point is simulate's at that payload, on the same starts.
    let kg = t1["points"][2]["disturbance"]["payload"].as_f64().unwrap();
    let s = json_of(&[
        "simulate",
        "--batch",
        STARTS,
        "--duration",
        DURATION,
        "--payload",
        &format!("{}", kg as f32),
        "--backend",
        "cpu",
        "--json",
    ]);
    let successes = s["instances"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|i| i["success"] == true)
        .count();
    assert_eq!(
        t1["points"][2]["successes"].as_u64(),
        Some(successes as u64)
    );
    // The terminal table says where the range ends: at the limit.
    let mut t = base.clone();
    t.retain(|a| *a != "--json");
    t.extend(["--gains", &arg]);
    let o = quadcpg(&t);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("≥ 200 (limit)"), "{out}");
    // With --fixed-grid, the grid is the default's two points, and the edge is not the limit.
    let mut f = base.clone();
    f.extend(["--gains", &arg, "--fixed-grid"]);
    let fixed = json_of(&f);
    let c = &fixed["curves"][1];
    assert_eq!(values(c), [0.0, 150.0]);
    assert_eq!(c["edge90"]["beyond"], "most-severe");
}

#[test]
fn bad_envelope_input_is_one_line_and_exit_2() {
    for (args, needle) in [
        (vec!["--family", "hill"], "unknown family \"hill\""),
        (vec!["--points", "0"], "empty grid"),
        (vec!["--gains", "/nonexistent/g.toml"], "--gains"),
        (
            vec!["--duration", "2", "--family", "push-forward"],
            "drawn from [2, 3] s",
        ),
        (vec!["--svg", "/nonexistent-dir/e.svg"], "--svg"),
    ] {
        let mut a = vec!["experiment", "envelope", "--starts", "2"];
        a.extend(args.iter().copied());
        let o = quadcpg(&a);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{a:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains(needle), "{a:?}: {err}");
    }
    // A flag of the envelope on another experiment is refused, not ignored.
    let o = quadcpg(&["experiment", "ablation", "--family", "step"]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn on_the_gpu_the_new_families_rates_are_the_cpus_within_chaotic_noise() {
    let families = [
        "drop",
        "rough",
        "push-forward",
        "push-backward",
        "friction",
        "payload",
    ];
    let run = |backend: &str| {
        let mut a = vec![
            "experiment",
            "envelope",
            "--fixed-grid",
            "--starts",
            "16",
            "--points",
            "2",
            "--duration",
            "8",
            "--backend",
            backend,
            "--json",
        ];
        for f in families {
            a.extend(["--family", f]);
        }
        quadcpg(&a)
    };
    let gpu = run("gpu");
    if gpu.status.code() == Some(2) && std::env::var("QUADCPG_REQUIRE_GPU").as_deref() != Ok("1") {
        eprintln!("skipped: {}", String::from_utf8_lossy(&gpu.stderr));
        return;
    }
    assert!(
        gpu.status.success(),
        "{}",
        String::from_utf8_lossy(&gpu.stderr)
    );
    let cpu = run("cpu");
    let (g, c): (Value, Value) = (
        serde_json::from_slice(&gpu.stdout).unwrap(),
        serde_json::from_slice(&cpu.stdout).unwrap(),
    );
    let (mut total_g, mut total_c) = (0i64, 0i64);
    for (cg, cc) in g["curves"]
        .as_array()
        .unwrap()
        .iter()
        .zip(c["curves"].as_array().unwrap())
    {
        for (pg, pc) in cg["points"]
            .as_array()
            .unwrap()
            .iter()
            .zip(cc["points"].as_array().unwrap())
        {
            let (sg, sc) = (
                pg["successes"].as_i64().unwrap(),
                pc["successes"].as_i64().unwrap(),
            );
            // A start near the edge of its basin falls either way on a few ULP (docs/src/performance.md:
            // "Parity with the CPU engine"): up to 3 of 16 per point.
            assert!(
                (sg - sc).abs() <= 3,
                "{} at {}: gpu {sg} cpu {sc} of 16",
                cg["family"],
                pg["value"]
            );
            total_g += sg;
            total_c += sc;
        }
    }
    assert!(
        (total_g - total_c).abs() <= 6,
        "in all: gpu {total_g} cpu {total_c} of 192"
    );
}
