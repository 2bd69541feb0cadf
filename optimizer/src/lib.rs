//! quadcpg's gain optimiser: a robust search for reflex gains that keep the robot crossing
//! randomised slopes, obstacles and bumps. Its rooms:
//!
//! - [`search`]: the search mathematics: the searched space ([`search::space`]), CMA-ES
//!   ([`search::cmaes`]) with learning-rate adaptation ([`search::lra`]), the clarabel
//!   trust-region refinement ([`search::refine`]), small dense linear algebra and the seeded
//!   streams split by purpose ([`search::rng`]).
//! - [`campaign`]: the campaign, from its file to its run directory: the scenario distribution
//!   and curriculum, the objective, the batch evaluator, the run as a state machine over solvers
//!   behind one trait ([`campaign::run`]), checkpoints, the run directory and its lock, reports,
//!   held-out evaluation, provenance and the embedded presets. Its modules are re-exported at the
//!   crate's root ([`run`], [`report`], ...), the paths the front ends name.
//! - [`experiments`]: what both front ends present: the ablation (§4), the envelope, the basin's
//!   sensitivity and section 3's analyses.
//! - [`plot`]: the SVG primitives and charts, on plain data; [`stats`]: the Wilson interval.
#![warn(missing_docs)]

pub mod campaign;
pub mod error;
pub mod experiments;
pub mod plot;
pub mod search;
pub mod stats;

pub use campaign::{Campaign, DEFAULT_CAMPAIGN};
pub use campaign::{
    checkpoint, curriculum, evaluate, heldout, objective, presets, provenance, report, run, rundir,
    runlock, scenario,
};
pub use error::{FieldError, OptimizerError};
pub use evaluate::Evaluator;
pub use objective::{Objective, Score, wilson95};
pub use run::{RunState, Stage};
pub use scenario::{Distribution, Scenario};
pub use search::cmaes::{Bounds, CmaEs, CmaOptions, Ipop, StopReason};
pub use search::space::SearchSpace;
