//! The `Backend` interface: what the CLI and the optimiser run episodes through, whichever
//! device steps them. The CPU backend here is the reference; the GPU backend (crate `kernels`)
//! implements the same trait.

use crate::batch::Batch;
pub use crate::episode::EpisodeResult;
use crate::episode::{EpisodeSetup, step_episode};
use crate::lanes::{LaneWidth, step_batch_lanes};
use crate::model::ModelConsts;
use crate::state::Metrics;
use rayon::prelude::*;
use terrains::TerrainSet;

/// Why a backend could not run a batch.
#[derive(Debug, thiserror::Error)]
pub enum BackendError {
    /// No device of this kind is available.
    #[error("no {0} device available: {1}")]
    Unavailable(&'static str, String),
    /// The device failed while running.
    #[error("{0}")]
    Device(String),
    /// A setup refers to something that does not exist (a terrain index, say).
    #[error("{0}")]
    BadInput(String),
}

/// What a backend guarantees about its results, so that callers ask instead of telling backends
/// apart by name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Capabilities {
    /// Its results are bitwise those of the CPU reference step ([`crate::step::step`]), whatever
    /// the batch, threads or SIMD width: a step-by-step rerun of an instance on the CPU is the
    /// same run. (The GPU's arithmetic differs in the last bits, and chaotic gaits amplify that.)
    pub bitwise_reference: bool,
}

/// Something that runs whole episodes of a batch.
pub trait Backend {
    /// `cpu` or `gpu`.
    fn name(&self) -> &'static str;
    /// A human description of the device (CPU threads, GPU adapter).
    fn adapter(&self) -> String;
    /// What its results guarantee.
    fn capabilities(&self) -> Capabilities;
    /// Runs every setup for `steps` steps (instances that fall or diverge stop early) and returns
    /// their final states and metrics, in order: the one-batch case of [`Backend::run_batches`].
    fn run(
        &mut self,
        model: &ModelConsts,
        terrains: &TerrainSet,
        setups: &[EpisodeSetup],
        steps: u32,
    ) -> Result<Vec<EpisodeResult>, BackendError> {
        let one = BatchRun {
            model,
            terrains,
            setups,
            metrics: None,
        };
        run_one(self, one, steps)
    }
    /// [`Backend::run`] for episodes already under way: each setup's state and neural state as
    /// they stand, and `metrics` (one per setup) as they stand, stepped `steps` more steps. What a
    /// batch stepped in pieces gives: the same as one run of all the pieces' steps.
    fn run_continuing(
        &mut self,
        model: &ModelConsts,
        terrains: &TerrainSet,
        setups: &[EpisodeSetup],
        metrics: &[Metrics],
        steps: u32,
    ) -> Result<Vec<EpisodeResult>, BackendError> {
        let one = BatchRun {
            model,
            terrains,
            setups,
            metrics: Some(metrics),
        };
        run_one(self, one, steps)
    }
    /// Runs several batches, each on its own model and terrains, for `steps` steps each, and
    /// returns each batch's results, in order; instances never read each other's data, so a
    /// batch's results do not depend on the batches beside it. A campaign that co-designs or
    /// randomises the model makes many small batches, one per model, each too small to fill the
    /// device alone: the CPU backend runs them side by side over its threads, the GPU backend
    /// keeps them resident together.
    fn run_batches(
        &mut self,
        batches: &[BatchRun<'_>],
        steps: u32,
    ) -> Result<Vec<Vec<EpisodeResult>>, BackendError>;
    /// One instance's episode as this backend runs it, observed: its states, neural states and
    /// metrics after every `every` steps (and after the last), up to `steps` steps or until it
    /// is frozen (the last snapshot then holds the frozen state). The last snapshot is what
    /// [`Backend::run`] gives for the same setup.
    fn trace(
        &mut self,
        model: &ModelConsts,
        terrains: &TerrainSet,
        setup: &EpisodeSetup,
        steps: u32,
        every: u32,
    ) -> Result<Vec<EpisodeResult>, BackendError>;
}

/// One batch of [`Backend::run_batches`]: its model, its terrains and its set-ups.
#[derive(Clone, Copy, Debug)]
pub struct BatchRun<'a> {
    /// The model's constants.
    pub model: &'a ModelConsts,
    /// The terrains the set-ups index.
    pub terrains: &'a TerrainSet,
    /// The episodes.
    pub setups: &'a [EpisodeSetup],
    /// Where each episode's metrics stand, one per setup, for a run that continues episodes
    /// already under way (`Batch` stepped a piece at a time); `None`: fresh, counted from each
    /// setup's start ([`EpisodeSetup::fresh_metrics`]).
    pub metrics: Option<&'a [Metrics]>,
}

/// The results of the one batch `one` on `backend` ([`Backend::run_batches`] of one).
fn run_one<B: Backend + ?Sized>(
    backend: &mut B,
    one: BatchRun<'_>,
    steps: u32,
) -> Result<Vec<EpisodeResult>, BackendError> {
    let mut out = backend.run_batches(&[one], steps)?;
    Ok(out.pop().expect("one result list per batch"))
}

/// Checks every batch's set-ups ([`check_setups`]).
pub fn check_batches(batches: &[BatchRun<'_>]) -> Result<(), BackendError> {
    batches.iter().try_for_each(|b| {
        if let Some(m) = b.metrics
            && m.len() != b.setups.len()
        {
            return Err(BackendError::BadInput(format!(
                "{} metrics for {} setups; expected one per setup",
                m.len(),
                b.setups.len()
            )));
        }
        check_setups(b.terrains, b.setups)
    })
}

/// Checks that every setup's terrain index exists.
pub fn check_setups(terrains: &TerrainSet, setups: &[EpisodeSetup]) -> Result<(), BackendError> {
    for (i, s) in setups.iter().enumerate() {
        if s.params.terrain as usize >= terrains.len() {
            return Err(BackendError::BadInput(format!(
                "instance {i}: terrain index {} but the set has {} terrains",
                s.params.terrain,
                terrains.len()
            )));
        }
    }
    Ok(())
}

/// The rayon CPU backend. By default it steps instances side by side in SIMD lanes, 16 per chunk,
/// on the instruction set this machine runs fastest ([`LaneWidth::auto`]); [`CpuBackend::with_lanes`]
/// picks another, [`LaneWidth::Scalar`] the one-instance-at-a-time reference path. Every path
/// gives bitwise the same results.
pub struct CpuBackend {
    pool: Option<rayon::ThreadPool>,
    width: LaneWidth,
}

impl CpuBackend {
    /// On rayon's global pool (all cores, or `RAYON_NUM_THREADS`).
    pub fn new() -> Self {
        Self {
            pool: None,
            width: LaneWidth::auto(),
        }
    }

    /// The same backend on path `width` (one this CPU cannot run, see [`LaneWidth::supported`],
    /// falls back to [`LaneWidth::auto`]).
    pub fn with_lanes(mut self, width: LaneWidth) -> Self {
        self.width = if width.supported() {
            width
        } else {
            LaneWidth::auto()
        };
        self
    }

    /// The lane width it runs.
    pub fn lanes(&self) -> LaneWidth {
        self.width
    }

    /// On a pool of its own with `threads` threads.
    pub fn with_threads(threads: usize) -> Result<Self, BackendError> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| {
                BackendError::Device(format!("cannot start {threads} CPU threads: {e}"))
            })?;
        Ok(Self {
            pool: Some(pool),
            width: LaneWidth::auto(),
        })
    }

    fn threads(&self) -> usize {
        self.pool
            .as_ref()
            .map_or_else(rayon::current_num_threads, |p| p.current_num_threads())
    }
}

impl Default for CpuBackend {
    fn default() -> Self {
        Self::new()
    }
}

impl Backend for CpuBackend {
    fn name(&self) -> &'static str {
        "cpu"
    }

    fn capabilities(&self) -> Capabilities {
        Capabilities {
            bitwise_reference: true,
        }
    }

    fn adapter(&self) -> String {
        format!(
            "CPU, {} threads (rayon), {}",
            self.threads(),
            self.width.describe()
        )
    }

    fn run_batches(
        &mut self,
        batches: &[BatchRun<'_>],
        steps: u32,
    ) -> Result<Vec<Vec<EpisodeResult>>, BackendError> {
        check_batches(batches)?;
        let width = self.width;
        // Each batch is stepped by the lanes as `run` would step it; rayon spreads the batches
        // (and their chunks) over the pool. Instances never read each other's data, so the
        // results are bitwise those of `run`, batch by batch.
        let all = || {
            batches
                .par_iter()
                .map(|b| {
                    let mut batch = Batch::from_setups(b.setups);
                    if let Some(m) = b.metrics {
                        batch.metrics.copy_from_slice(m);
                    }
                    step_batch_lanes(b.model, b.terrains, &mut batch, steps, width);
                    batch.results()
                })
                .collect()
        };
        Ok(match &self.pool {
            Some(pool) => pool.install(all),
            None => all(),
        })
    }

    fn trace(
        &mut self,
        model: &ModelConsts,
        terrains: &TerrainSet,
        setup: &EpisodeSetup,
        steps: u32,
        every: u32,
    ) -> Result<Vec<EpisodeResult>, BackendError> {
        check_setups(terrains, std::slice::from_ref(setup))?;
        let every = every.max(1);
        let mut out = Vec::new();
        let mut taken = 0;
        let last = step_episode(model, terrains, setup, steps, |now, _| {
            taken += 1;
            if taken % every == 0 {
                out.push(*now);
            }
        });
        // The last snapshot: after the last step, or where the episode froze.
        if taken % every != 0 || (taken == 0 && steps > 0) {
            out.push(last);
        }
        Ok(out)
    }
}
