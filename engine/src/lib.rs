//! quadcpg's engine: the planar Patrush-I quadruped of Kimura, Fukuoka and Konaga (2001) and its
//! neural controller, stepped in batches on the CPU.
//!
//! The step is a fixed sequence of stage functions over a read-only [`ModelConsts`] and one
//! instance's [`Data`]: what it reads ([`InstanceParams`], [`Disturbance`], [`Gains`], its
//! terrain) and what it advances ([`State`], [`NeuralState`], [`Metrics`]), each plain
//! `#[repr(C)]` data; see [`step`](mod@step) for the sequence. The GPU kernels mirror each stage
//! under the same name.
//!
//! Every stage is generic over the step's number type ([`real::Real`]): `f32` steps one instance
//! (the scalar reference path), [`real::Lanes`] steps a chunk of instances side by side in SIMD
//! lanes ([`lanes`], the CPU backend's default), bitwise the same results by construction.
#![warn(missing_docs)]

pub mod actuator;
pub mod backend;
pub mod batch;
pub mod compile;
pub mod contact;
pub mod controller;
pub mod diagnostics;
pub mod disturbance;
pub mod dynamics;
pub mod episode;
pub mod gains;
pub mod inputs;
pub mod kinematics;
pub mod lanes;
pub mod mjcf;
pub mod model;
pub mod model_values;
pub mod param;
pub mod real;
pub mod schedule;
pub mod senses;
pub mod simd_pick;
pub mod starts;
pub mod state;
pub mod step;
pub mod unstated;

pub use backend::{Backend, BackendError, BatchRun, Capabilities, CpuBackend, EpisodeResult};
pub use batch::{Batch, step_batch};
pub use contact::TerrainView;
pub use disturbance::Push;
pub use episode::{Episode, EpisodeSetup, Summary, standing_state, step_episode};
pub use gains::{GAIN_BOUNDS, GainId, Gains};
pub use lanes::{LaneWidth, step_batch_lanes};
pub use model::{Model, ModelConsts, ModelError, NDOF, NLEGS};
pub use model_values::ModelValueId;
pub use state::{ControllerKind, Disturbance, InstanceParams, Metrics, NeuralState, State};
pub use step::{Data, DataOf, StepReport, step};
pub use terrains;
