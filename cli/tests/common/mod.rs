//! What the binary's integration tests share: running `quadcpg` and reading its output.
#![allow(dead_code)] // each test binary uses its own subset

use std::path::Path;
use std::process::{Command, Output};

/// `quadcpg ARGS` in the test's working directory.
pub fn quadcpg(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_quadcpg"))
        .args(args)
        .output()
        .expect("the quadcpg binary runs")
}

/// `quadcpg ARGS` run in `dir`.
pub fn quadcpg_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_quadcpg"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the quadcpg binary runs")
}

/// Its stdout as text.
pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Its stderr as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A CSV's header and its rows' cells, as text.
pub fn csv_cells(text: &str) -> (Vec<String>, Vec<Vec<String>>) {
    let mut lines = text.lines();
    let split = |l: &str| l.split(',').map(str::to_string).collect::<Vec<_>>();
    let header = lines.next().map(split).unwrap_or_default();
    (header, lines.map(split).collect())
}

/// A CSV's header and its rows as numbers (NaN where a cell is not one).
pub fn csv_numbers(text: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let (header, rows) = csv_cells(text);
    let rows = rows
        .iter()
        .map(|r| r.iter().map(|v| v.parse().unwrap_or(f64::NAN)).collect())
        .collect();
    (header, rows)
}

/// A gain table whose schedule moves the drive on pitch and the ground ahead, and the tonic
/// stretch reflex on stumbles.
pub const SCHEDULED_TABLE: &str =
    "[schedule]\nu0 = { pitch = 5.0, preview_rise = 20.0 }\nk_tsr = { stumble = 2.0 }\n";

/// `simulate` of one robot with [`SCHEDULED_TABLE`] (written into `dir`) over a 3 cm step for
/// 3 s on the CPU, with `extra` arguments; asserts that it succeeded.
pub fn scheduled_walk(dir: &Path, extra: &[&str]) -> Output {
    let gains = dir.join("scheduled.toml");
    std::fs::write(&gains, SCHEDULED_TABLE).unwrap();
    let mut args = vec![
        "simulate",
        "--terrain",
        "step:0.03",
        "--duration",
        "3",
        "--backend",
        "cpu",
        "--gains",
        gains.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let o = quadcpg(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    o
}
