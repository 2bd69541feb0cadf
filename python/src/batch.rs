//! [`Batch`]: instances stepped in place, and [`simulate`], a batch run for a duration.

use engine::inputs as input;
use engine::starts::instance_starts;
use engine::state::{FLAG_FIX_BASE, STATUS_FROZEN};
use engine::terrains::TerrainSet;
use engine::{Episode, EpisodeSetup, InstanceParams, LaneWidth, ModelConsts, NDOF};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3};
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{bad, bad_input, lane_width, load_gains, load_model};

/// A batch of instances on one model, stepped in place.
///
/// Instance i starts as in `quadcpg simulate --seed SEED`: instance 0 standing at x = 0 with CPG
/// phase 0, the others with a phase and a ±5 cm start offset drawn from the seed, on the terrain
/// SPEC (a single `random:SEED:D` gives instance i `random:(SEED+i):D`).
#[pyclass(module = "quadcpg._quadcpg")]
pub(crate) struct Batch {
    consts: ModelConsts,
    dt: f32,
    set: TerrainSet,
    terrain_names: Vec<String>,
    batch: engine::Batch,
    phases: Vec<f32>,
    x_starts: Vec<f32>,
    pool: rayon::ThreadPool,
    width: LaneWidth,
    /// The device that steps the batch when it is not this process's CPU lanes (`backend=`
    /// "gpu", or "auto" finding one): each `step` runs there, from where the batch stands.
    device: Option<Box<dyn engine::Backend + Send + Sync>>,
}

#[pymethods]
impl Batch {
    #[new]
    #[pyo3(signature = (terrain="flat", batch=1, seed=0, gains=None, model=None, reflexes="all", controller="cpg", fix_base=false, threads=None, simd="auto", push=None, friction=None, payload=None, knee_falls=true, backend="cpu"))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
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
        knee_falls: bool,
        backend: &str,
    ) -> PyResult<Self> {
        input::at_least_one("batch", batch, "instance").map_err(bad_input)?;
        let model = load_model(model)?.unwrap_or_default();
        let (gains, _) = load_gains(gains)?;
        let reflexes = input::reflexes("reflexes", reflexes).map_err(bad_input)?;
        let kind = input::controller("controller", controller).map_err(bad_input)?;
        let terrains = input::terrains("terrain", terrain, batch, &model).map_err(bad_input)?;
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
            flags: if fix_base { FLAG_FIX_BASE } else { 0 }
                | engine::state::knee_fall_flag(knee_falls),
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
        // The CPU lanes here are the reference; another device only where one was asked for
        // and found.
        let device = match backend {
            "cpu" => None,
            _ => Some(crate::convert::start_backend(py, backend, threads, simd)?)
                .filter(|d| d.name() != "cpu"),
        };
        Ok(Self {
            device,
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

    /// Which backend steps the batch: `cpu` (this process's lanes) or `gpu`.
    #[getter]
    fn backend(&self) -> &'static str {
        self.device.as_ref().map_or("cpu", |d| d.name())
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
        self.check_record("record", record.as_deref())?;
        if let Some(mut device) = self.device.take() {
            let out = self.run_on(py, device.as_mut(), steps, record);
            self.device = Some(device);
            return out;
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

impl Batch {
    /// The batch's size, once every index in `record` (given as `what`) is one of its instances.
    fn check_record(&self, what: &str, record: Option<&[usize]>) -> PyResult<usize> {
        let n = self.batch.len();
        match record.and_then(|r| r.iter().find(|&&i| i >= n)) {
            Some(i) => Err(bad(format!(
                "{what}: instance {i} but the batch has {n} instances (0..{})",
                n - 1
            ))),
            None => Ok(n),
        }
    }

    /// Steps the batch `steps` steps on `device`, from where it stands (its `run_continuing`, and
    /// its `trace` for each instance in `record`, as `quadcpg simulate --backend` does), leaving
    /// the states and metrics in place of the CPU's: what [`Batch::step`] gives, from the device
    /// that ran it.
    fn run_on<'py>(
        &mut self,
        py: Python<'py>,
        device: &mut (dyn engine::Backend + Send + Sync),
        steps: u32,
        record: Option<Vec<usize>>,
    ) -> PyResult<Option<Bound<'py, PyArray3<f32>>>> {
        let n = self.check_record("record", record.as_deref())?;
        let b = &self.batch;
        let setups: Vec<EpisodeSetup> = (0..n)
            .map(|i| EpisodeSetup {
                params: b.params[i],
                disturbance: b.disturbances[i],
                gains: b.gains[i],
                state: b.states[i],
                neural: b.neural[i],
            })
            .collect();
        let (consts, set, metrics) = (&self.consts, &self.set, &self.batch.metrics);
        let record = record.unwrap_or_default();
        let (results, traces) = py
            .detach(|| -> Result<_, engine::BackendError> {
                let results = device.run_continuing(consts, set, &setups, metrics, steps)?;
                let traces = record
                    .iter()
                    .map(|&i| device.trace(consts, set, &setups[i], steps, 1))
                    .collect::<Result<Vec<_>, _>>()?;
                Ok((results, traces))
            })
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        for (i, r) in results.into_iter().enumerate() {
            self.batch.states[i] = r.state;
            self.batch.neural[i] = r.neural;
            self.batch.metrics[i] = r.metrics;
        }
        if record.is_empty() {
            return Ok(None);
        }
        // Row 0 is the start; a run that froze early holds its last state, as the CPU's does.
        let cols = 1 + 2 * NDOF;
        let rows = steps as usize + 1;
        let mut out = vec![0f32; rows * record.len() * cols];
        for (k, (&i, snaps)) in record.iter().zip(&traces).enumerate() {
            for row in 0..rows {
                let s = match row {
                    0 => &setups[i].state,
                    r => &snaps[(r - 1).min(snaps.len() - 1)].state,
                };
                let at = (row * record.len() + k) * cols;
                out[at] = s.time;
                out[at + 1..at + 1 + NDOF].copy_from_slice(&s.q);
                out[at + 1 + NDOF..at + cols].copy_from_slice(&s.qd);
            }
        }
        let a = numpy::ndarray::Array3::from_shape_vec((rows, record.len(), cols), out)
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        Ok(Some(a.into_pyarray(py)))
    }
}

pub(crate) fn rows<'py>(
    py: Python<'py>,
    it: impl Iterator<Item = Vec<f32>>,
) -> Bound<'py, PyArray2<f32>> {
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
#[pyo3(signature = (terrain="flat", batch=1, duration=20.0, seed=0, gains=None, model=None, reflexes="all", controller="cpg", fix_base=false, threads=None, simd="auto", trace=None, push=None, friction=None, payload=None, knee_falls=true, backend="cpu"))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn simulate<'py>(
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
    knee_falls: bool,
    backend: &str,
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
        py, terrain, batch, seed, gains, model, reflexes, controller, fix_base, threads, simd,
        push, friction, payload, knee_falls, backend,
    )?;
    let steps = input::steps_for("duration", duration, b.dt).map_err(bad_input)?;
    b.check_record("trace", trace.as_deref())?;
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
