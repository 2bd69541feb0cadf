//! A campaign's run directory, the one place that writes it: `campaign.toml` and the first
//! `checkpoint.json` when it starts, the checkpoint and `history.csv` after every batch, and the
//! outputs (`report.md`, `objective.svg`/`.csv`, `best.*`, and `envelope.csv`/`.svg` when the
//! campaign asks for its envelope) at the end. `quadcpg optimize`, the
//! Python package's `Campaign` and its Ray driver all write through it, so their run directories
//! are the same files.
//!
//! Every file is written atomically ([`write_atomic`]): a campaign killed at any moment leaves the
//! previous checkpoint or the new one, and resumes from it ([`load_resume`]). One process at a
//! time writes a directory: it holds the directory's [`RunLock`] from before it reads the
//! checkpoint (a resume) or writes the first file (a fresh start) until it ends.

use std::path::{Path, PathBuf};

use engine::Model;

use crate::campaign::checkpoint::{from_text, to_text, write_atomic};
use crate::campaign::evaluate::Evaluator;
use crate::campaign::file::Campaign;
use crate::campaign::provenance::{Provenance, Resume, VERSION, build_git_info, now_utc};
use crate::campaign::report::{
    best_csv, best_json, best_model_toml, best_toml, history_csv, history_rows, provenance_json,
    report_md,
};
use crate::campaign::run::{Progress, RunState, Stage};
use crate::campaign::runlock::{LOCK, RunLock};
use crate::error::OptimizerError;
use crate::plot::campaign_plot;

/// The checkpoint's file name in the run directory.
pub const CHECKPOINT: &str = "checkpoint.json";

fn bad(m: String) -> OptimizerError {
    OptimizerError::Input(m)
}

fn io_error(what: &str, path: &Path, e: std::io::Error) -> OptimizerError {
    bad(format!("{}: cannot {what}: {e}", path.display()))
}

/// A fresh campaign's provenance: this build, the backend it runs on, the campaign's seed,
/// scenario hash, budget and objective, and the start time.
pub fn provenance(campaign: &Campaign, backend: &str, adapter: &str) -> Provenance {
    let (git_revision, git_dirty) = build_git_info();
    Provenance {
        version: VERSION.into(),
        git_revision,
        git_dirty,
        backend: backend.into(),
        adapter: adapter.into(),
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
    }
}

/// Checks `--out DIR` for a fresh campaign: missing (with an existing parent), or an empty
/// directory (a free `run.lock` alone, left by a start killed before its first checkpoint, counts
/// as empty).
pub fn check_fresh(dir: &Path) -> Result<(), OptimizerError> {
    if dir.as_os_str().is_empty() {
        return Err(bad(
            "--out: expected a directory path, got an empty one".into()
        ));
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
    RunLock::check_free(dir)?;
    nothing_but_the_lock(dir)
}

/// Refuses a directory that holds anything but its `run.lock`.
fn nothing_but_the_lock(dir: &Path) -> Result<(), OptimizerError> {
    let mut entries = std::fs::read_dir(dir).map_err(|e| io_error("read the directory", dir, e))?;
    if entries.any(|e| e.map_or(true, |e| e.file_name() != LOCK)) {
        return Err(bad(format!(
            "--out {}: the directory is not empty; pass --resume to continue the campaign in it, or choose another directory",
            dir.display()
        )));
    }
    Ok(())
}

/// Loads the state to resume from `dir`, checking it against the campaign given again (its file
/// name, for the message) and the model given again, if any. Then [`record_resume`] it.
pub fn load_resume(
    dir: &Path,
    campaign: Option<(&str, &Campaign)>,
    model: Option<&Model>,
) -> Result<RunState, OptimizerError> {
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
    if let Some((file, _)) = campaign.filter(|(_, c)| **c != state.config.campaign) {
        return Err(bad(format!(
            "{file}: differs from the campaign in {} (see its campaign.toml); resume without a CAMPAIGN file or with the same one",
            path.display()
        )));
    }
    if model.is_some_and(|m| state.base_model() != m) {
        return Err(bad(format!(
            "--model: differs from the model the campaign in {} started with; resume without --model or with the same file",
            path.display()
        )));
    }
    Ok(state)
}

/// Notes in a resumed campaign's provenance (unless it is done) when, where and on which build
/// it continues.
pub fn record_resume(state: &mut RunState, backend: &str, adapter: &str) {
    if state.solver.stage != Stage::DONE {
        state.config.provenance.resumes.push(Resume {
            at: now_utc(),
            stage: state.solver.stage.name().into(),
            backend: backend.into(),
            adapter: adapter.into(),
            git_revision: build_git_info().0,
        });
    }
}

/// A campaign about to run in a directory, checked before any backend starts: resumed from its
/// checkpoint, or fresh (the directory empty or missing). The set-up of `quadcpg optimize` and
/// of Python's `Campaign`.
#[derive(Debug)]
pub enum Opening {
    /// The checkpoint's state, not yet told which backend resumes it.
    Resumed(Box<RunState>),
    /// A fresh campaign (the given one, or the embedded default) and its model.
    Fresh {
        /// The campaign.
        campaign: Box<Campaign>,
        /// The model when one was given (None: the built-in one).
        model: Option<Model>,
    },
}

impl Opening {
    /// Checks `dir` for a resume (`resume`) or a fresh start, and writes nothing. `given` is a
    /// campaign the user named (with how it was named), which a resume must match, as must
    /// `model`. A directory whose lock another process holds is refused.
    pub fn check(
        dir: &Path,
        given: Option<(&str, Campaign)>,
        model: Option<Model>,
        resume: bool,
    ) -> Result<Self, OptimizerError> {
        if resume {
            RunLock::check_free(dir)?;
        }
        Self::checked(dir, given, model, resume)
    }

    /// [`Self::check`] for a campaign that will run: a resume takes the directory's lock before
    /// it reads the checkpoint and returns it held (a fresh start takes it in
    /// [`RunDir::create`], once its directory exists).
    pub fn open(
        dir: &Path,
        given: Option<(&str, Campaign)>,
        model: Option<Model>,
        resume: bool,
    ) -> Result<(Self, Option<RunLock>), OptimizerError> {
        let lock = if resume && dir.join(CHECKPOINT).is_file() {
            Some(RunLock::acquire(dir)?)
        } else {
            None
        };
        Ok((Self::checked(dir, given, model, resume)?, lock))
    }

    /// The checks of [`Self::check`] but the lock's.
    fn checked(
        dir: &Path,
        given: Option<(&str, Campaign)>,
        model: Option<Model>,
        resume: bool,
    ) -> Result<Self, OptimizerError> {
        if resume {
            let s = load_resume(dir, given.as_ref().map(|(n, c)| (*n, c)), model.as_ref())?;
            return Ok(Self::Resumed(Box::new(s)));
        }
        check_fresh(dir)?;
        let campaign = match given {
            Some((_, c)) => c,
            None => Campaign::from_toml(crate::DEFAULT_CAMPAIGN)
                .map_err(|e| OptimizerError::Internal(e.to_string()))?,
        };
        Ok(Self::Fresh {
            campaign: Box::new(campaign),
            model,
        })
    }

    /// The state to run on `backend` (`adapter`): a resume recorded in the provenance, or a
    /// fresh state with its provenance. Returns whether it is fresh (its directory still to be
    /// created).
    pub fn start(self, backend: &str, adapter: &str) -> Result<(RunState, bool), OptimizerError> {
        match self {
            Self::Resumed(s) => {
                let mut s = *s;
                record_resume(&mut s, backend, adapter);
                Ok((s, false))
            }
            Self::Fresh { campaign, model } => {
                let prov = provenance(&campaign, backend, adapter);
                Ok((RunState::new(*campaign, model, prov)?, true))
            }
        }
    }
}

/// A run directory being written, and its lock while this process holds it.
#[derive(Debug)]
pub struct RunDir {
    /// Its path.
    pub path: PathBuf,
    lock: Option<RunLock>,
    /// The records `history.csv` holds, once this process wrote it whole (None before: the
    /// first write is whole, which also mends a file a killed run left short or torn).
    history_rows: std::sync::Mutex<Option<usize>>,
}

impl RunDir {
    /// A run directory at `path` (nothing is written yet), holding `lock` if given (a resume's,
    /// from [`Opening::open`]).
    pub fn new(path: impl Into<PathBuf>, lock: Option<RunLock>) -> Self {
        Self {
            path: path.into(),
            lock,
            history_rows: std::sync::Mutex::new(None),
        }
    }

    /// Releases the directory's lock (once the campaign is done; dropping it does the same).
    pub fn release(&mut self) {
        self.lock = None;
    }

    fn write(&self, name: &str, text: &str) -> Result<(), OptimizerError> {
        let path = self.path.join(name);
        // The directory was checked before the campaign started: a failure now (a full disk) is
        // not bad input.
        write_atomic(&path, text.as_bytes()).map_err(|e| {
            OptimizerError::Io(format!("{}: cannot write the file: {e}", path.display()))
        })
    }

    /// Starts a fresh campaign: creates the directory, takes its lock, checks again that no
    /// other process started in it meanwhile, and writes `checkpoint.json` and `campaign.toml`
    /// (the resolved campaign). Check it with [`check_fresh`] first.
    pub fn create(&mut self, state: &RunState) -> Result<(), OptimizerError> {
        std::fs::create_dir_all(&self.path)
            .map_err(|e| io_error("create the directory", &self.path, e))?;
        if self.lock.is_none() {
            self.lock = Some(RunLock::acquire(&self.path)?);
        }
        nothing_but_the_lock(&self.path)?;
        self.checkpoint(state)?;
        self.write("campaign.toml", &state.config.campaign.to_toml())
    }

    /// Writes `checkpoint.json`.
    pub fn checkpoint(&self, state: &RunState) -> Result<(), OptimizerError> {
        self.write(CHECKPOINT, &to_text(state))
    }

    /// What follows every batch: the checkpoint, then the batch's rows appended to
    /// `history.csv` (the whole file on this process's first write).
    pub fn after_batch(&self, state: &RunState) -> Result<(), OptimizerError> {
        self.checkpoint(state)?;
        let n = state.archive.records.len();
        let mut written = self
            .history_rows
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        match *written {
            Some(done) if done <= n => {
                let path = self.path.join("history.csv");
                let rows = history_rows(state, done);
                std::fs::OpenOptions::new()
                    .append(true)
                    .open(&path)
                    .and_then(|mut f| std::io::Write::write_all(&mut f, rows.as_bytes()))
                    .map_err(|e| {
                        OptimizerError::Io(format!(
                            "{}: cannot write the file: {e}",
                            path.display()
                        ))
                    })?;
            }
            _ => self.write("history.csv", &history_csv(state))?,
        }
        *written = Some(n);
        Ok(())
    }

    /// What ends a run (done, or stopped early): the finish time once done, the checkpoint, and
    /// every output (`best.*` once done).
    pub fn finish(&self, state: &mut RunState) -> Result<(), OptimizerError> {
        if state.solver.stage == Stage::DONE && state.config.provenance.finished_at.is_none() {
            state.config.provenance.finished_at = Some(now_utc());
        }
        self.checkpoint(state)?;
        self.write("history.csv", &history_csv(state))?;
        *self
            .history_rows
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner) = Some(state.archive.records.len());
        let samples: Vec<(&str, u64, f64)> = state
            .archive
            .records
            .iter()
            .filter(|r| r.role == "sample")
            .map(|r| (r.method.name(), r.batch, r.score.success_rate))
            .collect();
        let (svg, csv) = campaign_plot(&samples);
        self.write("objective.svg", &svg)?;
        self.write("objective.csv", &csv)?;
        self.write("report.md", &report_md(state))?;
        if state.solver.stage == Stage::DONE {
            self.write("best.toml", &best_toml(state))?;
            self.write("best.json", &best_json(state))?;
            let prov = serde_json::to_string_pretty(&provenance_json(state))
                .map_err(|e| OptimizerError::Internal(format!("provenance JSON: {e}")))?;
            self.write("best.provenance.json", &format!("{prov}\n"))?;
            self.write("best.csv", &best_csv(state))?;
            if let Some(m) = best_model_toml(state) {
                self.write("best.model.toml", &m)?;
            }
        }
        Ok(())
    }

    /// Runs the report's envelope of a finished campaign that asks for one (`[report.envelope]`)
    /// and has none yet: Table 1 and the tuned table, each on its own model, over every family of
    /// `quadcpg experiment envelope`. Stores it in the state (so that a resume does not run it
    /// again), checkpoints, and writes `envelope.csv` and `envelope.svg`.
    pub fn envelope(
        &self,
        state: &mut RunState,
        backend: &mut dyn engine::Backend,
    ) -> Result<(), OptimizerError> {
        let Some(cfg) = state.config.campaign.report.envelope.clone() else {
            return Ok(());
        };
        if state.solver.stage != Stage::DONE || state.archive.envelope.is_some() {
            return Ok(());
        }
        let Some(tuned) = state.best_gains() else {
            return Ok(());
        };
        let base = state.base_model();
        let tuned_model = state.best_model().unwrap_or_else(|| base.clone());
        let grids = crate::experiments::envelope::Grid::defaults_for::<&str>(
            &[],
            cfg.points,
            "report.envelope.families",
            "report.envelope.points",
        )
        .map_err(|e| bad(e.0))?;
        let mut whole: Option<crate::experiments::envelope::Envelope> = None;
        for (label, gains, model) in [
            ("table1", state.base_gains(), base),
            ("tuned", tuned, &tuned_model),
        ] {
            let spec = crate::experiments::envelope::EnvelopeSpec {
                tables: vec![crate::experiments::envelope::Table {
                    label: label.into(),
                    gains,
                }],
                grids: grids.clone(),
                starts: cfg.starts,
                duration: cfg.duration_s as f32,
                seed: state.config.campaign.seed,
                knee_is_fall: state.config.campaign.scenarios.knee_is_fall,
                extend: cfg.extend,
            };
            let e = spec
                .run(model, state.config.campaign.reflex_bits(), backend)
                .map_err(|e| bad(format!("report.envelope: {e}")))?;
            match &mut whole {
                None => whole = Some(e),
                Some(w) => {
                    w.curves.extend(e.curves);
                    w.episodes += e.episodes;
                }
            }
        }
        let e = whole.expect("two tables ran");
        self.write("envelope.csv", &e.csv())?;
        self.write("envelope.svg", &e.svg())?;
        state.archive.envelope = Some(e);
        self.checkpoint(state)
    }

    /// A campaign run in its directory: [`RunState::drive`] on `runner`, each batch followed by
    /// [`Self::after_batch`] and `observe`, which stops the run early by returning false; then
    /// [`Self::finish`]. Returns the batches run.
    pub fn drive(
        &self,
        state: &mut RunState,
        runner: &mut Evaluator,
        mut observe: impl FnMut(&RunState, &Progress) -> bool,
    ) -> Result<u64, OptimizerError> {
        let batches = state.drive(runner, |s, p| {
            self.after_batch(s)?;
            Ok(observe(s, p))
        })?;
        self.envelope(state, &mut *runner.backend)?;
        self.finish(state)?;
        Ok(batches)
    }
}
