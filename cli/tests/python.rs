//! The Python package's pytest suite (`python/tests`), run against this build of the `quadcpg`
//! binary: simulations, evaluations and campaign run directories from Python equal the command
//! line's, and Ray workers (a local cluster) write the single-process run directory.
//!
//! The package must be installed (`pip install ./python`); `.ci/run` builds and installs it from
//! the clone. Without it the test skips, unless `QUADCPG_REQUIRE_PYTHON=1` (the Ray tests:
//! `QUADCPG_REQUIRE_RAY=1`).

use std::path::Path;
use std::process::Command;

#[test]
fn the_python_package_passes_its_pytest_suite_against_this_binary() {
    let required = std::env::var("QUADCPG_REQUIRE_PYTHON").is_ok_and(|v| v == "1");
    let probe = Command::new("python3")
        .args(["-c", "import quadcpg, pytest, numpy"])
        .output();
    if !probe.is_ok_and(|o| o.status.success()) {
        assert!(
            !required,
            "QUADCPG_REQUIRE_PYTHON=1 but the quadcpg Python package (or pytest, numpy) is not installed: pip install ./python pytest"
        );
        eprintln!(
            "skipping: the quadcpg Python package is not installed (pip install ./python pytest; set QUADCPG_REQUIRE_PYTHON=1 to fail instead)"
        );
        return;
    }
    let tests = Path::new(env!("CARGO_MANIFEST_DIR")).join("../python/tests");
    let o = Command::new("python3")
        .args(["-m", "pytest", "-q", "-p", "no:cacheprovider"])
        .arg(&tests)
        .env("QUADCPG_BIN", env!("CARGO_BIN_EXE_quadcpg"))
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "pytest failed:\n{out}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    eprintln!("{}", out.lines().last().unwrap_or_default());
}
