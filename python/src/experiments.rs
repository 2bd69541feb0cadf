//! The experiments and scoring as functions returning their `--json` dicts: the envelope, the
//! ablation, the sensitivity, held-out evaluation and per-episode outcomes.

use std::path::PathBuf;

use engine::inputs as input;
use engine::{Backend, Gains};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2};
use optimizer::Evaluator;
use optimizer::heldout::{HeldoutRequest, heldout};
use optimizer::objective::Outcome;
use optimizer::search::rng::Split;
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::convert::{
    bad, bad_input, from_optimizer, gains_model_steps, json_value, load_campaign, load_gains,
    load_model, on_backend,
};

/// The robustness envelope: Table 1's and each of `tables`' (a dict of label to gain table, a
/// dict or a file) success against the severity of each family, and each curve's 90% and 50%
/// edges: the result of `quadcpg experiment envelope --json` (less backend and timing), as a
/// dict. `extend=False` keeps each family's default grid (the CLI's `--fixed-grid`).
#[pyfunction]
#[pyo3(signature = (tables=None, model=None, families=None, points=6, starts=64, duration=20.0, seed=0, threads=None, simd="auto", backend="cpu", knee_falls=true, extend=true))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn envelope<'py>(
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
    backend: &str,
    knee_falls: bool,
    extend: bool,
) -> PyResult<Bound<'py, PyAny>> {
    use optimizer::experiments::envelope::{EnvelopeSpec, Grid, Table};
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
        extend,
    };
    spec.check(&model)
        .map_err(|e| bad(format!("experiment envelope: {e}")))?;
    let out = on_backend(
        py,
        backend,
        threads,
        simd,
        |b| spec.run(&model, engine::controller::REFLEX_ALL, b),
        |e| match e {
            optimizer::experiments::envelope::EnvelopeError::BadInput(m) => bad(m),
            e => PyRuntimeError::new_err(e.to_string()),
        },
    )?;
    json_value(py, &out)
}

/// The reflex ablation of §4: each reflex set of `reflex_sets` on each terrain of `terrains`
/// (the paper's when None), `starts` starts per cell. The result of `quadcpg experiment
/// ablation --json` (less backend and adapter), as a dict.
#[pyfunction]
#[pyo3(signature = (terrains=None, reflex_sets=None, gains=None, model=None, starts=16, duration=20.0, seed=0, threads=None, simd="auto", backend="cpu", knee_falls=true))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn ablation<'py>(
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
    backend: &str,
    knee_falls: bool,
) -> PyResult<Bound<'py, PyAny>> {
    use optimizer::experiments::ablation::AblationSpec;
    let (gains, model, steps) = gains_model_steps(gains, model, duration)?;
    let spec = AblationSpec {
        knee_is_fall: knee_falls,
        ..AblationSpec::new(
            &terrains.unwrap_or_default(),
            &reflex_sets.unwrap_or_default(),
            "terrains",
            "reflex_sets",
            input::at_least_one("starts", starts, "").map_err(bad_input)?,
            duration,
            seed,
        )
        .map_err(bad_input)?
    };
    let run = |b: &mut dyn Backend| spec.run(&model, &gains, steps, b);
    let out = on_backend(py, backend, threads, simd, run, runtime_error)?;
    json_value(py, &out)
}

/// The sensitivity of walking to the model values the paper does not state: each of `values` (a
/// comma list; every one when None) scaled alone over ±`span`, and all at once in `lhs` Latin
/// hypercube samples, on `starts` starts of flat ground and the course. The result of `quadcpg
/// experiment sensitivity --json` (less its files), as a dict.
#[pyfunction]
#[pyo3(signature = (gains=None, model=None, values=None, span=0.3, lhs=32, starts=16, duration=20.0, seed=0, threads=None, simd="auto", backend="cpu", knee_falls=true))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn sensitivity<'py>(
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
    backend: &str,
    knee_falls: bool,
) -> PyResult<Bound<'py, PyAny>> {
    use optimizer::experiments::sensitivity::SensitivitySpec;
    let (gains, model, steps) = gains_model_steps(gains, model, duration)?;
    let spec = SensitivitySpec {
        values: SensitivitySpec::values_from_list("values", values).map_err(bad_input)?,
        span: SensitivitySpec::check_span("span", span).map_err(bad_input)?,
        lhs,
        starts: input::at_least_one("starts", starts, "").map_err(bad_input)?,
        duration,
        seed,
        knee_is_fall: knee_falls,
    };
    let run = |b: &mut dyn Backend| spec.run(&model, &gains, steps, b);
    let out = on_backend(py, backend, threads, simd, run, runtime_error)?;
    json_value(py, &out)
}

/// One of the paper's Section 3 experiments (`name`: "entrainment", "leg-length" or
/// "cpg-period"), with the tonic stretch reflex alone: the result of `quadcpg experiment NAME
/// --json`, as a dict, with `files` as {file name: contents} (the CSV, the SVGs and
/// `summary.md`, which the command writes into `--out`) and `summary`.
#[pyfunction]
#[pyo3(signature = (name, gains=None, model=None, starts=16, duration=20.0, threads=None, simd="auto", backend="cpu"))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn section3<'py>(
    py: Python<'py>,
    name: &str,
    gains: Option<&Bound<'py, PyAny>>,
    model: Option<&Bound<'py, PyAny>>,
    starts: usize,
    duration: f32,
    threads: Option<usize>,
    simd: &str,
    backend: &str,
) -> PyResult<Bound<'py, PyAny>> {
    use optimizer::experiments::section3::{Figure, run};
    let figure = Figure::from_name(name).map_err(|e| bad(format!("name: {e}")))?;
    let (gains, model, _) = gains_model_steps(gains, model, duration)?;
    figure.check_gains("gains", &gains).map_err(bad_input)?;
    let starts = input::at_least_one("starts", starts, "").map_err(bad_input)?;
    let figure_of = |b: &mut dyn Backend| run(figure, b, &model, &gains, starts, duration);
    let out = on_backend(py, backend, threads, simd, figure_of, runtime_error)?;
    let mut v = out.json;
    v["files"] = out
        .files
        .iter()
        .map(|(f, text)| (f.clone(), serde_json::Value::String(text.clone())))
        .collect::<serde_json::Map<_, _>>()
        .into();
    v["summary"] = out.summary.into();
    json_value(py, &v)
}

/// A gain table's held-out success rate beside Table 1's: the result of `quadcpg evaluate
/// --json`, as a dict.
#[pyfunction]
#[pyo3(signature = (gains=None, model=None, campaign=None, campaign_toml=None, episodes=2000, seed=0, table1=true, min_success=None, threads=None, simd="auto", backend="cpu"))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn evaluate<'py>(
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
    backend: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let (gains, label) = load_gains(gains)?;
    let model = load_model(model)?.unwrap_or_default();
    let campaign = load_campaign(campaign, campaign_toml)?;
    input::at_least_one("episodes", episodes, "").map_err(bad_input)?;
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
    let out = on_backend(
        py,
        backend,
        threads,
        simd,
        |b| heldout(b, &request),
        from_optimizer,
    )?;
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
#[pyo3(signature = (gains=None, model=None, campaign=None, campaign_toml=None, episodes=100, seed=0, split="heldout", generation=0, threads=None, simd="auto", backend="cpu"))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn episodes<'py>(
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
    backend: &str,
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
    let (duration, reflexes) = (campaign.scenarios.duration_s, campaign.reflex_bits());
    let run = |b: &mut dyn Backend| {
        Evaluator::new(b, &model)
            .outcomes_with_models(&tables, None, &scenarios, duration, reflexes)
    };
    let outcomes = on_backend(py, backend, threads, simd, run, from_optimizer)?;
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

/// An engine or optimiser failure that is not the caller's input.
fn runtime_error(e: impl std::fmt::Display) -> PyErr {
    PyRuntimeError::new_err(e.to_string())
}
