//! `quadcpg optimize [CAMPAIGN.toml] --out DIR [--resume]`: a gain-optimisation campaign,
//! checkpointed after every batch, with its outputs written into DIR.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressStyle};
use optimizer::campaign::{Campaign, DEFAULT_CAMPAIGN};
use optimizer::checkpoint::{from_text, to_text, write_atomic};
use optimizer::provenance::{Provenance, Resume, now_utc};

use crate::provenance::build_git_info;
use optimizer::report::{
    best_csv, best_json, best_toml, budget_line, history_csv, provenance_json, report_md,
};
use optimizer::run::{Progress, RunState, Stage, gain_table};
use optimizer::{OptimizerError, Runner};
use serde::Serialize;

use crate::args::OptimizeArgs;
use crate::error::{CliError, CliResult, bad};
use crate::inputs::{check_backend, load_model, start_backend};
use crate::output::{note, print_json, print_stdout, read_input};

/// The checkpoint's file name in the run directory.
pub const CHECKPOINT: &str = "checkpoint.json";

/// Reads and validates a campaign file; errors name the file and the field.
pub fn load_campaign(path: &Path) -> CliResult<Campaign> {
    let text = read_input("CAMPAIGN.toml", path)?;
    Campaign::from_toml(&text).map_err(|e| bad(format!("{}: {e}", path.display())))
}

/// The embedded default campaign.
pub fn default_campaign() -> Campaign {
    Campaign::from_toml(DEFAULT_CAMPAIGN).expect("the embedded default campaign is valid")
}

fn io_error(what: &str, path: &Path, e: std::io::Error) -> CliError {
    bad(format!("{}: cannot {what}: {e}", path.display()))
}

fn write_file(path: &Path, text: &str) -> CliResult<()> {
    // The directory was checked before the campaign started: a failure now (a full disk) is not
    // bad input.
    write_atomic(path, text.as_bytes())
        .map_err(|e| CliError::Io(format!("{}: cannot write the file: {e}", path.display())))
}

fn from_optimizer(e: OptimizerError) -> CliError {
    match e {
        OptimizerError::Input(m) => bad(m),
        other => CliError::Internal(anyhow::Error::new(other)),
    }
}

/// Writes every output of the run directory.
fn write_outputs(dir: &Path, s: &RunState) -> CliResult<()> {
    let history = history_csv(s);
    write_file(&dir.join("history.csv"), &history)?;
    let (svg, csv) = crate::plot::campaign_plot(&s.records);
    write_file(&dir.join("objective.svg"), &svg)?;
    write_file(&dir.join("objective.csv"), &csv)?;
    write_file(&dir.join("report.md"), &report_md(s))?;
    if s.stage == Stage::Done {
        write_file(&dir.join("best.toml"), &best_toml(s))?;
        write_file(&dir.join("best.json"), &best_json(s))?;
        let prov = serde_json::to_string_pretty(&provenance_json(s))
            .map_err(|e| anyhow::Error::new(e).context("provenance JSON"))?;
        write_file(&dir.join("best.provenance.json"), &format!("{prov}\n"))?;
        write_file(&dir.join("best.csv"), &best_csv(s))?;
        if let Some(m) = optimizer::report::best_model_toml(s) {
            write_file(&dir.join("best.model.toml"), &m)?;
        }
    }
    Ok(())
}

fn write_checkpoint(dir: &Path, s: &RunState) -> CliResult<()> {
    write_file(&dir.join(CHECKPOINT), &to_text(s))
}

/// What `--json` prints.
#[derive(Serialize)]
struct OptimizeOut<'a> {
    out: String,
    campaign: &'a str,
    stage: &'static str,
    finished: bool,
    cma_evaluations: u64,
    refine_evaluations: u64,
    random_evaluations: u64,
    cma_episodes: u64,
    refine_episodes: u64,
    random_episodes: u64,
    episodes: u64,
    wall_s: f64,
    budget: String,
    objective: String,
    best_gains: Option<serde_json::Value>,
    held_out: &'a [optimizer::run::Tested],
    provenance: &'a Provenance,
}

/// Loads the state to resume from DIR, checking it against the given campaign and model.
fn load_resume(
    dir: &Path,
    campaign: Option<(&Path, &Campaign)>,
    model_toml: Option<&String>,
) -> CliResult<RunState> {
    let path = dir.join(CHECKPOINT);
    if !path.is_file() {
        return Err(bad(format!(
            "--resume: {} does not exist; nothing to resume (run without --resume to start a campaign)",
            path.display()
        )));
    }
    let text =
        std::fs::read_to_string(&path).map_err(|e| io_error("read the checkpoint", &path, e))?;
    let state = from_text(&text).map_err(|e| {
        bad(format!(
            "{}: corrupt checkpoint: {e}; refusing to resume and leaving the file as it is (remove the directory to start again)",
            path.display()
        ))
    })?;
    if let Some((file, _)) = campaign.filter(|(_, c)| **c != state.campaign) {
        return Err(bad(format!(
            "{}: differs from the campaign in {} (see its campaign.toml); resume without a CAMPAIGN file or with the same one",
            file.display(),
            path.display()
        )));
    }
    if model_toml.is_some_and(|m| state.model_toml.as_ref() != Some(m)) {
        return Err(bad(format!(
            "--model: differs from the model the campaign in {} started with; resume without --model or with the same file",
            path.display()
        )));
    }
    Ok(state)
}

/// Checks `--out DIR` for a fresh campaign: missing, or an empty directory.
fn check_fresh_dir(dir: &Path) -> CliResult<()> {
    if dir.as_os_str().is_empty() {
        return Err(bad("--out: expected a directory path, got an empty one"));
    }
    if !dir.exists() {
        let parent = match dir.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        if !parent.is_dir() {
            return Err(bad(format!(
                "--out {}: its parent directory {} does not exist",
                dir.display(),
                parent.display()
            )));
        }
        return Ok(());
    }
    if !dir.is_dir() {
        return Err(bad(format!(
            "--out {}: exists and is not a directory",
            dir.display()
        )));
    }
    let mut entries = std::fs::read_dir(dir).map_err(|e| io_error("read the directory", dir, e))?;
    if entries.next().is_some() {
        return Err(bad(format!(
            "--out {}: the directory is not empty; pass --resume to continue the campaign in it, or choose another directory",
            dir.display()
        )));
    }
    Ok(())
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

/// One line of progress.
fn progress_line(s: &RunState, p: &Progress) -> String {
    let (tuned, random) = s.best_scores();
    let best = |r: Option<&optimizer::run::Record>| {
        r.map_or("-".to_string(), |r| {
            format!(
                "{:.1}% success (CVaR time {:.1} s)",
                100.0 * r.score.success_rate,
                r.score.cvar_time_s
            )
        })
    };
    let budget = s.campaign.search_episodes();
    match p.stage {
        Stage::Cma | Stage::Refine => format!(
            "{} batch {}: episodes {}/{budget}{}, best {}",
            p.stage.name(),
            p.batch,
            s.tuned_episodes(),
            s.generations
                .last()
                .filter(|_| p.stage == Stage::Cma)
                .map_or(String::new(), |g| format!(
                    " ({} per candidate, halves' rank correlation {:.2})",
                    g.per_candidate, g.rank_correlation
                )),
            best(tuned)
        ),
        Stage::Random => format!(
            "random search batch {}: episodes {}/{}, best {}",
            p.batch,
            s.random_episodes,
            s.tuned_episodes(),
            best(random)
        ),
        Stage::Select => format!(
            "selection: {} candidates and Table 1 on {} validation scenarios",
            s.candidates.len(),
            s.campaign.selection.scenarios
        ),
        Stage::Test | Stage::Done => format!(
            "held-out test: {} episodes per gain table",
            s.campaign.report.test_episodes
        ),
    }
}

/// Runs `optimize`.
pub fn run(a: &OptimizeArgs) -> CliResult<()> {
    if a.print_default {
        return print_stdout(DEFAULT_CAMPAIGN);
    }
    let dir: PathBuf = a
        .out
        .clone()
        .ok_or_else(|| bad("--out DIR is required (the run directory)"))?;
    let given = match &a.campaign {
        Some(p) => Some((p.clone(), load_campaign(p)?)),
        None => None,
    };
    let model_toml = match &a.model {
        Some(p) => Some(load_model(Some(p), None)?.to_toml_string()),
        None => None,
    };
    check_backend(a.backend)?;
    let resumed = if a.resume {
        let c = given.as_ref().map(|(p, c)| (p.as_path(), c));
        Some(load_resume(&dir, c, model_toml.as_ref())?)
    } else {
        check_fresh_dir(&dir)?;
        None
    };
    let campaign = match (&resumed, given) {
        (Some(s), _) => s.campaign.clone(),
        (None, Some((_, c))) => c,
        (None, None) => default_campaign(),
    };
    let model = match resumed.as_ref().and_then(|s| s.model_toml.as_ref()) {
        Some(text) => engine::Model::from_toml_str(text).map_err(|e| {
            bad(format!(
                "{CHECKPOINT}: the stored model: {}: {}",
                e.field, e.message
            ))
        })?,
        None if resumed.is_some() => engine::Model::default(),
        None => load_model(a.model.as_deref(), None)?,
    };

    let (mut backend, _threads) = start_backend(a.backend, a.threads)?;
    let (rev, dirty) = build_git_info();
    let mut state = match resumed {
        Some(mut s) => {
            if s.stage != Stage::Done {
                s.provenance.resumes.push(Resume {
                    at: now_utc(),
                    stage: s.stage.name().into(),
                    backend: backend.name().into(),
                    adapter: backend.adapter(),
                    git_revision: rev.clone(),
                });
            }
            s
        }
        None => {
            let provenance = Provenance {
                version: env!("CARGO_PKG_VERSION").into(),
                git_revision: rev,
                git_dirty: dirty,
                backend: backend.name().into(),
                adapter: backend.adapter(),
                master_seed: campaign.seed,
                scenario_hash: campaign.scenario_hash(),
                budget: format!(
                    "{} search episodes of {} s (at least {} per candidate); random search the same",
                    campaign.search_episodes(),
                    campaign.scenarios.duration_s,
                    campaign.scenarios.per_generation,
                ),
                objective: campaign.objective_line(),
                started_at: now_utc(),
                finished_at: None,
                resumes: Vec::new(),
            };
            let s = RunState::new(campaign.clone(), model_toml.clone(), provenance)
                .map_err(from_optimizer)?;
            std::fs::create_dir_all(&dir).map_err(|e| io_error("create the directory", &dir, e))?;
            write_checkpoint(&dir, &s)?;
            write_file(&dir.join("campaign.toml"), &s.campaign.to_toml())?;
            s
        }
    };

    let started = Instant::now();
    let start_episodes = state.episodes;
    let total = state.planned_episodes().max(state.episodes + 1);
    let bar = std::io::stderr().is_terminal().then(|| {
        let bar = ProgressBar::new(total);
        bar.set_style(
            ProgressStyle::with_template(
                "{spinner} [{elapsed_precise}] [{bar:30}] {pos}/{len} episodes, ETA {eta} | {msg}",
            )
            .expect("a valid progress template")
            .progress_chars("=> "),
        );
        bar.set_position(state.episodes);
        bar.reset_eta();
        bar.enable_steady_tick(Duration::from_millis(250));
        bar
    });
    if bar.is_none() {
        note(&format!(
            "optimize: campaign {:?} into {} ({} on {}); {}",
            state.campaign.name,
            dir.display(),
            backend.name(),
            backend.adapter(),
            budget_line(&state)
        ));
    }
    let mut batches = 0u64;
    let mut stopped_early = false;
    {
        let mut runner = Runner::new(backend.as_mut(), &model);
        while state.stage != Stage::Done {
            let p = state.advance(&mut runner).map_err(from_optimizer)?;
            write_checkpoint(&dir, &state)?;
            let Some(p) = p else { continue };
            write_file(&dir.join("history.csv"), &history_csv(&state))?;
            batches += 1;
            let line = progress_line(&state, &p);
            match &bar {
                Some(bar) => {
                    bar.set_position(state.episodes.min(total));
                    bar.set_message(line);
                }
                None => {
                    let done = (state.episodes - start_episodes) as f64;
                    let left = total.saturating_sub(state.episodes) as f64;
                    let eta = started.elapsed().as_secs_f64() / done.max(1.0) * left;
                    note(&format!(
                        "optimize: {line}; {}/{total} episodes, ETA {}",
                        state.episodes,
                        fmt_eta(eta)
                    ));
                }
            }
            if a.stop_after.is_some_and(|n| batches >= n) && state.stage != Stage::Done {
                stopped_early = true;
                break;
            }
        }
    }
    if let Some(bar) = &bar {
        bar.finish_and_clear();
    }
    if state.stage == Stage::Done && state.provenance.finished_at.is_none() {
        state.provenance.finished_at = Some(now_utc());
        write_checkpoint(&dir, &state)?;
    }
    write_outputs(&dir, &state)?;
    let wall_s = started.elapsed().as_secs_f64();
    if stopped_early {
        note(&format!(
            "optimize: stopped after {batches} batches at stage {}; continue with quadcpg optimize --out {} --resume",
            state.stage.name(),
            dir.display()
        ));
    }
    if a.json {
        let best = state.best_gains().map(|g| {
            serde_json::Value::Object(
                gain_table(&g)
                    .into_iter()
                    .map(|(k, v)| (k, serde_json::json!(v as f32)))
                    .collect(),
            )
        });
        return print_json(&OptimizeOut {
            out: dir.display().to_string(),
            campaign: &state.campaign.name,
            stage: state.stage.name(),
            finished: state.stage == Stage::Done,
            cma_evaluations: state.cma_evaluations,
            refine_evaluations: state.refine_evaluations,
            random_evaluations: state.random_evaluations,
            cma_episodes: state.cma_episodes,
            refine_episodes: state.refine_episodes,
            random_episodes: state.random_episodes,
            episodes: state.episodes,
            wall_s,
            budget: budget_line(&state),
            objective: state.campaign.objective_line(),
            best_gains: best,
            held_out: &state.tested,
            provenance: &state.provenance,
        });
    }
    let mut text = String::new();
    if state.stage == Stage::Done {
        text.push_str(&format!(
            "campaign {:?} done in {wall_s:.1} s: {}\n",
            state.campaign.name,
            budget_line(&state)
        ));
        for r in &state.tested {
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
        text.push_str(&format!(
            "tuned table: {}\nreport: {}\n",
            dir.join("best.toml").display(),
            dir.join("report.md").display()
        ));
    } else {
        text.push_str(&format!(
            "campaign {:?} stopped at stage {} after {wall_s:.1} s; checkpoint in {}\n",
            state.campaign.name,
            state.stage.name(),
            dir.join(CHECKPOINT).display()
        ));
    }
    print_stdout(&text)
}
