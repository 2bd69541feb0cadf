//! `quadcpg experiment envelope`: each gain table's success against the severity of each
//! disturbance family, and where it breaks (the library's `optimizer::experiments::envelope` does the work).

use std::path::PathBuf;

use optimizer::experiments::envelope::{EnvelopeError, EnvelopeSpec, Grid, Table};
use serde::Serialize;

use crate::args::ExperimentArgs;
use crate::error::{CliResult, bad};
use crate::inputs::{check_backend, load_gains, load_model, start_backend};
use crate::output::{check_output_path, print_json, print_stdout, write_output};

/// Grid points per family unless `--points` says otherwise.
pub const DEFAULT_POINTS: u64 = 6;
/// Starts per point unless `--starts` says otherwise.
pub const DEFAULT_STARTS: u64 = 64;

/// `--gains [LABEL=]FILE`: the label, and the file.
fn labelled(arg: &str) -> (String, PathBuf) {
    match arg.split_once('=') {
        Some((label, file)) if !label.is_empty() && !file.is_empty() => {
            (label.to_string(), PathBuf::from(file))
        }
        _ => {
            let p = PathBuf::from(arg);
            let label = p
                .file_stem()
                .map_or_else(|| arg.to_string(), |s| s.to_string_lossy().into_owned());
            (label, p)
        }
    }
}

#[derive(Serialize)]
struct EnvelopeOut<'a> {
    #[serde(flatten)]
    envelope: &'a optimizer::experiments::envelope::Envelope,
    /// Each table's label and where it came from.
    tables: Vec<(String, String)>,
    backend: &'static str,
    adapter: String,
    /// s of wall-clock time.
    wall_s: f64,
}

/// Runs `experiment envelope`.
pub fn run(a: &ExperimentArgs) -> CliResult<()> {
    check_backend(a.device.backend)?;
    let model = load_model(a.model.as_deref(), None)?;
    let mut tables = vec![Table {
        label: "Table 1".into(),
        gains: engine::Gains::default(),
    }];
    let mut sources = vec![("Table 1".to_string(), "built in".to_string())];
    for arg in &a.gains {
        let (label, path) = labelled(arg);
        if tables.iter().any(|t| t.label == label) {
            return Err(bad(format!(
                "--gains {arg}: the label {label:?} is taken; give another as LABEL=FILE"
            )));
        }
        let gains = load_gains(Some(&path))?;
        sources.push((label.clone(), path.display().to_string()));
        tables.push(Table { label, gains });
    }
    let points = a.points.unwrap_or(DEFAULT_POINTS) as usize;
    let grids = Grid::defaults_for(&a.families, points, "--family", "--points")?;
    let spec = EnvelopeSpec {
        tables,
        grids,
        starts: a.starts_or(DEFAULT_STARTS) as usize,
        duration: a.duration,
        seed: a.seed,
        knee_is_fall: !a.knees_allowed,
        extend: !a.fixed_grid,
    };
    spec.check(&model)
        .map_err(|e| bad(format!("experiment envelope: {e}")))?;
    for (flag, path) in [("--csv", &a.csv), ("--svg", &a.svg)] {
        if let Some(p) = path {
            check_output_path(flag, p)?;
        }
    }
    let (mut backend, _) = start_backend(a.device.backend, a.device.threads)?;
    let t0 = std::time::Instant::now();
    let envelope = spec
        .run(&model, engine::controller::REFLEX_ALL, backend.as_mut())
        .map_err(|e| match e {
            EnvelopeError::BadInput(m) => bad(format!("experiment envelope: {m}")),
            EnvelopeError::Backend(e) => anyhow::Error::new(e).into(),
        })?;
    let wall_s = t0.elapsed().as_secs_f64();
    if let Some(p) = &a.csv {
        write_output("--csv", p, envelope.csv().as_bytes())?;
    }
    if let Some(p) = &a.svg {
        write_output("--svg", p, envelope.svg().as_bytes())?;
    }
    if a.json {
        print_json(&EnvelopeOut {
            envelope: &envelope,
            tables: sources,
            backend: backend.name(),
            adapter: backend.adapter(),
            wall_s,
        })
    } else {
        let mut t = envelope.terminal();
        t.push_str(&format!(
            "\n{} on {} in {wall_s:.1} s\n",
            backend.name(),
            backend.adapter()
        ));
        print_stdout(&t)
    }
}
