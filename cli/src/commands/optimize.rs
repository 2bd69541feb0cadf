//! `quadcpg optimize [CAMPAIGN.toml] --out DIR [--resume]`: a gain-optimisation campaign,
//! checkpointed after every batch, with its outputs written into DIR.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressStyle};
use optimizer::campaign::{Campaign, DEFAULT_CAMPAIGN};
use optimizer::provenance::Provenance;
use optimizer::report::budget_line;
use optimizer::run::{Stage, gain_table};
use optimizer::rundir::{CHECKPOINT, Opening, RunDir};
use optimizer::{Evaluator, OptimizerError};
use serde::Serialize;

use crate::args::OptimizeArgs;
use crate::error::{CliError, CliResult, bad};
use crate::inputs::{check_backend, load_model, start_backend};
use crate::output::{note, print_json, print_stdout};

/// Reads and validates a campaign file; errors name the file and the field.
pub fn load_campaign(path: &Path) -> CliResult<Campaign> {
    Ok(Campaign::load("CAMPAIGN.toml", path)?)
}

/// The embedded default campaign.
pub fn default_campaign() -> Campaign {
    Campaign::from_toml(DEFAULT_CAMPAIGN).expect("the embedded default campaign is valid")
}

fn from_optimizer(e: OptimizerError) -> CliError {
    match e {
        OptimizerError::Input(m) => bad(m),
        OptimizerError::Io(m) => CliError::Io(m),
        other => CliError::Internal(anyhow::Error::new(other)),
    }
}

/// What `--json` prints.
#[derive(Serialize)]
struct OptimizeOut<'a> {
    out: String,
    campaign: &'a str,
    stage: &'a str,
    finished: bool,
    cma_evaluations: u64,
    refine_evaluations: u64,
    random_evaluations: u64,
    cma_episodes: u64,
    refine_episodes: u64,
    random_episodes: u64,
    /// What each stage the campaign runs has spent, by its registry name (a registered solver's
    /// too); the flat `cma_*`, `refine_*` and `random_*` counters above are its built-in ones.
    solvers: std::collections::BTreeMap<&'static str, optimizer::run::Spent>,
    episodes: u64,
    wall_s: f64,
    budget: String,
    objective: String,
    best_gains: Option<serde_json::Value>,
    held_out: &'a [optimizer::run::Tested],
    envelope: Option<&'a optimizer::experiments::envelope::Envelope>,
    throughput: Throughput,
    provenance: &'a Provenance,
}

/// This invocation's episodes through the backend (search, selection and held-out test; not
/// the report's envelope) and the time spent stepping them.
#[derive(Serialize)]
struct Throughput {
    episodes: u64,
    episodes_per_s: f64,
    instance_steps: u64,
    stepping_s: f64,
    /// Stepping time over wall time.
    stepping_share: f64,
    /// Instance-steps per second of stepping time, to set beside `quadcpg bench`.
    instance_steps_per_s: f64,
}

impl Throughput {
    fn line(&self) -> String {
        format!(
            "throughput: {} episodes, {:.1} per s of wall time; {:.3e} instance-steps in {:.1} s of stepping ({:.0}% of the wall time) = {:.3e} instance-steps/s\n",
            self.episodes,
            self.episodes_per_s,
            self.instance_steps as f64,
            self.stepping_s,
            100.0 * self.stepping_share,
            self.instance_steps_per_s
        )
    }
}

fn fmt_eta(secs: f64) -> String {
    if !secs.is_finite() || secs < 0.0 {
        return "?".into();
    }
    let s = secs.round() as u64;
    if s >= 60 {
        format!("{}m{:02}s", s / 60, s % 60)
    } else {
        format!("{s}s")
    }
}

/// Runs `optimize`.
pub fn run(a: &OptimizeArgs) -> CliResult<()> {
    if a.list_presets {
        return print_stdout(&optimizer::presets::listing());
    }
    let preset = match &a.preset {
        Some(name) => Some(optimizer::presets::preset(name).map_err(|e| bad(e.to_string()))?),
        None => None,
    };
    if a.print_default {
        return print_stdout(preset.map_or(DEFAULT_CAMPAIGN, |p| p.text));
    }
    let dir: PathBuf = a
        .out
        .clone()
        .ok_or_else(|| bad("--out DIR is required (the run directory)"))?;
    let given = match (&a.campaign, preset) {
        (Some(p), _) => Some((p.clone(), load_campaign(p)?)),
        (None, Some(p)) => Some((
            PathBuf::from(format!("--preset {}", p.name)),
            Campaign::from_toml(p.text).expect("every embedded campaign is valid"),
        )),
        (None, None) => None,
    };
    // `--model`, read once: the run directory stores it, and a fresh campaign runs it.
    let given_model = match &a.model {
        Some(p) => Some(load_model(Some(p), None)?),
        None => None,
    };
    check_backend(a.device.backend)?;
    let name = given.as_ref().map(|(p, _)| p.display().to_string());
    let (opening, lock) = Opening::open(
        &dir,
        name.as_deref().zip(given.map(|(_, c)| c)),
        given_model,
        a.resume,
    )
    .map_err(from_optimizer)?;
    let model = match &opening {
        // Read with the checkpoint.
        Opening::Resumed(s) => s.base_model().clone(),
        Opening::Fresh { model, .. } => model.clone().unwrap_or_default(),
    };

    let (mut backend, _threads) = start_backend(a.device.backend, a.device.threads)?;
    let mut run_dir = RunDir::new(&dir, lock);
    let (mut state, fresh) = opening
        .start(backend.name(), &backend.adapter())
        .map_err(from_optimizer)?;
    if fresh {
        run_dir.create(&state).map_err(from_optimizer)?;
    }

    let started = Instant::now();
    let start_episodes = state.archive.episodes;
    let total = state.planned_episodes().max(state.archive.episodes + 1);
    let bar = std::io::stderr().is_terminal().then(|| {
        let bar = ProgressBar::new(total);
        bar.set_style(
            ProgressStyle::with_template(
                "{spinner} [{elapsed_precise}] [{bar:30}] {pos}/{len} episodes, ETA {eta} | {msg}",
            )
            .expect("a valid progress template")
            .progress_chars("=> "),
        );
        bar.set_position(state.archive.episodes);
        bar.reset_eta();
        bar.enable_steady_tick(Duration::from_millis(250));
        bar
    });
    if bar.is_none() {
        note(&format!(
            "optimize: campaign {:?} into {} ({} on {}); {}",
            state.config.campaign.name,
            dir.display(),
            backend.name(),
            backend.adapter(),
            budget_line(&state)
        ));
    }
    let (batches, run_episodes, instance_steps, stepping_s) = {
        let mut runner = Evaluator::new(backend.as_mut(), &model);
        let mut batches = 0u64;
        run_dir
            .drive(&mut state, &mut runner, |state, p| {
                batches += 1;
                let line = optimizer::report::progress_line(state, p);
                match &bar {
                    Some(bar) => {
                        bar.set_position(state.archive.episodes.min(total));
                        bar.set_message(line);
                    }
                    None => {
                        let done = (state.archive.episodes - start_episodes) as f64;
                        let left = total.saturating_sub(state.archive.episodes) as f64;
                        let eta = started.elapsed().as_secs_f64() / done.max(1.0) * left;
                        note(&format!(
                            "optimize: {line}; {}/{total} episodes, ETA {}",
                            state.archive.episodes,
                            fmt_eta(eta)
                        ));
                    }
                }
                a.stop_after.is_none_or(|n| batches < n)
            })
            .map_err(from_optimizer)?;
        (
            batches,
            runner.episodes,
            runner.instance_steps,
            runner.stepping_s,
        )
    };
    if let Some(bar) = &bar {
        bar.finish_and_clear();
    }
    let stopped_early = state.solver.stage != Stage::DONE;
    let wall_s = started.elapsed().as_secs_f64();
    let throughput = Throughput {
        episodes: run_episodes,
        episodes_per_s: run_episodes as f64 / wall_s.max(1e-9),
        instance_steps,
        stepping_s,
        stepping_share: stepping_s / wall_s.max(1e-9),
        instance_steps_per_s: instance_steps as f64 / stepping_s.max(1e-9),
    };
    if stopped_early {
        note(&format!(
            "optimize: stopped after {batches} batches at stage {}; continue with quadcpg optimize --out {} --resume",
            state.solver.stage.name(),
            dir.display()
        ));
    }
    if a.json {
        let best = state.best_gains().map(|g| {
            serde_json::Value::Object(
                gain_table(&g)
                    .into_iter()
                    .map(|(id, v)| (id.name().to_string(), serde_json::json!(v as f32)))
                    .collect(),
            )
        });
        return print_json(&OptimizeOut {
            out: dir.display().to_string(),
            campaign: &state.config.campaign.name,
            stage: state.solver.stage.name(),
            finished: state.solver.stage == Stage::DONE,
            cma_evaluations: state.solver.spent(Stage::CMA).evaluations,
            refine_evaluations: state.solver.spent(Stage::REFINE).evaluations,
            random_evaluations: state.solver.spent(Stage::RANDOM).evaluations,
            cma_episodes: state.solver.spent(Stage::CMA).episodes,
            refine_episodes: state.solver.spent(Stage::REFINE).episodes,
            random_episodes: state.solver.spent(Stage::RANDOM).episodes,
            solvers: state
                .solver
                .solvers
                .iter()
                .map(|s| (s.name(), s.spent()))
                .collect(),
            episodes: state.archive.episodes,
            wall_s,
            budget: budget_line(&state),
            objective: state.config.campaign.objective_line(),
            best_gains: best,
            held_out: &state.archive.tested,
            envelope: state.archive.envelope.as_ref(),
            throughput,
            provenance: &state.config.provenance,
        });
    }
    let mut text = String::new();
    if state.solver.stage == Stage::DONE {
        text.push_str(&format!(
            "campaign {:?} done in {wall_s:.1} s: {}\n",
            state.config.campaign.name,
            budget_line(&state)
        ));
        if let Some(e) = &state.archive.envelope {
            text.push_str(&format!(
                "envelope ({} starts per point; envelope.csv, envelope.svg):\n{}",
                e.starts,
                e.edges_summary()
            ));
        }
        for r in &state.archive.tested {
            text.push_str(&format!(
                "  {:<14} {:>4}/{:<4} success = {:5.1}%  Wilson 95% [{:.3}, {:.3}]  fell {:5.1}%  {:.3} m/s\n",
                r.label,
                r.score.successes,
                r.score.episodes,
                100.0 * r.score.success_rate,
                r.ci95[0],
                r.ci95[1],
                100.0 * r.score.fell_rate,
                r.score.mean_speed_mps
            ));
        }
        text.push_str(&throughput.line());
        text.push_str(&format!(
            "tuned table: {}\nreport: {}\n",
            dir.join("best.toml").display(),
            dir.join("report.md").display()
        ));
    } else {
        text.push_str(&format!(
            "campaign {:?} stopped at stage {} after {wall_s:.1} s; checkpoint in {}\n",
            state.config.campaign.name,
            state.solver.stage.name(),
            dir.join(CHECKPOINT).display()
        ));
        text.push_str(&throughput.line());
    }
    print_stdout(&text)
}
