//! quadcpg's gain optimiser: a robust search for reflex gains that keep the robot crossing
//! randomised slopes, obstacles and bumps.
//!
//! - [`space`]: which gains are searched, with bounds inside the gain table's own.
//! - [`scenario`]: the scenario distribution (terrain families with difficulty ranges, layout,
//!   initial CPG phase, start x), drawn per generation with common random numbers from streams
//!   split by purpose ([`rng`]).
//! - [`objective`]: success rate first, ties broken by the CVaR of time to cross or cost of
//!   transport; Wilson intervals.
//! - [`cmaes`]: CMA-ES ask/tell with serialisable state, mirrored bounds, IPOP restarts.
//! - [`lra`]: learning-rate adaptation for CMA-ES under noise (LRA-CMA-ES).
//! - [`curriculum`]: legged_gym-style difficulty levels per family for the search.
//! - [`refine`]: a convex quadratic surrogate minimised in box ∩ trust region by clarabel.
//! - [`run`]: a campaign as a state machine, one batch per step; [`checkpoint`] writes it
//!   atomically; [`report`] renders the outputs; [`campaign`] reads campaign files.
//! - [`presets`]: the embedded campaigns, the frontier default first.
//! - [`evaluate`]: candidates × scenarios as one batch on any [`engine::Backend`].
//! - The experiments both front ends present: [`ablation`] (§4), [`envelope`], [`sensitivity`].
#![warn(missing_docs)]

pub mod ablation;
pub mod campaign;
pub mod checkpoint;
pub mod cmaes;
pub mod curriculum;
pub mod envelope;
pub mod error;
pub mod evaluate;
pub mod heldout;
pub mod linalg;
pub mod lra;
pub mod objective;
pub mod plot;
pub mod presets;
pub mod provenance;
pub mod refine;
pub mod report;
pub mod rng;
pub mod run;
pub mod rundir;
pub mod runlock;
pub mod scenario;
pub mod section3;
pub mod sensitivity;
pub mod space;

pub use campaign::{Campaign, DEFAULT_CAMPAIGN};
pub use cmaes::{Bounds, CmaEs, CmaOptions, Ipop, StopReason};
pub use error::{FieldError, OptimizerError};
pub use evaluate::Evaluator;
pub use objective::{Objective, Score, wilson95};
pub use run::{RunState, Stage};
pub use scenario::{Distribution, Scenario};
pub use space::SearchSpace;
