//! `quadcpg experiment sensitivity`: how wide the basin of walking is in each model value the
//! paper does not state (the library's `optimizer::experiments::sensitivity` does the work); writes the
//! sweep's CSVs, the tornado chart and a summary into `--out`.

use std::path::PathBuf;

use optimizer::experiments::sensitivity::{Sensitivity, SensitivitySpec};
use serde::Serialize;

use crate::args::ExperimentArgs;
use crate::error::{CliResult, bad};
use crate::inputs::{check_backend, load_gains, load_model, start_backend, steps_for};
use crate::output::{print_json, print_stdout, write_output};

#[derive(Serialize)]
struct Out<'a> {
    #[serde(flatten)]
    sensitivity: &'a Sensitivity,
    files: Vec<String>,
}

/// Runs `experiment sensitivity`.
pub fn run(a: &ExperimentArgs) -> CliResult<()> {
    check_backend(a.device.backend)?;
    let model = load_model(a.model.as_deref(), None)?;
    let gains = load_gains(a.one_gains().map_err(bad)?.as_deref())?;
    let steps = steps_for(a.duration, model.sim.dt)?;
    let spec = SensitivitySpec {
        values: SensitivitySpec::values_from_list("--values", a.values.as_deref())?,
        span: SensitivitySpec::check_span("--span", a.span.unwrap_or(0.3))?,
        lhs: a.lhs.unwrap_or(32) as usize,
        starts: a.starts_or(16) as usize,
        duration: a.duration,
        seed: a.seed,
        knee_is_fall: !a.knees_allowed,
    };
    let dir = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("experiment-sensitivity"));
    if dir.exists() && !dir.is_dir() {
        return Err(bad(format!(
            "--out {}: is a file; expected a directory",
            dir.display()
        )));
    }
    let (mut backend, _) = start_backend(a.device.backend, a.device.threads)?;
    let result = spec
        .run(&model, &gains, steps, backend.as_mut())
        .map_err(anyhow::Error::new)?;
    std::fs::create_dir_all(&dir).map_err(|e| {
        bad(format!(
            "--out {}: cannot create the directory: {e}",
            dir.display()
        ))
    })?;
    let summary = result.summary_md();
    let mut files = Vec::new();
    for (file, text) in [
        ("sensitivity.csv", result.csv()),
        ("lhs.csv", result.lhs_csv()),
        ("sensitivity.svg", result.tornado_svg()),
        ("summary.md", summary.clone()),
    ] {
        let p = dir.join(file);
        write_output("--out", &p, text.as_bytes())?;
        files.push(p.display().to_string());
    }
    if a.json {
        return print_json(&Out {
            sensitivity: &result,
            files,
        });
    }
    print_stdout(&format!("{summary}\nwrote {}\n", files.join(", ")))
}
