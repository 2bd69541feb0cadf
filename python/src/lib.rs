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

mod batch;
mod campaign;
mod convert;
mod experiments;

use engine::NDOF;
use engine::controller::REFLEX_ALL;
use engine::model::COORDINATE_NAMES;
use optimizer::campaign::DEFAULT_CAMPAIGN;
use pyo3::prelude::*;

use crate::batch::{Batch, simulate};
use crate::campaign::{Campaign, Outcomes, WorkBatch, Worker};
use crate::experiments::{ablation, envelope, episodes, evaluate, section3, sensitivity};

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
    m.add_function(wrap_pyfunction!(section3, m)?)?;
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
