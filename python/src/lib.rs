//! `quadcpg._quadcpg`: the native module of the Python package.
//!
//! - [`Batch`]: a batch of instances stepped in place (the GIL released), its state and metrics as
//!   numpy arrays, and optionally the trajectory of chosen instances; [`simulate`] is a batch run
//!   for a duration, with the same starts, set-ups and results as `quadcpg simulate`.
//! - [`evaluate`]: a gain table on held-out scenarios, the same result as `quadcpg evaluate`.
//! - [`Campaign`]: a campaign in ask/tell form over the optimiser's `RunState`, writing the same
//!   run directory as `quadcpg optimize`; [`Worker`] runs the items of a [`WorkBatch`] (in any
//!   pieces, anywhere) and returns [`Outcomes`] to tell.
//!
//! Bad input raises `ValueError` with the command line's one-line message; a failed write
//! raises `OSError`; nothing panics across the boundary.

use std::path::PathBuf;

use engine::controller::REFLEX_ALL;
use engine::inputs::{self as input, BadInput};
use engine::model::COORDINATE_NAMES;
use engine::starts::instance_starts;
use engine::state::{FLAG_FIX_BASE, STATUS_FROZEN};
use engine::terrains::TerrainSet;
use engine::{
    Backend, CpuBackend, Episode, Gains, InstanceParams, LaneWidth, Model, ModelConsts, NDOF,
};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3};
use optimizer::campaign::{Campaign as CampaignFile, DEFAULT_CAMPAIGN};
use optimizer::checkpoint::to_text;
use optimizer::heldout::{HeldoutRequest, heldout};
use optimizer::objective::Outcome;
use optimizer::report::best_toml;
use optimizer::rng::Split;
use optimizer::run::{RunState, Stage, WorkBatch as Work, gain_table};

/// A gain table as Python sees it: `[(name, value), ...]` in table order.
fn named_table(g: &Gains) -> Vec<(String, f64)> {
    gain_table(g)
        .into_iter()
        .map(|(id, v)| (id.name().to_string(), v))
        .collect()
}
use optimizer::rundir::{Opening, RunDir};
use optimizer::{OptimizerError, Runner};
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

fn bad(m: impl Into<String>) -> PyErr {
    PyValueError::new_err(m.into())
}

fn from_optimizer(e: OptimizerError) -> PyErr {
    match e {
        OptimizerError::Input(m) => PyValueError::new_err(m),
        OptimizerError::Io(m) => PyOSError::new_err(m),
        other => PyRuntimeError::new_err(other.to_string()),
    }
}

/// Bad input as `ValueError`.
fn bad_input(e: BadInput) -> PyErr {
    PyValueError::new_err(e.0)
}

/// A serialisable value as Python's `json.loads` of its JSON (the dict of a command's `--json`).
fn json_value<'py>(py: Python<'py>, v: &impl serde::Serialize) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(v).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    py.import("json")?.call_method1("loads", (text,))
}

/// An experiment's gains, model and the step count of `duration` on that model.
fn gains_model_steps(
    gains: Option<&Bound<'_, PyAny>>,
    model: Option<&Bound<'_, PyAny>>,
    duration: f32,
) -> PyResult<(Gains, Model, u32)> {
    let (gains, _) = load_gains(gains)?;
    let model = load_model(model)?.unwrap_or_default();
    let steps = input::steps_for("duration", duration, model.sim.dt).map_err(bad_input)?;
    Ok((gains, model, steps))
}

/// A dict as JSON text (through Python's own json module).
fn dict_json(obj: &Bound<'_, PyAny>) -> PyResult<String> {
    let json = obj.py().import("json")?;
    json.call_method1("dumps", (obj,))?.extract()
}

/// What a `gains=` or `model=` argument is: absent, a file, or a dict.
enum Source {
    None,
    File(PathBuf),
    Dict(String),
}

fn source(what: &str, obj: Option<&Bound<'_, PyAny>>) -> PyResult<Source> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else {
        return Ok(Source::None);
    };
    if obj.is_instance_of::<PyDict>() {
        return Ok(Source::Dict(dict_json(obj)?));
    }
    match obj.extract::<PathBuf>() {
        Ok(p) => Ok(Source::File(p)),
        Err(_) => Err(bad(format!(
            "{what}: expected None, a dict or a path to a file, got {}",
            obj.get_type().name()?
        ))),
    }
}

/// The gain table of `gains=`: Table 1, a TOML/JSON file (as `--gains`), or a dict.
fn load_gains(obj: Option<&Bound<'_, PyAny>>) -> PyResult<(Gains, String)> {
    let gains = match source("gains", obj)? {
        Source::None => return Ok((Gains::default(), "Table 1".into())),
        Source::Dict(json) => (input::gains_from_json("gains", &json), "gains".into()),
        Source::File(p) => (
            input::load_gains("gains", Some(&p)),
            p.display().to_string(),
        ),
    };
    Ok((gains.0.map_err(bad_input)?, gains.1))
}

/// The model of `model=`: the built-in one, a TOML file (as `--model`), or a dict of the TOML's
/// tables.
fn load_model(obj: Option<&Bound<'_, PyAny>>) -> PyResult<Option<Model>> {
    match source("model", obj)? {
        Source::None => Ok(None),
        Source::Dict(json) => input::model_from_json("model", &json).map(Some),
        Source::File(p) => input::load_model("model", Some(&p), None).map(Some),
    }
    .map_err(bad_input)
}

/// The campaign of `campaign=` (a TOML file) or `campaign_toml=` (its text); the default one
/// when neither is given.
fn load_campaign(path: Option<PathBuf>, text: Option<String>) -> PyResult<CampaignFile> {
    match (path, text) {
        (Some(_), Some(_)) => Err(bad(
            "campaign: give a file (campaign=) or its text (campaign_toml=), not both",
        )),
        (Some(p), None) => CampaignFile::load("campaign", &p).map_err(bad_input),
        (None, Some(t)) => CampaignFile::from_text("campaign_toml", &t).map_err(bad_input),
        (None, None) => CampaignFile::from_toml(DEFAULT_CAMPAIGN)
            .map_err(|e| PyRuntimeError::new_err(e.to_string())),
    }
}

fn lane_width(simd: &str) -> PyResult<LaneWidth> {
    input::lane_width("simd", simd).map_err(bad_input)
}

fn cpu_backend(threads: Option<usize>, simd: &str) -> PyResult<CpuBackend> {
    let width = lane_width(simd)?;
    let b = match threads {
        Some(n) => {
            input::at_least_one("threads", n, "").map_err(bad_input)?;
            CpuBackend::with_threads(n).map_err(|e| PyRuntimeError::new_err(e.to_string()))?
        }
        None => CpuBackend::new(),
    };
    Ok(b.with_lanes(width))
}

/// A batch of instances on one model, stepped in place.
///
/// Instance i starts as in `quadcpg simulate --seed SEED`: instance 0 standing at x = 0 with CPG
/// phase 0, the others with a phase and a ±5 cm start offset drawn from the seed, on the terrain
/// SPEC (a single `random:SEED:D` gives instance i `random:(SEED+i):D`).
#[pyclass(module = "quadcpg._quadcpg")]
struct Batch {
    consts: ModelConsts,
    dt: f32,
    set: TerrainSet,
    terrain_names: Vec<String>,
    batch: engine::Batch,
    phases: Vec<f32>,
    x_starts: Vec<f32>,
    pool: rayon::ThreadPool,
    width: LaneWidth,
}

#[pymethods]
impl Batch {
    #[new]
    #[pyo3(signature = (terrain="flat", batch=1, seed=0, gains=None, model=None, reflexes="all", controller="cpg", fix_base=false, threads=None, simd="auto", push=None, friction=None, payload=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        terrain: &str,
        batch: usize,
        seed: u64,
        gains: Option<&Bound<'_, PyAny>>,
        model: Option<&Bound<'_, PyAny>>,
        reflexes: &str,
        controller: &str,
        fix_base: bool,
        threads: Option<usize>,
        simd: &str,
        push: Option<&str>,
        friction: Option<f32>,
        payload: Option<f32>,
    ) -> PyResult<Self> {
        input::at_least_one("batch", batch, "instance").map_err(bad_input)?;
        let model = load_model(model)?.unwrap_or_default();
        let (gains, _) = load_gains(gains)?;
        let reflexes = input::reflexes("reflexes", reflexes).map_err(bad_input)?;
        let kind = input::controller("controller", controller).map_err(bad_input)?;
        let terrains = input::terrains("terrain", terrain, batch).map_err(bad_input)?;
        let width = lane_width(simd)?;
        let mut pool = rayon::ThreadPoolBuilder::new();
        if let Some(n) = threads {
            pool = pool.num_threads(input::at_least_one("threads", n, "").map_err(bad_input)?);
        }
        let pool = pool
            .build()
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        let consts = ModelConsts::from_model(&model);
        let set = terrains.pack();
        let starts = instance_starts(seed, batch);
        let params = InstanceParams {
            terrain: 0,
            controller: kind as u32,
            flags: if fix_base { FLAG_FIX_BASE } else { 0 },
            reflexes,
        };
        let mut setups =
            engine::episode::standing_setups(&consts, &set, params, gains, &starts, |i| {
                terrains.index_of(i) as u32
            });
        let disturbances =
            input::disturbances(friction, payload, push, "push").map_err(bad_input)?;
        let push = disturbances.push;
        // A push must fit the run: a drawn time needs 3.1 s, the longest a Batch is told of here.
        let horizon = push.map_or(f32::INFINITY, |p| p.at.unwrap_or(3.0) + p.duration);
        disturbances
            .check(&model, horizon, ["friction", "payload", "push"])
            .map_err(|e| bad(input::field_message(&e)))?;
        for (s, d) in setups
            .iter_mut()
            .zip(disturbances.for_instances(consts.dt, seed, batch))
        {
            s.disturbance = d;
        }
        Ok(Self {
            consts,
            dt: model.sim.dt,
            terrain_names: (0..batch)
                .map(|i| terrains.profiles[terrains.index_of(i)].name.clone())
                .collect(),
            set,
            batch: engine::Batch::from_setups(&setups),
            phases: starts.iter().map(|s| s.phase).collect(),
            x_starts: starts.iter().map(|s| s.x).collect(),
            pool,
            width,
        })
    }

    fn __len__(&self) -> usize {
        self.batch.len()
    }

    /// s, the model's time step.
    #[getter]
    fn dt(&self) -> f32 {
        self.dt
    }

    /// Steps every instance `steps` times (fallen, diverged and stopped instances stay as they
    /// are), with the GIL released. With `record=[i, ...]`, returns the trajectory of those
    /// instances: an array `(steps + 1, len(record), 1 + 2·11)` of time, q and q̇ before the
    /// first step and after each; else None.
    #[pyo3(signature = (steps=1, record=None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        steps: u32,
        record: Option<Vec<usize>>,
    ) -> PyResult<Option<Bound<'py, PyArray3<f32>>>> {
        let n = self.batch.len();
        if let Some(bad_index) = record.as_ref().and_then(|r| r.iter().find(|&&i| i >= n)) {
            return Err(bad(format!(
                "record: instance {bad_index} but the batch has {n} instances (0..{})",
                n - 1
            )));
        }
        let Self {
            consts,
            set,
            batch,
            pool,
            width,
            ..
        } = self;
        let (consts, width) = (*consts, *width);
        let Some(record) = record else {
            py.detach(|| {
                pool.install(|| engine::step_batch_lanes(&consts, set, batch, steps, width))
            });
            return Ok(None);
        };
        let cols = 1 + 2 * NDOF;
        let rows = steps as usize + 1;
        let mut out = vec![0f32; rows * record.len() * cols];
        py.detach(|| {
            let put = |out: &mut [f32], row: usize, batch: &engine::Batch| {
                for (k, &i) in record.iter().enumerate() {
                    let s = &batch.states[i];
                    let at = (row * record.len() + k) * cols;
                    out[at] = s.time;
                    out[at + 1..at + 1 + NDOF].copy_from_slice(&s.q);
                    out[at + 1 + NDOF..at + cols].copy_from_slice(&s.qd);
                }
            };
            put(&mut out, 0, batch);
            pool.install(|| {
                for row in 1..rows {
                    engine::step_batch_lanes(&consts, set, batch, 1, width);
                    put(&mut out, row, batch);
                }
            });
        });
        let a = numpy::ndarray::Array3::from_shape_vec((rows, record.len(), cols), out)
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        Ok(Some(a.into_pyarray(py)))
    }

    /// Generalised coordinates, `(batch, 11)`, in `COORDINATES` order.
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f32>> {
        rows(py, self.batch.states.iter().map(|s| s.q.to_vec()))
    }

    /// Generalised velocities, `(batch, 11)`.
    #[getter]
    fn qd<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f32>> {
        rows(py, self.batch.states.iter().map(|s| s.qd.to_vec()))
    }

    /// s simulated per instance.
    #[getter]
    fn time<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f32>> {
        PyArray1::from_vec(py, self.batch.states.iter().map(|s| s.time).collect())
    }

    /// The engine's `STATUS_*` bits per instance.
    #[getter]
    fn status<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u32>> {
        PyArray1::from_vec(py, self.batch.states.iter().map(|s| s.status).collect())
    }

    /// Whether each instance is no longer stepped (fell, diverged or stopped).
    #[getter]
    fn frozen<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        PyArray1::from_vec(
            py,
            self.batch
                .states
                .iter()
                .map(|s| s.status & STATUS_FROZEN != 0)
                .collect(),
        )
    }

    /// Each instance's terrain spec.
    #[getter]
    fn terrain(&self) -> Vec<String> {
        self.terrain_names.clone()
    }

    /// Per-instance outcome and metrics as `quadcpg simulate --json` reports them, one numpy
    /// array per key (NaN where the CLI writes null), plus `phase` and `x_start_m`.
    fn episodes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let eps: Vec<Episode> = self
            .batch
            .states
            .iter()
            .zip(&self.batch.metrics)
            .map(|(s, m)| Episode::from_metrics(&self.consts, s, m))
            .collect();
        let d = PyDict::new(py);
        let flag = |f: fn(&Episode) -> bool| PyArray1::from_vec(py, eps.iter().map(f).collect());
        let num = |f: fn(&Episode) -> Option<f32>| {
            PyArray1::from_vec(py, eps.iter().map(|e| f(e).unwrap_or(f32::NAN)).collect())
        };
        d.set_item("fell", flag(|e| e.fell))?;
        d.set_item("diverged", flag(|e| e.diverged))?;
        d.set_item("crossed", flag(|e| e.crossed))?;
        d.set_item("success", flag(|e| e.success))?;
        d.set_item("t_fall_s", num(|e| e.t_fall_s))?;
        d.set_item("t_cross_s", num(|e| e.t_cross_s))?;
        d.set_item("distance_m", num(|e| Some(e.distance_m)))?;
        d.set_item("speed_mps", num(|e| Some(e.speed_mps)))?;
        d.set_item("period_s", num(|e| e.period_s))?;
        d.set_item("stride_m", num(|e| e.stride_m))?;
        d.set_item("duty_factor", num(|e| e.duty_factor))?;
        d.set_item("joule_loss_j", num(|e| Some(e.joule_loss_j)))?;
        d.set_item("cost_of_transport", num(|e| e.cost_of_transport))?;
        d.set_item("time_s", num(|e| Some(e.time_s)))?;
        d.set_item("phase", PyArray1::from_vec(py, self.phases.clone()))?;
        d.set_item("x_start_m", PyArray1::from_vec(py, self.x_starts.clone()))?;
        Ok(d)
    }
}

fn rows<'py>(py: Python<'py>, it: impl Iterator<Item = Vec<f32>>) -> Bound<'py, PyArray2<f32>> {
    let v: Vec<Vec<f32>> = it.collect();
    let n = v.len();
    let flat: Vec<f32> = v.into_iter().flatten().collect();
    Array2::from_shape_vec((n, NDOF), flat)
        .expect("rows of NDOF values")
        .into_pyarray(py)
}

/// Runs a batch for `duration` s (rounded to whole steps, at least one) and returns
/// [`Batch::episodes`] with the final `q`, `qd`, `status` and `terrain`; with
/// `trace=[i, ...]` also `trace`, their trajectories (see [`Batch::step`]).
#[pyfunction]
#[pyo3(signature = (terrain="flat", batch=1, duration=20.0, seed=0, gains=None, model=None, reflexes="all", controller="cpg", fix_base=false, threads=None, simd="auto", trace=None, push=None, friction=None, payload=None))]
#[allow(clippy::too_many_arguments)]
fn simulate<'py>(
    py: Python<'py>,
    terrain: &str,
    batch: usize,
    duration: f64,
    seed: u64,
    gains: Option<&Bound<'py, PyAny>>,
    model: Option<&Bound<'py, PyAny>>,
    reflexes: &str,
    controller: &str,
    fix_base: bool,
    threads: Option<usize>,
    simd: &str,
    trace: Option<Vec<usize>>,
    push: Option<&str>,
    friction: Option<f32>,
    payload: Option<f32>,
) -> PyResult<Bound<'py, PyDict>> {
    if let Some(p) = push
        .map(engine::disturbance::PushSpec::parse)
        .transpose()
        .ok()
        .flatten()
    {
        let model = load_model(model)?.unwrap_or_default();
        let spec = engine::disturbance::DisturbanceSpec {
            push: Some(p),
            ..Default::default()
        };
        spec.check(&model, duration as f32, ["friction", "payload", "push"])
            .map_err(|e| bad(input::field_message(&e)))?;
    }
    let mut b = Batch::new(
        terrain, batch, seed, gains, model, reflexes, controller, fix_base, threads, simd, push,
        friction, payload,
    )?;
    let steps = input::steps_for("duration", duration, b.dt).map_err(bad_input)?;
    let traced = b.step(py, steps, trace)?;
    let d = b.episodes(py)?;
    d.set_item("q", b.q(py))?;
    d.set_item("qd", b.qd(py))?;
    d.set_item("status", b.status(py))?;
    d.set_item("terrain", b.terrain())?;
    d.set_item("steps", steps)?;
    d.set_item("dt_s", b.dt)?;
    if let Some(t) = traced {
        d.set_item("trace", t)?;
    }
    Ok(d)
}

/// The robustness envelope: Table 1's and each of `tables`' (a dict of label to gain table, a
/// dict or a file) success against the severity of each family, and each curve's 90% and 50%
/// edges: the result of `quadcpg experiment envelope --json` (less backend and timing), as a
/// dict.
#[pyfunction]
#[pyo3(signature = (tables=None, model=None, families=None, points=6, starts=64, duration=20.0, seed=0, threads=None, simd="auto", knee_falls=false))]
#[allow(clippy::too_many_arguments)]
fn envelope<'py>(
    py: Python<'py>,
    tables: Option<&Bound<'py, PyDict>>,
    model: Option<&Bound<'py, PyAny>>,
    families: Option<Vec<String>>,
    points: usize,
    starts: usize,
    duration: f32,
    seed: u64,
    threads: Option<usize>,
    simd: &str,
    knee_falls: bool,
) -> PyResult<Bound<'py, PyAny>> {
    use optimizer::envelope::{EnvelopeSpec, Grid, Table};
    let model = load_model(model)?.unwrap_or_default();
    let mut list = vec![Table {
        label: "Table 1".into(),
        gains: Gains::default(),
    }];
    if let Some(t) = tables {
        for (k, v) in t.iter() {
            let label: String = k
                .extract()
                .map_err(|_| bad("tables: labels must be strings"))?;
            if list.iter().any(|t| t.label == label) {
                return Err(bad(format!("tables: the label {label:?} is taken")));
            }
            let (gains, _) = load_gains(Some(&v))?;
            list.push(Table { label, gains });
        }
    }
    let grids = Grid::defaults_for(&families.unwrap_or_default(), points, "families", "points")
        .map_err(bad_input)?;
    let spec = EnvelopeSpec {
        tables: list,
        grids,
        starts,
        duration,
        seed,
        knee_is_fall: knee_falls,
    };
    spec.check(&model)
        .map_err(|e| bad(format!("experiment envelope: {e}")))?;
    let mut backend = cpu_backend(threads, simd)?;
    let out = py
        .detach(|| spec.run(&model, engine::controller::REFLEX_ALL, &mut backend))
        .map_err(|e| match e {
            optimizer::envelope::EnvelopeError::BadInput(m) => bad(m),
            e => PyRuntimeError::new_err(e.to_string()),
        })?;
    json_value(py, &out)
}

/// The reflex ablation of §4: each reflex set of `reflex_sets` on each terrain of `terrains`
/// (the paper's when None), `starts` starts per cell. The result of `quadcpg experiment
/// ablation --json` (less backend and adapter), as a dict.
#[pyfunction]
#[pyo3(signature = (terrains=None, reflex_sets=None, gains=None, model=None, starts=16, duration=20.0, seed=0, threads=None, simd="auto"))]
#[allow(clippy::too_many_arguments)]
fn ablation<'py>(
    py: Python<'py>,
    terrains: Option<Vec<String>>,
    reflex_sets: Option<Vec<String>>,
    gains: Option<&Bound<'py, PyAny>>,
    model: Option<&Bound<'py, PyAny>>,
    starts: usize,
    duration: f32,
    seed: u64,
    threads: Option<usize>,
    simd: &str,
) -> PyResult<Bound<'py, PyAny>> {
    use optimizer::ablation::AblationSpec;
    let (gains, model, steps) = gains_model_steps(gains, model, duration)?;
    let spec = AblationSpec::new(
        &terrains.unwrap_or_default(),
        &reflex_sets.unwrap_or_default(),
        "terrains",
        "reflex_sets",
        input::at_least_one("starts", starts, "").map_err(bad_input)?,
        duration,
        seed,
    )
    .map_err(bad_input)?;
    let mut backend = cpu_backend(threads, simd)?;
    let out = py
        .detach(|| spec.run(&model, &gains, steps, &mut backend))
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    json_value(py, &out)
}

/// The sensitivity of walking to the model values the paper does not state: each of `values` (a
/// comma list; every one when None) scaled alone over ±`span`, and all at once in `lhs` Latin
/// hypercube samples, on `starts` starts of flat ground and the course. The result of `quadcpg
/// experiment sensitivity --json` (less its files), as a dict.
#[pyfunction]
#[pyo3(signature = (gains=None, model=None, values=None, span=0.3, lhs=32, starts=16, duration=20.0, seed=0, threads=None, simd="auto"))]
#[allow(clippy::too_many_arguments)]
fn sensitivity<'py>(
    py: Python<'py>,
    gains: Option<&Bound<'py, PyAny>>,
    model: Option<&Bound<'py, PyAny>>,
    values: Option<&str>,
    span: f32,
    lhs: usize,
    starts: usize,
    duration: f32,
    seed: u64,
    threads: Option<usize>,
    simd: &str,
) -> PyResult<Bound<'py, PyAny>> {
    use optimizer::sensitivity::SensitivitySpec;
    let (gains, model, steps) = gains_model_steps(gains, model, duration)?;
    let spec = SensitivitySpec {
        values: SensitivitySpec::values_from_list("values", values).map_err(bad_input)?,
        span: SensitivitySpec::check_span("span", span).map_err(bad_input)?,
        lhs,
        starts: input::at_least_one("starts", starts, "").map_err(bad_input)?,
        duration,
        seed,
    };
    let mut backend = cpu_backend(threads, simd)?;
    let out = py
        .detach(|| spec.run(&model, &gains, steps, &mut backend))
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    json_value(py, &out)
}

/// A gain table's held-out success rate beside Table 1's: the result of `quadcpg evaluate
/// --json`, as a dict.
#[pyfunction]
#[pyo3(signature = (gains=None, model=None, campaign=None, campaign_toml=None, episodes=2000, seed=0, table1=true, min_success=None, threads=None, simd="auto"))]
#[allow(clippy::too_many_arguments)]
fn evaluate<'py>(
    py: Python<'py>,
    gains: Option<&Bound<'py, PyAny>>,
    model: Option<&Bound<'py, PyAny>>,
    campaign: Option<PathBuf>,
    campaign_toml: Option<String>,
    episodes: usize,
    seed: u64,
    table1: bool,
    min_success: Option<f64>,
    threads: Option<usize>,
    simd: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let (gains, label) = load_gains(gains)?;
    let model = load_model(model)?.unwrap_or_default();
    let campaign = load_campaign(campaign, campaign_toml)?;
    input::at_least_one("episodes", episodes, "").map_err(bad_input)?;
    let mut backend = cpu_backend(threads, simd)?;
    let request = HeldoutRequest {
        gains,
        label,
        model: &model,
        campaign: &campaign,
        episodes,
        seed,
        table1,
        min_success,
    };
    let out = py
        .detach(|| heldout(&mut backend, &request))
        .map_err(from_optimizer)?;
    json_value(py, &out)
}

/// Per-episode outcomes of gain tables on scenarios drawn from a campaign's distribution: the
/// raw material of a user's own optimiser. `gains` is one table (a dict or a file) or a list of
/// them; every table meets the same `episodes` scenarios of `split` (`search`, `validation`,
/// `test` or `heldout`, the streams the campaign and `evaluate` use) drawn from `seed` and
/// `generation`. Returns numpy arrays of shape `(tables, episodes)` (`success`, `crossed`,
/// `fell`, `t_cross_s`, `progress`, `speed_mps`, `cost_of_transport`; NaN where none) and per
/// scenario its `family` and `difficulty`, and `score`, the campaign objective's score per table
/// (lower is better) with `success_rate`.
#[pyfunction]
#[pyo3(signature = (gains=None, model=None, campaign=None, campaign_toml=None, episodes=100, seed=0, split="heldout", generation=0, threads=None, simd="auto"))]
#[allow(clippy::too_many_arguments)]
fn episodes<'py>(
    py: Python<'py>,
    gains: Option<&Bound<'py, PyAny>>,
    model: Option<&Bound<'py, PyAny>>,
    campaign: Option<PathBuf>,
    campaign_toml: Option<String>,
    episodes: usize,
    seed: u64,
    split: &str,
    generation: u64,
    threads: Option<usize>,
    simd: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let tables: Vec<Gains> = match gains {
        Some(list) if list.is_instance_of::<PyList>() => list
            .downcast::<PyList>()?
            .iter()
            .map(|g| load_gains(Some(&g)).map(|(g, _)| g))
            .collect::<PyResult<_>>()?,
        other => vec![load_gains(other)?.0],
    };
    if tables.is_empty() {
        return Err(bad("gains: an empty list; expected at least one table"));
    }
    let model = load_model(model)?.unwrap_or_default();
    let campaign = load_campaign(campaign, campaign_toml)?;
    let split = Split::parse("split", split).map_err(bad_input)?;
    input::at_least_one("episodes", episodes, "").map_err(bad_input)?;
    let scenarios = campaign
        .scenarios
        .distribution()
        .sample(seed, split, generation, episodes);
    let mut backend = cpu_backend(threads, simd)?;
    let (duration, reflexes) = (campaign.scenarios.duration_s, campaign.reflex_bits());
    let outcomes = py
        .detach(|| {
            let mut runner = Runner::new(&mut backend, &model);
            runner.outcomes_with_models(&tables, None, &scenarios, duration, reflexes)
        })
        .map_err(from_optimizer)?;
    let (t, n) = (tables.len(), scenarios.len());
    let grid = |f: &dyn Fn(&Outcome) -> f64| -> PyResult<Bound<'py, PyArray2<f64>>> {
        let v: Vec<f64> = outcomes.iter().flatten().map(f).collect();
        Ok(Array2::from_shape_vec((t, n), v)
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?
            .into_pyarray(py))
    };
    let flags = |f: &dyn Fn(&Outcome) -> bool| -> PyResult<Bound<'py, PyArray2<bool>>> {
        let v: Vec<bool> = outcomes.iter().flatten().map(f).collect();
        Ok(Array2::from_shape_vec((t, n), v)
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?
            .into_pyarray(py))
    };
    let d = PyDict::new(py);
    d.set_item("success", flags(&|o| o.success)?)?;
    d.set_item("crossed", flags(&|o| o.crossed)?)?;
    d.set_item("fell", flags(&|o| o.fell)?)?;
    d.set_item("t_cross_s", grid(&|o| o.t_cross_s.unwrap_or(f64::NAN))?)?;
    d.set_item("progress", grid(&|o| o.progress)?)?;
    d.set_item("speed_mps", grid(&|o| o.speed_mps)?)?;
    d.set_item(
        "cost_of_transport",
        grid(&|o| o.cost_of_transport.unwrap_or(f64::NAN))?,
    )?;
    d.set_item(
        "family",
        scenarios.iter().map(|s| s.kind.name()).collect::<Vec<_>>(),
    )?;
    d.set_item(
        "difficulty",
        PyArray1::from_vec(py, scenarios.iter().map(|s| s.difficulty).collect()),
    )?;
    let objective = campaign.objective();
    let scores: Vec<_> = outcomes.iter().map(|o| objective.score(o)).collect();
    d.set_item(
        "score",
        PyArray1::from_vec(py, scores.iter().map(|s| s.score).collect()),
    )?;
    d.set_item(
        "success_rate",
        PyArray1::from_vec(py, scores.iter().map(|s| s.success_rate).collect()),
    )?;
    d.set_item(
        "scenario_hash",
        optimizer::scenario::scenarios_hash(&scenarios),
    )?;
    Ok(d)
}

/// One batch of a campaign's work: every candidate on every scenario. Item `k` is candidate
/// `k // scenarios` on scenario `k % scenarios`; its outcome depends on the item alone. Picklable
/// (to ship to workers).
#[pyclass(module = "quadcpg._quadcpg", frozen)]
struct WorkBatch {
    work: Work,
}

#[pymethods]
impl WorkBatch {
    fn __len__(&self) -> usize {
        self.work.len()
    }

    /// The stage that asked: cma, refine, random, select or test.
    #[getter]
    fn stage(&self) -> &'static str {
        self.work.stage.name()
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
fn reduce_by_json<'py>(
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
struct Outcomes {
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

/// The engine on this process: runs the items of work batches on the CPU backend (SIMD lanes,
/// `threads` rayon threads, all cores by default).
#[pyclass(module = "quadcpg._quadcpg")]
struct Worker {
    backend: CpuBackend,
}

#[pymethods]
impl Worker {
    #[new]
    #[pyo3(signature = (threads=None, simd="auto"))]
    fn new(threads: Option<usize>, simd: &str) -> PyResult<Self> {
        Ok(Self {
            backend: cpu_backend(threads, simd)?,
        })
    }

    /// The device, as provenance records it.
    #[getter]
    fn adapter(&self) -> String {
        self.backend.adapter()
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
        let backend = &mut self.backend;
        let outcomes = py
            .detach(|| work.run(backend, start..stop))
            .map_err(from_optimizer)?;
        Ok(Outcomes { start, outcomes })
    }
}

/// A campaign in ask/tell form, writing its run directory as `quadcpg optimize` does: the
/// checkpoint and history.csv after every tell, the report and best.* when done.
#[pyclass(module = "quadcpg._quadcpg")]
struct Campaign {
    state: RunState,
    dir: RunDir,
}

/// The state of a fresh or resumed campaign, every input checked, nothing written; `true` when
/// fresh (the directory is still to be created).
fn prepare_campaign(
    out: &std::path::Path,
    campaign: Option<PathBuf>,
    campaign_toml: Option<String>,
    model: Option<&Bound<'_, PyAny>>,
    resume: bool,
    adapter: &str,
) -> PyResult<(RunState, bool)> {
    let given = match (&campaign, &campaign_toml) {
        (None, None) => None,
        _ => Some((
            campaign
                .as_ref()
                .map_or("campaign_toml".to_string(), |p| p.display().to_string()),
            load_campaign(campaign.clone(), campaign_toml.clone())?,
        )),
    };
    let model_toml = load_model(model)?.map(|m| m.to_toml_string());
    Opening::check(
        out,
        given.as_ref().map(|(n, c)| (n.as_str(), c.clone())),
        model_toml,
        resume,
    )
    .and_then(|o| o.start("cpu", adapter))
    .map_err(from_optimizer)
}

#[pymethods]
impl Campaign {
    /// A fresh campaign into the empty or missing directory `out`, or with `resume=True` the
    /// one whose checkpoint is in `out` (a campaign or model given again must be the same).
    /// `adapter` is the device provenance records (this process's CPU by default).
    #[new]
    #[pyo3(signature = (out, campaign=None, campaign_toml=None, model=None, resume=false, adapter=None))]
    fn new(
        out: PathBuf,
        campaign: Option<PathBuf>,
        campaign_toml: Option<String>,
        model: Option<&Bound<'_, PyAny>>,
        resume: bool,
        adapter: Option<String>,
    ) -> PyResult<Self> {
        let adapter = adapter.unwrap_or_else(|| CpuBackend::new().adapter());
        let (state, fresh) =
            prepare_campaign(&out, campaign, campaign_toml, model, resume, &adapter)?;
        let dir = RunDir::new(&out);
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
        prepare_campaign(&out, campaign, campaign_toml, model, resume, "").map(|_| ())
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
        if self.state.solver.stage == Stage::Done {
            if self.state.config.campaign.report.envelope.is_some() {
                // The report's envelope runs here, on this process's CPU (as the command line's
                // does on its backend: the CPU results are the same on any thread count).
                let mut cpu = cpu_backend(None, "auto")?;
                self.dir
                    .envelope(&mut self.state, &mut cpu)
                    .map_err(from_optimizer)?;
            }
            self.dir.finish(&mut self.state).map_err(from_optimizer)?;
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
                own = Worker::new(None, "auto")?;
                &mut own
            }
        };
        let Self { state, dir } = self;
        py.detach(|| {
            let mut runner = Runner::new(&mut w.backend, &state.base_model());
            dir.drive(state, &mut runner, |_, _| true)
        })
        .map_err(from_optimizer)?;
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
        self.state.solver.stage == Stage::Done
    }

    /// Where it stands: cma, refine, random, select, test or done.
    #[getter]
    fn stage(&self) -> &'static str {
        self.state.solver.stage.name()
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
        (self.state.solver.stage == Stage::Done).then(|| best_toml(&self.state))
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

/// The coordinate names, in the order of `q` and `qd`.
const COORDINATES: [&str; NDOF] = COORDINATE_NAMES;

#[pymodule]
fn _quadcpg(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Batch>()?;
    m.add_class::<WorkBatch>()?;
    m.add_class::<Outcomes>()?;
    m.add_class::<Worker>()?;
    m.add_class::<Campaign>()?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(envelope, m)?)?;
    m.add_function(wrap_pyfunction!(sensitivity, m)?)?;
    m.add_function(wrap_pyfunction!(ablation, m)?)?;
    m.add_function(wrap_pyfunction!(episodes, m)?)?;
    m.add("COORDINATES", COORDINATES.to_vec())?;
    m.add("REFLEX_ALL", REFLEX_ALL)?;
    m.add("DEFAULT_CAMPAIGN", DEFAULT_CAMPAIGN)?;
    let presets: std::collections::BTreeMap<&str, &str> = optimizer::presets::PRESETS
        .iter()
        .map(|p| (p.name, p.text))
        .collect();
    m.add("PRESETS", presets)?;
    m.add("VERSION", optimizer::provenance::VERSION)?;
    let (revision, dirty) = optimizer::provenance::build_git_info();
    m.add("GIT_REVISION", revision)?;
    m.add("GIT_DIRTY", dirty)?;
    Ok(())
}
