//! quadcpg's gain optimiser: a robust search for reflex gains that keep the robot crossing
//! randomised slopes, obstacles and bumps. Its rooms:
//!
//! - [`search`]: the search mathematics: the searched space ([`search::space`]), CMA-ES
//!   ([`search::cmaes`]) with learning-rate adaptation ([`search::lra`]), the clarabel
//!   trust-region refinement ([`search::refine`]), small dense linear algebra and the seeded
//!   streams split by purpose ([`search::rng`]).
//! - The campaign: [`campaign`] reads campaign files; [`scenario`] draws the scenario
//!   distribution per generation, [`curriculum`] its legged_gym-style levels; [`objective`]
//!   scores outcomes (Wilson intervals); [`evaluate`] runs candidates × scenarios as one batch on
//!   any [`engine::Backend`]; [`run`] is the campaign as a state machine, one batch per step;
//!   [`checkpoint`], [`rundir`] and [`runlock`] write its run directory, [`report`] its outputs;
//!   [`presets`] are the embedded campaigns, the default first.
//! - [`experiments`]: what both front ends present: the ablation (§4), the envelope, the basin's
//!   sensitivity and section 3's analyses.
//! - [`plot`]: the SVG primitives and charts, on plain data.
#![warn(missing_docs)]

pub mod campaign;
pub mod checkpoint;
pub mod curriculum;
pub mod error;
pub mod evaluate;
pub mod experiments;
pub mod heldout;
pub mod objective;
pub mod plot;
pub mod presets;
pub mod provenance;
pub mod report;
pub mod run;
pub mod rundir;
pub mod runlock;
pub mod scenario;
pub mod search;

pub use campaign::{Campaign, DEFAULT_CAMPAIGN};
pub use error::{FieldError, OptimizerError};
pub use evaluate::Evaluator;
pub use objective::{Objective, Score, wilson95};
pub use run::{RunState, Stage};
pub use scenario::{Distribution, Scenario};
pub use search::cmaes::{Bounds, CmaEs, CmaOptions, Ipop, StopReason};
pub use search::space::SearchSpace;
