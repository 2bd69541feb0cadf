//! The campaign room: everything that turns a campaign file into tuned gains. [`file`] reads
//! campaign files (re-exported here: `campaign::Campaign`); [`scenario`] draws the scenario
//! distribution per generation, [`curriculum`] its legged_gym-style levels; [`objective`] scores
//! outcomes (Wilson intervals); [`evaluate`] runs candidates × scenarios as one batch on any
//! [`engine::Backend`]; [`run`] is the campaign as a state machine over solvers behind one trait,
//! one batch per step; [`checkpoint`], [`rundir`] and [`runlock`] write its run directory,
//! [`report`] its outputs, [`heldout`] evaluates tables on fresh seeds, [`provenance`] says
//! where a result came from; [`presets`] are the embedded campaigns, the default first, with
//! the campaign-file reference they generate.

pub mod checkpoint;
pub mod curriculum;
pub mod evaluate;
pub mod file;
pub mod heldout;
pub mod objective;
pub mod presets;
pub mod provenance;
pub mod report;
pub mod run;
pub mod rundir;
pub mod runlock;
pub mod scenario;

pub use file::*;
