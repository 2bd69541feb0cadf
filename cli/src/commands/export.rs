//! `quadcpg export RUN_DIR --format toml|json|csv|md`: a finished campaign's tuned table (or its
//! report) on stdout, rendered from the run's checkpoint exactly as the run directory's files;
//! `--model` the co-designed model (best.model.toml).

use optimizer::checkpoint::from_text;
use optimizer::report::{Format, export};
use optimizer::run::Stage;

use crate::args::{ExportArgs, ExportFormat};
use crate::error::{CliResult, bad};
use crate::output::print_stdout;
use optimizer::rundir::CHECKPOINT;

/// Runs `export`.
pub fn run(a: &ExportArgs) -> CliResult<()> {
    let dir = &a.run_dir;
    if !dir.is_dir() {
        return Err(bad(format!(
            "RUN_DIR {}: not a directory; expected the --out DIR of a quadcpg optimize run",
            dir.display()
        )));
    }
    let path = dir.join(CHECKPOINT);
    let text = std::fs::read_to_string(&path).map_err(|e| {
        bad(format!(
            "{}: cannot read the campaign's checkpoint: {e}; expected the --out DIR of a quadcpg optimize run",
            path.display()
        ))
    })?;
    let state = from_text(&text)
        .map_err(|e| bad(format!("{}: corrupt checkpoint: {e}", path.display())))?;
    if state.solver.stage != Stage::DONE {
        return Err(bad(format!(
            "RUN_DIR {}: the campaign is not finished (stage {}); continue it with quadcpg optimize --out {} --resume",
            dir.display(),
            state.solver.stage.name(),
            dir.display()
        )));
    }
    if a.model {
        return match optimizer::report::best_model_toml(&state) {
            Some(m) => print_stdout(&m),
            None => Err(bad(format!(
                "--model: the campaign in {} searched no model value (no \"model.*\" bounds); its model is the one it ran with",
                dir.display()
            ))),
        };
    }
    let format = if a.json {
        Format::Json
    } else {
        match a.format {
            ExportFormat::Toml => Format::Toml,
            ExportFormat::Json => Format::Json,
            ExportFormat::Csv => Format::Csv,
            ExportFormat::Md => Format::Md,
        }
    };
    print_stdout(&export(&state, format))
}
