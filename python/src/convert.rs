//! Python values and errors to the engine's and back: the one-line `ValueError`s, gains, models
//! and campaigns from dicts or files, the backend.

use std::path::PathBuf;

use engine::inputs::{self as input, BadInput};
use engine::{Backend, CpuBackend, Gains, LaneWidth, Model};
use optimizer::OptimizerError;
use optimizer::campaign::{Campaign as CampaignFile, DEFAULT_CAMPAIGN};
use optimizer::run::gain_table;
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// A gain table as Python sees it: `[(name, value), ...]` in table order.
pub(crate) fn named_table(g: &Gains) -> Vec<(String, f64)> {
    gain_table(g)
        .into_iter()
        .map(|(id, v)| (id.name().to_string(), v))
        .collect()
}

pub(crate) fn bad(m: impl Into<String>) -> PyErr {
    PyValueError::new_err(m.into())
}

pub(crate) fn from_optimizer(e: OptimizerError) -> PyErr {
    match e {
        OptimizerError::Input(m) => PyValueError::new_err(m),
        OptimizerError::Io(m) => PyOSError::new_err(m),
        other => PyRuntimeError::new_err(other.to_string()),
    }
}

/// Bad input as `ValueError`.
pub(crate) fn bad_input(e: BadInput) -> PyErr {
    PyValueError::new_err(e.0)
}

/// A serialisable value as Python's `json.loads` of its JSON (the dict of a command's `--json`).
pub(crate) fn json_value<'py>(
    py: Python<'py>,
    v: &impl serde::Serialize,
) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(v).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    py.import("json")?.call_method1("loads", (text,))
}

/// An experiment's gains, model and the step count of `duration` on that model.
pub(crate) fn gains_model_steps(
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
pub(crate) fn dict_json(obj: &Bound<'_, PyAny>) -> PyResult<String> {
    let json = obj.py().import("json")?;
    json.call_method1("dumps", (obj,))?.extract()
}

/// What a `gains=` or `model=` argument is: absent, a file, or a dict.
pub(crate) enum Source {
    None,
    File(PathBuf),
    Dict(String),
}

pub(crate) fn source(what: &str, obj: Option<&Bound<'_, PyAny>>) -> PyResult<Source> {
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
pub(crate) fn load_gains(obj: Option<&Bound<'_, PyAny>>) -> PyResult<(Gains, String)> {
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
pub(crate) fn load_model(obj: Option<&Bound<'_, PyAny>>) -> PyResult<Option<Model>> {
    match source("model", obj)? {
        Source::None => Ok(None),
        Source::Dict(json) => input::model_from_json("model", &json).map(Some),
        Source::File(p) => input::load_model("model", Some(&p), None).map(Some),
    }
    .map_err(bad_input)
}

/// The campaign of `campaign=` (a TOML file) or `campaign_toml=` (its text); the default one
/// when neither is given.
pub(crate) fn load_campaign(path: Option<PathBuf>, text: Option<String>) -> PyResult<CampaignFile> {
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

pub(crate) fn lane_width(simd: &str) -> PyResult<LaneWidth> {
    input::lane_width("simd", simd).map_err(bad_input)
}

/// `f` on the backend `backend` (`cpu`, `gpu` or `auto`; [`start_backend`]), run without the
/// GIL; its error mapped by `err`.
pub(crate) fn on_backend<T: Send, E: Send>(
    py: Python<'_>,
    backend: &str,
    threads: Option<usize>,
    simd: &str,
    f: impl FnOnce(&mut dyn Backend) -> Result<T, E> + Send,
    err: impl FnOnce(E) -> PyErr,
) -> PyResult<T> {
    let mut b = start_backend(py, backend, threads, simd)?;
    py.detach(|| f(b.as_mut())).map_err(err)
}

/// The backend `backend` names ([`kernels::choice::start`]): `cpu` on `threads` threads and
/// `simd` lanes, `gpu` on the first adapter (no adapter: `ValueError` naming the driver), or
/// `auto` (a hardware GPU, else the CPU, with a `UserWarning` saying why).
pub(crate) fn start_backend(
    py: Python<'_>,
    backend: &str,
    threads: Option<usize>,
    simd: &str,
) -> PyResult<Box<dyn Backend + Send + Sync>> {
    use kernels::choice::{BackendChoice, StartError, start};
    let choice = BackendChoice::parse(backend).map_err(|m| bad(format!("backend: {m}")))?;
    let width = lane_width(simd)?;
    if let Some(n) = threads {
        input::at_least_one("threads", n, "").map_err(bad_input)?;
    }
    let started = start(choice, threads, width).map_err(|e| match e {
        StartError::NoAdapter(_) => bad(e.message(&format!("backend={backend:?}"))),
        StartError::Device(e) => PyRuntimeError::new_err(e.to_string()),
    })?;
    if let Some(n) = started.note {
        let n = n
            .replace("--backend gpu", "backend=\"gpu\"")
            .replace("--backend auto", "backend=\"auto\"");
        PyErr::warn(
            py,
            &py.get_type::<pyo3::exceptions::PyUserWarning>(),
            &std::ffi::CString::new(n).unwrap_or_default(),
            1,
        )?;
    }
    Ok(started.backend)
}

pub(crate) fn cpu_backend(threads: Option<usize>, simd: &str) -> PyResult<CpuBackend> {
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
