//! `experiment entrainment | leg-length | cpg-period` (the paper's Section 3, Figs. 4–6): the
//! flags checked, [`optimizer::experiments::section3::run`] on the chosen backend, its CSV, SVGs and Markdown
//! summary written into `--out DIR`.

use std::path::PathBuf;

use optimizer::experiments::section3::{Figure, run as run_figure};

use crate::args::{ExperimentArgs, ExperimentName};
use crate::error::{CliResult, bad};
use crate::inputs::{check_backend, load_gains, load_model, start_backend};
use crate::output::{print_json, print_stdout, write_output};

/// Runs `experiment entrainment | leg-length | cpg-period`.
pub fn run(a: &ExperimentArgs) -> CliResult<()> {
    let model = load_model(a.model.as_deref(), None)?;
    let gains = load_gains(a.one_gains().map_err(bad)?.as_deref())?;
    let figure = match a.name {
        ExperimentName::Entrainment => Figure::Entrainment,
        ExperimentName::LegLength => Figure::LegLength,
        ExperimentName::CpgPeriod => Figure::CpgPeriod,
        ExperimentName::Ablation | ExperimentName::Sensitivity | ExperimentName::Envelope => {
            unreachable!("ablation, sensitivity and envelope have their own runners")
        }
    };
    let name = figure.name();
    figure.check_gains("--gains", &gains)?;
    // Flags these experiments cannot honour are refused (before anything is written), not ignored.
    if a.seed != 0 {
        return Err(bad(format!(
            "--seed {}: experiment {name} starts its robots from evenly spread CPG phases and takes no seed",
            a.seed
        )));
    }
    let dir = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("experiment-{name}")));
    if dir.exists() && !dir.is_dir() {
        return Err(bad(format!(
            "--out {}: is a file; expected a directory",
            dir.display()
        )));
    }
    std::fs::create_dir_all(&dir).map_err(|e| {
        bad(format!(
            "--out {}: cannot create the directory: {e}",
            dir.display()
        ))
    })?;
    let starts = a.starts_or(16) as usize;
    // Figs. 4, 5 and 6 run on the backend the user chose.
    check_backend(a.device.backend)?;
    let (mut backend, _) = start_backend(a.device.backend, a.device.threads)?;
    let out = run_figure(figure, backend.as_mut(), &model, &gains, starts, a.duration)
        .map_err(anyhow::Error::new)?;
    if out.duration_s > a.duration {
        eprintln!(
            "quadcpg: experiment {name}: --duration {} raised to {} s (the entrained pendulum needs {} s to settle)",
            a.duration,
            out.duration_s,
            optimizer::experiments::section3::ENTRAINMENT_MIN_DURATION
        );
    }
    let mut files = Vec::new();
    for (file, text) in &out.files {
        let p = dir.join(file);
        write_output("--out", &p, text.as_bytes())?;
        files.push(p.display().to_string());
    }
    if a.json {
        let mut v = out.json;
        v["files"] = serde_json::json!(files);
        return print_json(&v);
    }
    print_stdout(&format!("{}\nwrote {}\n", out.summary, files.join(", ")))
}
