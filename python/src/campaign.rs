//! A campaign in ask/tell form: [`Campaign`], the [`WorkBatch`] it asks, the [`Worker`] that runs
//! it and the [`Outcomes`] told back.

use std::path::PathBuf;

use engine::inputs as input;
use engine::{Backend, CpuBackend};
use numpy::PyArray1;
use optimizer::Evaluator;
use optimizer::checkpoint::to_text;
use optimizer::objective::Outcome;
use optimizer::report::best_toml;
use optimizer::run::{RunState, Stage, WorkBatch as Work};
use optimizer::rundir::{Opening, RunDir};
use optimizer::runlock::RunLock;
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::convert::{
    bad, cpu_backend, from_optimizer, json_value, load_campaign, load_model, named_table,
    start_backend,
};

/// One batch of a campaign's work: every candidate on every scenario. Item `k` is candidate
/// `k // scenarios` on scenario `k % scenarios`; its outcome depends on the item alone. Picklable
/// (to ship to workers).
#[pyclass(module = "quadcpg._quadcpg", frozen)]
pub(crate) struct WorkBatch {
    work: Work,
}

#[pymethods]
impl WorkBatch {
    fn __len__(&self) -> usize {
        self.work.len()
    }

    /// The stage that asked: cma, refine, random, select or test.
    #[getter]
    fn stage(&self) -> String {
        self.work.stage.name().to_string()
    }

    /// The stage's batch number.
    #[getter]
    fn batch(&self) -> u64 {
        self.work.batch
    }

    /// Number of candidates.
    #[getter]
    fn candidates(&self) -> usize {
        self.work.gains.len()
    }

    /// Number of scenarios.
    #[getter]
    fn scenarios(&self) -> usize {
        self.work.scenarios.len()
    }

    /// The candidates' gain tables, as dicts.
    fn gains(&self) -> Vec<Vec<(String, f64)>> {
        self.work.gains.iter().map(named_table).collect()
    }

    /// `(candidate, scenario)` of item `k`.
    fn item(&self, k: usize) -> PyResult<(usize, usize)> {
        if k >= self.work.len() {
            return Err(bad(format!(
                "item {k}: the batch has {} items",
                self.work.len()
            )));
        }
        Ok(self.work.item(k))
    }

    /// The batch as JSON.
    fn to_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.work).map_err(|e| PyRuntimeError::new_err(e.to_string()))
    }

    /// A batch from [`Self::to_json`]'s text.
    #[staticmethod]
    fn from_json(text: &str) -> PyResult<Self> {
        serde_json::from_str(text)
            .map(|work| Self { work })
            .map_err(|e| {
                bad(format!(
                    "work batch: not valid JSON: {}",
                    input::one_line(&e.to_string())
                ))
            })
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        reduce_by_json(py, "WorkBatch", self.to_json()?)
    }

    fn __repr__(&self) -> String {
        format!(
            "WorkBatch(stage={:?}, batch={}, candidates={}, scenarios={}, items={})",
            self.work.stage.name(),
            self.work.batch,
            self.work.gains.len(),
            self.work.scenarios.len(),
            self.work.len()
        )
    }
}

/// Pickling through JSON: `class.from_json(json)` rebuilds the object.
pub(crate) fn reduce_by_json<'py>(
    py: Python<'py>,
    class: &str,
    json: String,
) -> PyResult<(Bound<'py, PyAny>, (String,))> {
    let f = py
        .import("quadcpg._quadcpg")?
        .getattr(class)?
        .getattr("from_json")?;
    Ok((f, (json,)))
}

/// The outcomes of items `start .. start + len(self)` of a batch. Picklable.
#[pyclass(module = "quadcpg._quadcpg", frozen)]
#[derive(Clone)]
pub(crate) struct Outcomes {
    start: usize,
    outcomes: Vec<Outcome>,
}

#[pymethods]
impl Outcomes {
    fn __len__(&self) -> usize {
        self.outcomes.len()
    }

    /// The first item's index.
    #[getter]
    fn start(&self) -> usize {
        self.start
    }

    /// The outcomes as numpy arrays: `success`, `crossed`, `fell`, `t_cross_s` (NaN if none),
    /// `progress`, `speed_mps`, `cost_of_transport` (NaN if none).
    fn arrays<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let o = &self.outcomes;
        let d = PyDict::new(py);
        d.set_item(
            "success",
            PyArray1::from_vec(py, o.iter().map(|x| x.success).collect()),
        )?;
        d.set_item(
            "crossed",
            PyArray1::from_vec(py, o.iter().map(|x| x.crossed).collect()),
        )?;
        d.set_item(
            "fell",
            PyArray1::from_vec(py, o.iter().map(|x| x.fell).collect()),
        )?;
        let opt = |f: fn(&Outcome) -> Option<f64>| {
            PyArray1::from_vec(py, o.iter().map(|x| f(x).unwrap_or(f64::NAN)).collect())
        };
        d.set_item("t_cross_s", opt(|x| x.t_cross_s))?;
        d.set_item("progress", opt(|x| Some(x.progress)))?;
        d.set_item("speed_mps", opt(|x| Some(x.speed_mps)))?;
        d.set_item("cost_of_transport", opt(|x| x.cost_of_transport))?;
        Ok(d)
    }

    /// As JSON: `{"start": …, "outcomes": […]}`.
    fn to_json(&self) -> PyResult<String> {
        serde_json::to_string(&(self.start, &self.outcomes))
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))
    }

    /// Outcomes from [`Self::to_json`]'s text.
    #[staticmethod]
    fn from_json(text: &str) -> PyResult<Self> {
        let (start, outcomes): (usize, Vec<Outcome>) = serde_json::from_str(text).map_err(|e| {
            bad(format!(
                "outcomes: not valid JSON: {}",
                input::one_line(&e.to_string())
            ))
        })?;
        Ok(Self { start, outcomes })
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        reduce_by_json(py, "Outcomes", self.to_json()?)
    }

    fn __repr__(&self) -> String {
        format!(
            "Outcomes(start={}, items={})",
            self.start,
            self.outcomes.len()
        )
    }
}

/// The engine on this process: runs the items of work batches on its backend (`cpu`: SIMD lanes
/// on `threads` rayon threads, all cores by default; `gpu`; or `auto`).
#[pyclass(module = "quadcpg._quadcpg")]
pub(crate) struct Worker {
    backend: Box<dyn Backend + Send + Sync>,
}

#[pymethods]
impl Worker {
    #[new]
    #[pyo3(signature = (threads=None, simd="auto", backend="cpu"))]
    fn new(py: Python<'_>, threads: Option<usize>, simd: &str, backend: &str) -> PyResult<Self> {
        Ok(Self {
            backend: start_backend(py, backend, threads, simd)?,
        })
    }

    /// The device, as provenance records it.
    #[getter]
    fn adapter(&self) -> String {
        self.backend.adapter()
    }

    /// `cpu` or `gpu`: the backend it runs (what `auto` chose).
    #[getter]
    fn backend(&self) -> &'static str {
        self.backend.name()
    }

    /// The outcomes of items `start .. stop` (default: all) of `batch`, with the GIL released.
    #[pyo3(signature = (batch, start=0, stop=None))]
    fn run(
        &mut self,
        py: Python<'_>,
        batch: &WorkBatch,
        start: usize,
        stop: Option<usize>,
    ) -> PyResult<Outcomes> {
        let stop = stop.unwrap_or(batch.work.len());
        let work = &batch.work;
        let backend = self.backend.as_mut();
        let outcomes = py
            .detach(|| work.run(backend, start..stop))
            .map_err(from_optimizer)?;
        Ok(Outcomes { start, outcomes })
    }
}

/// A campaign in ask/tell form, writing its run directory as `quadcpg optimize` does: the
/// checkpoint and history.csv after every tell, the report and best.* when done.
#[pyclass(module = "quadcpg._quadcpg")]
pub(crate) struct Campaign {
    state: RunState,
    dir: RunDir,
}

/// The state of a fresh or resumed campaign, every input checked, nothing written; `true` when
/// fresh (the directory is still to be created). With `lock`, a resume holds the directory's
/// lock, returned with it (a fresh start takes it when its directory is created).
pub(crate) fn prepare_campaign(
    out: &std::path::Path,
    campaign: Option<PathBuf>,
    campaign_toml: Option<String>,
    model: Option<&Bound<'_, PyAny>>,
    resume: bool,
    (backend, adapter): (&str, &str),
    lock: bool,
) -> PyResult<(RunState, bool, Option<RunLock>)> {
    let given = match (&campaign, &campaign_toml) {
        (None, None) => None,
        _ => Some((
            campaign
                .as_ref()
                .map_or("campaign_toml".to_string(), |p| p.display().to_string()),
            load_campaign(campaign.clone(), campaign_toml.clone())?,
        )),
    };
    let given = given.as_ref().map(|(n, c)| (n.as_str(), c.clone()));
    let model = load_model(model)?;
    let (opening, held) = if lock {
        Opening::open(out, given, model, resume)
    } else {
        Opening::check(out, given, model, resume).map(|o| (o, None))
    }
    .map_err(from_optimizer)?;
    let (state, fresh) = opening.start(backend, adapter).map_err(from_optimizer)?;
    Ok((state, fresh, held))
}

#[pymethods]
impl Campaign {
    /// A fresh campaign into the empty or missing directory `out`, or with `resume=True` the
    /// one whose checkpoint is in `out` (a campaign or model given again must be the same).
    /// `backend` (`cpu` or `gpu`: what the workers run, a [`Worker`]'s `backend`) and `adapter`
    /// are the device provenance records (this process's CPU by default).
    #[new]
    #[pyo3(signature = (out, campaign=None, campaign_toml=None, model=None, resume=false, adapter=None, backend="cpu"))]
    fn new(
        out: PathBuf,
        campaign: Option<PathBuf>,
        campaign_toml: Option<String>,
        model: Option<&Bound<'_, PyAny>>,
        resume: bool,
        adapter: Option<String>,
        backend: &str,
    ) -> PyResult<Self> {
        if !matches!(backend, "cpu" | "gpu") {
            return Err(bad(format!(
                "backend: {backend:?}; expected cpu or gpu, the backend the workers run (a Worker's backend)"
            )));
        }
        let adapter = adapter.unwrap_or_else(|| CpuBackend::new().adapter());
        let (state, fresh, lock) = prepare_campaign(
            &out,
            campaign,
            campaign_toml,
            model,
            resume,
            (backend, &adapter),
            true,
        )?;
        let mut dir = RunDir::new(&out, lock);
        if fresh {
            dir.create(&state).map_err(from_optimizer)?;
        }
        Ok(Self { state, dir })
    }

    /// Checks what [`Campaign::new`] would be given (the directory, the campaign, the model, the
    /// checkpoint to resume) and writes nothing; raises as it would.
    #[staticmethod]
    #[pyo3(signature = (out, campaign=None, campaign_toml=None, model=None, resume=false))]
    fn check(
        out: PathBuf,
        campaign: Option<PathBuf>,
        campaign_toml: Option<String>,
        model: Option<&Bound<'_, PyAny>>,
        resume: bool,
    ) -> PyResult<()> {
        prepare_campaign(
            &out,
            campaign,
            campaign_toml,
            model,
            resume,
            ("cpu", ""),
            false,
        )
        .map(|_| ())
    }

    /// The next batch of work, or None once the campaign is done. Asking again before
    /// [`Self::tell`] gives the same batch.
    fn ask(&mut self) -> PyResult<Option<WorkBatch>> {
        Ok(self
            .state
            .ask()
            .map_err(from_optimizer)?
            .map(|work| WorkBatch { work }))
    }

    /// Advances the campaign with the outcomes of every item of the asked batch: one
    /// [`Outcomes`] or a list of them that together cover every item once (in any order). Writes
    /// the checkpoint and history.csv; once done, the report and best.*. Returns
    /// `(stage, batch, episodes)` of the batch told.
    fn tell(&mut self, results: &Bound<'_, PyAny>) -> PyResult<(String, u64, u64)> {
        let mut parts: Vec<Outcomes> = if let Ok(one) = results.extract::<Outcomes>() {
            vec![one]
        } else if let Ok(list) = results.downcast::<PyList>() {
            list.iter()
                .map(|o| o.extract::<Outcomes>())
                .collect::<PyResult<_>>()
                .map_err(|_| bad("tell: expected Outcomes or a list of Outcomes"))?
        } else {
            return Err(bad("tell: expected Outcomes or a list of Outcomes"));
        };
        parts.sort_by_key(|p| p.start);
        let mut next = 0;
        for p in &parts {
            if p.start != next {
                return Err(bad(format!(
                    "tell: the outcomes cover items from {} but item {next} is missing or told twice",
                    p.start
                )));
            }
            next += p.outcomes.len();
        }
        let outcomes: Vec<Outcome> = parts.into_iter().flat_map(|p| p.outcomes).collect();
        let p = self.state.tell(outcomes).map_err(from_optimizer)?;
        self.dir.after_batch(&self.state).map_err(from_optimizer)?;
        if self.state.solver.stage == Stage::DONE {
            if self.state.config.campaign.report.envelope.is_some() {
                // The report's envelope runs here, on this process's CPU (as the command line's
                // does on its backend: the CPU results are the same on any thread count).
                let mut cpu = cpu_backend(None, "auto")?;
                self.dir
                    .envelope(&mut self.state, &mut cpu)
                    .map_err(from_optimizer)?;
            }
            self.dir.finish(&mut self.state).map_err(from_optimizer)?;
            self.dir.release();
        }
        Ok((p.stage.name().to_string(), p.batch, p.episodes))
    }

    /// Runs the campaign to the end in this process (ask, run on `worker` or a new one, tell).
    #[pyo3(signature = (worker=None))]
    fn run(&mut self, py: Python<'_>, worker: Option<&Bound<'_, Worker>>) -> PyResult<()> {
        let mut own;
        let mut borrowed;
        let w: &mut Worker = match worker {
            Some(w) => {
                borrowed = w.borrow_mut();
                &mut borrowed
            }
            None => {
                own = Worker::new(py, None, "auto", "cpu")?;
                &mut own
            }
        };
        let Self { state, dir } = self;
        py.detach(|| {
            let mut runner = Evaluator::new(w.backend.as_mut(), state.base_model());
            dir.drive(state, &mut runner, |_, _| true)
        })
        .map_err(from_optimizer)?;
        if state.solver.stage == Stage::DONE {
            dir.release();
        }
        Ok(())
    }

    /// Writes the report, objective plot and (once done) best.* now; a campaign that is done
    /// has written them already.
    fn finish(&mut self) -> PyResult<()> {
        self.dir.finish(&mut self.state).map_err(from_optimizer)
    }

    /// Whether the campaign is done.
    #[getter]
    fn done(&self) -> bool {
        self.state.solver.stage == Stage::DONE
    }

    /// Where it stands: cma, refine, random, select, test or done.
    #[getter]
    fn stage(&self) -> String {
        self.state.solver.stage.name().to_string()
    }

    /// Episodes simulated so far.
    #[getter]
    fn episodes(&self) -> u64 {
        self.state.archive.episodes
    }

    /// Episodes the whole campaign will have run (an estimate for progress display).
    #[getter]
    fn planned_episodes(&self) -> u64 {
        self.state.planned_episodes()
    }

    /// The run directory.
    #[getter]
    fn out(&self) -> PathBuf {
        self.dir.path.clone()
    }

    /// The tuned gain table, once selected: a dict.
    fn best_gains(&self) -> Option<Vec<(String, f64)>> {
        self.state.best_gains().map(|g| named_table(&g))
    }

    /// best.toml's text, once done.
    fn best_toml(&self) -> Option<String> {
        (self.state.solver.stage == Stage::DONE).then(|| best_toml(&self.state))
    }

    /// The held-out results (once done): a list of dicts with `label`, `success_rate`, `ci95`,
    /// `episodes`, ….
    fn tested<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_value(py, &self.state.archive.tested)
    }

    /// The whole state as the checkpoint's text.
    fn checkpoint_text(&self) -> String {
        to_text(&self.state)
    }
}
