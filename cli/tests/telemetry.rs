//! Recordings and plots: `simulate --record FILE.mcap` read back by the Rust `mcap` reader and by
//! the independent Python `mcap` package (with CRC validation), and `simulate --plot DIR`'s SVGs
//! held against the CSVs written beside them.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::Command;

mod common;
use common::{csv_cells, csv_numbers, quadcpg, scheduled_walk};

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("telemetry-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

const TOPICS: [&str; 9] = [
    "/body",
    "/joints",
    "/cpg",
    "/reflexes",
    "/contacts",
    "/push",
    "/signals",
    "/scene",
    "/metrics",
];

/// Records a 2 s walk at stride 10: 4000 steps, so 400 samples per per-step topic.
fn record(name: &str) -> PathBuf {
    let dir = scratch(name);
    let file = dir.join("walk.mcap");
    let o = quadcpg(&[
        "simulate",
        "--duration",
        "2",
        "--record",
        file.to_str().unwrap(),
        "--record-stride",
        "10",
        "--backend",
        "cpu",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    file
}

#[test]
fn recording_round_trips_through_the_rust_reader_with_a_message_per_stride() {
    let file = record("rust");
    let bytes = std::fs::read(&file).unwrap();
    let mut counts: BTreeMap<String, usize> = BTreeMap::new();
    let mut schemas: BTreeMap<String, String> = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        *counts.entry(m.channel.topic.clone()).or_default() += 1;
        let schema = m
            .channel
            .schema
            .as_ref()
            .map(|s| s.name.clone())
            .unwrap_or_default();
        schemas.insert(m.channel.topic.clone(), schema);
        let v: serde_json::Value = serde_json::from_slice(&m.data).expect("JSON messages");
        if m.channel.topic == "/body" {
            assert!(v["t"].as_f64().unwrap() > 0.0 && v["z"].as_f64().unwrap() > 0.1);
        }
    }
    for t in [
        "/body",
        "/joints",
        "/cpg",
        "/reflexes",
        "/contacts",
        "/push",
        "/signals",
    ] {
        assert_eq!(counts[t], 400, "{t}");
    }
    assert_eq!(counts["/scene"], 401, "400 robot updates and the terrain");
    assert_eq!(counts["/metrics"], 1);
    assert_eq!(schemas["/scene"], "foxglove.SceneUpdate");
    let summary = mcap::Summary::read(&bytes)
        .unwrap()
        .expect("a summary section");
    assert_eq!(summary.channels.len(), TOPICS.len());
    assert_eq!(summary.metadata_indexes.len(), 1, "the provenance record");
    assert_eq!(summary.metadata_indexes[0].name, "provenance");
}

#[test]
fn the_recordings_signals_channel_carries_the_traces_signals_and_scheduled_gains() {
    let dir = scratch("signals");
    let (file, trace) = (dir.join("walk.mcap"), dir.join("trace.csv"));
    scheduled_walk(
        &dir,
        &[
            "--record",
            file.to_str().unwrap(),
            "--record-stride",
            "7",
            "--trace",
            trace.to_str().unwrap(),
        ],
    );
    let (header, rows) = csv_cells(&std::fs::read_to_string(&trace).unwrap());
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let bytes = std::fs::read(&file).unwrap();
    let mut seen = 0;
    let mut moved = false;
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        if m.channel.topic != "/signals" {
            continue;
        }
        let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
        // Every 7th step is recorded: message n is the trace's row 7n.
        let row = &rows[7 * seen];
        let at = |name: &str| row[col(name)].parse::<f32>().unwrap();
        assert_eq!(v["t"].as_f64().unwrap() as f32, at("time"));
        let sensed = v["sensed"].as_object().unwrap();
        assert_eq!(sensed.len(), 7, "every signal: {sensed:?}");
        for (name, x) in sensed {
            assert_eq!(
                x.as_f64().unwrap() as f32,
                at(&format!("sensed_{name}")),
                "{name}"
            );
        }
        let scheduled = v["scheduled"].as_object().unwrap();
        let names: Vec<&str> = scheduled.keys().map(String::as_str).collect();
        assert_eq!(
            names,
            ["k_tsr", "u0"],
            "the gains the schedule moves, and no other"
        );
        for (name, x) in scheduled {
            assert_eq!(
                x.as_f64().unwrap() as f32,
                at(&format!("gain_{name}")),
                "{name}"
            );
        }
        assert_eq!(
            v["table"]["u0"].as_f64(),
            Some(8.5),
            "the table's own drive"
        );
        moved |= scheduled["u0"].as_f64().unwrap() > 8.5 + 0.3;
        seen += 1;
    }
    assert_eq!(seen, rows.len().div_ceil(7));
    assert!(moved, "the step ahead raised the drive in the recording");
}

const PY_READER: &str = r#"
import json, sys
from mcap.reader import make_reader
counts, schemas, meta = {}, {}, {}
with open(sys.argv[1], "rb") as f:
    reader = make_reader(f, validate_crcs=True)
    for schema, channel, message in reader.iter_messages():
        counts[channel.topic] = counts.get(channel.topic, 0) + 1
        schemas[channel.topic] = schema.name
        json.loads(message.data)
    for m in reader.iter_metadata():
        meta[m.name] = dict(m.metadata)
print(json.dumps({"counts": counts, "schemas": schemas, "metadata": meta}))
"#;

#[test]
fn recording_passes_the_independent_python_reader_with_crc_validation() {
    let required = std::env::var("QUADCPG_REQUIRE_PYMCAP").is_ok_and(|v| v == "1");
    let probe = Command::new("python3")
        .args(["-c", "import mcap.reader"])
        .output();
    if !probe.is_ok_and(|o| o.status.success()) {
        assert!(
            !required,
            "QUADCPG_REQUIRE_PYMCAP=1 but the Python mcap package is missing"
        );
        eprintln!(
            "skipping: the Python mcap package is not installed (pip install mcap; set QUADCPG_REQUIRE_PYMCAP=1 to fail instead)"
        );
        return;
    }
    let file = record("python");
    let o = Command::new("python3")
        .args(["-c", PY_READER, file.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "python reader: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for t in TOPICS {
        assert!(v["counts"][t].as_u64().unwrap() >= 1, "topic {t} found");
    }
    assert_eq!(v["counts"]["/body"], 400);
    assert_eq!(v["schemas"]["/scene"], "foxglove.SceneUpdate");
    let prov = &v["metadata"]["provenance"];
    for k in [
        "git_revision",
        "git_dirty",
        "crate_version",
        "created_utc",
        "backend",
        "seed",
        "terrain",
    ] {
        assert!(prov.get(k).is_some(), "provenance lacks {k}: {prov}");
    }
    // The revision is the one the binary was built from (recorded by build.rs), not read from
    // whatever checkout the binary runs in.
    assert_eq!(
        prov["git_revision"],
        optimizer::provenance::build_git_info().0
    );
}

/// Series `name` of `svg`, mapped back, is its CSV column: a point per row, each within 0.2% of
/// the column's largest magnitude.
fn assert_plotted_as_in_csv(svg: &str, header: &[&str], rows: &[Vec<f64>], name: &str) {
    let col = header.iter().position(|h| *h == name).unwrap();
    let plotted = series(svg, name);
    assert_eq!(plotted.len(), rows.len(), "{name}");
    let scale = rows
        .iter()
        .map(|r| r[col].abs())
        .fold(0.0, f64::max)
        .max(1e-6);
    for (p, r) in plotted.iter().zip(rows) {
        assert!(
            (p - r[col]).abs() < 2e-3 * scale,
            "{name}: plotted {p} vs csv {}",
            r[col]
        );
    }
}

/// The values of one `data-series` polyline, mapped back through its data-y0/data-ys.
fn series(svg: &str, name: &str) -> Vec<f64> {
    let start = svg
        .find(&format!("data-series=\"{name}\""))
        .unwrap_or_else(|| panic!("series {name}"));
    let tag = &svg[start..start + svg[start..].find("/>").unwrap()];
    let attr = |a: &str| -> f64 {
        let i = tag.find(&format!("{a}=\"")).unwrap() + a.len() + 2;
        tag[i..i + tag[i..].find('"').unwrap()].parse().unwrap()
    };
    let (y0, ys) = (attr("data-y0"), attr("data-ys"));
    let i = tag.find("points=\"").unwrap() + 8;
    tag[i..i + tag[i..].find('"').unwrap()]
        .split_whitespace()
        .map(|p| (p.split(',').nth(1).unwrap().parse::<f64>().unwrap() - y0) / ys)
        .collect()
}

#[test]
fn plot_svgs_are_well_formed_and_their_series_match_the_csv() {
    let dir = scratch("plot");
    let plots = dir.join("plots");
    let o = quadcpg(&[
        "simulate",
        "--duration",
        "2",
        "--plot",
        plots.to_str().unwrap(),
        "--backend",
        "cpu",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in ["ntr_force.svg", "gait.svg", "terrain.svg"] {
        let svg = std::fs::read_to_string(plots.join(f)).unwrap();
        assert!(
            svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"),
            "{f}"
        );
        assert_eq!(svg.matches("<svg").count(), 1, "{f}");
        let opens = svg.matches('<').count();
        assert_eq!(opens, svg.matches('>').count(), "{f}: balanced brackets");
    }
    let svg = std::fs::read_to_string(plots.join("ntr_force.svg")).unwrap();
    let csv = std::fs::read_to_string(plots.join("ntr_force.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 2000, "4000 steps decimated to 2000 points");
    for name in ["LF_ntr", "RH_fz"] {
        assert_plotted_as_in_csv(&svg, &header, &rows, name);
    }
    let gait = std::fs::read_to_string(plots.join("gait.csv")).unwrap();
    let gait_svg = std::fs::read_to_string(plots.join("gait.svg")).unwrap();
    assert_eq!(
        gait.lines().count() - 1,
        gait_svg.matches("data-leg=").count(),
        "a bar per stance"
    );
    assert!(
        gait.lines().count() > 8,
        "a 2 s walk has several stances per leg"
    );
}

#[test]
fn plot_into_a_path_that_is_a_file_is_bad_input_and_the_file_survives() {
    let dir = scratch("plot-bad");
    let file = dir.join("taken");
    std::fs::write(&file, "keep me").unwrap();
    let o = quadcpg(&[
        "simulate",
        "--duration",
        "0.1",
        "--plot",
        file.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "keep me");
}

#[test]
fn the_signals_plot_shows_each_signal_and_each_scheduled_gain_as_its_csv_says() {
    let dir = scratch("plot-signals");
    let plots = dir.join("plots");
    scheduled_walk(&dir, &["--plot", plots.to_str().unwrap()]);
    let svg = std::fs::read_to_string(plots.join("signals.svg")).unwrap();
    let (header, rows) = csv_numbers(&std::fs::read_to_string(plots.join("signals.csv")).unwrap());
    let header: Vec<&str> = header.iter().map(String::as_str).collect();
    // time, the seven signals, then the two gains the schedule moves (once each), in table order.
    assert_eq!(header.len(), 1 + 7 + 2, "{header:?}");
    assert_eq!(&header[8..], ["gain_u0", "gain_k_tsr"]);
    for name in ["sensed_pitch", "sensed_preview_rise", "gain_u0"] {
        assert_plotted_as_in_csv(&svg, &header, &rows, name);
    }
    // The gain follows its signals: u0 = 8.5 + 5·pitch + 20·rise, read one step late (the
    // controller runs on the step before's signals), so rows where the held preview just changed
    // are left out.
    let u0 = header.iter().position(|h| *h == "gain_u0").unwrap();
    let rise = header
        .iter()
        .position(|h| *h == "sensed_preview_rise")
        .unwrap();
    let pitch = header.iter().position(|h| *h == "sensed_pitch").unwrap();
    assert!(
        rows.iter().any(|r| r[rise] > 0.02),
        "the 3 cm step is seen ahead"
    );
    let mut checked = 0;
    for w in rows.windows(2) {
        if w[0][rise] != w[1][rise] {
            continue;
        }
        let r = &w[1];
        let want = 8.5 + 5.0 * r[pitch] + 20.0 * r[rise];
        assert!((r[u0] - want).abs() < 1e-2, "u0 {} against {want}", r[u0]);
        checked += 1;
    }
    assert!(checked > rows.len() / 2);
    assert!(
        rows.iter().any(|r| r[u0] > 8.5 + 0.3),
        "the step ahead raised the drive"
    );
}
