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
