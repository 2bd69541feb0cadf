//! `quadcpg experiment ablation`: the paper's claims about which reflexes cross which terrain
//! (§4), as a table of success rates (crossed, still standing 2 s later) over varied starts.

use optimizer::experiments::ablation::{Ablation, AblationSpec};
use serde::Serialize;

use crate::args::{ExperimentArgs, ExperimentName};
use crate::error::{CliResult, bad};
use crate::inputs::{check_backend, load_gains, load_model, start_backend, steps_for};
use crate::output::{print_json, print_stdout};

#[derive(Serialize)]
struct AblationOut<'a> {
    #[serde(flatten)]
    ablation: &'a Ablation,
    backend: &'static str,
    adapter: String,
}

/// Runs `experiment`.
pub fn run(a: &ExperimentArgs) -> CliResult<()> {
    if a.name != ExperimentName::Sensitivity {
        for (flag, given) in [
            ("--span", a.span.is_some()),
            ("--lhs", a.lhs.is_some()),
            ("--values", a.values.is_some()),
        ] {
            if given {
                return Err(crate::error::bad(format!(
                    "{flag}: only experiment sensitivity takes it"
                )));
            }
        }
    }
    if a.name != ExperimentName::Ablation {
        for (flag, given) in [
            ("--terrain", !a.terrains.is_empty()),
            ("--reflex-set", !a.reflex_sets.is_empty()),
        ] {
            if given {
                return Err(crate::error::bad(format!(
                    "{flag}: only experiment ablation takes it"
                )));
            }
        }
    }
    if a.name != ExperimentName::Envelope {
        for (flag, given) in [
            ("--family", !a.families.is_empty()),
            ("--points", a.points.is_some()),
            ("--csv", a.csv.is_some()),
            ("--svg", a.svg.is_some()),
        ] {
            if given {
                return Err(crate::error::bad(format!(
                    "{flag}: only experiment envelope takes it"
                )));
            }
        }
    }
    match a.name {
        ExperimentName::Envelope => super::envelope::run(a),
        ExperimentName::Ablation => ablation(a),
        ExperimentName::Sensitivity => super::sensitivity::run(a),
        ExperimentName::Entrainment | ExperimentName::LegLength | ExperimentName::CpgPeriod => {
            crate::section3::run(a)
        }
    }
}

fn ablation(a: &ExperimentArgs) -> CliResult<()> {
    check_backend(a.device.backend)?;
    let model = load_model(a.model.as_deref(), None)?;
    let gains = load_gains(a.one_gains().map_err(bad)?.as_deref())?;
    let steps = steps_for(a.duration, model.sim.dt)?;
    let spec = AblationSpec {
        knee_is_fall: !a.knees_allowed,
        ..AblationSpec::new(
            &a.terrains,
            &a.reflex_sets,
            "--terrain",
            "--reflex-set",
            a.starts_or(16) as usize,
            a.duration,
            a.seed,
        )?
    };
    let (mut backend, _) = start_backend(a.device.backend, a.device.threads)?;
    let ablation = spec
        .run(&model, &gains, steps, backend.as_mut())
        .map_err(anyhow::Error::new)?;
    if a.json {
        return print_json(&AblationOut {
            ablation: &ablation,
            backend: backend.name(),
            adapter: backend.adapter(),
        });
    }
    print_stdout(&ablation.table())
}
