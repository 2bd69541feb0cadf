//! Batches of instances stepped in parallel with rayon.
//!
//! Each instance is stepped through all of its steps by one worker (its state stays in cache),
//! and instances never read each other's data, so a batch's result is bitwise the same whatever
//! the number of threads.

use crate::contact::TerrainView;
use crate::episode::{EpisodeResult, EpisodeSetup};
use crate::gains::Gains;
use crate::model::ModelConsts;
use crate::state::{Disturbance, InstanceParams, Metrics, NeuralState, STATUS_FROZEN, State};
use crate::step::{Data, StepReport, step_lanes};
use rayon::prelude::*;
use terrains::TerrainSet;

/// A batch: structure-of-arrays over instances.
#[derive(Clone, Debug, Default)]
pub struct Batch {
    /// Per-instance parameters.
    pub params: Vec<InstanceParams>,
    /// Per-instance disturbances.
    pub disturbances: Vec<Disturbance>,
    /// Per-instance gains.
    pub gains: Vec<Gains>,
    /// Mechanical states.
    pub states: Vec<State>,
    /// Neural states.
    pub neural: Vec<NeuralState>,
    /// Episode metrics.
    pub metrics: Vec<Metrics>,
}

impl Batch {
    /// A batch from episode setups, metrics fresh.
    pub fn from_setups(setups: &[EpisodeSetup]) -> Self {
        Self {
            params: setups.iter().map(|s| s.params).collect(),
            disturbances: setups.iter().map(|s| s.disturbance).collect(),
            gains: setups.iter().map(|s| s.gains).collect(),
            states: setups.iter().map(|s| s.state).collect(),
            neural: setups.iter().map(|s| s.neural).collect(),
            metrics: setups.iter().map(EpisodeSetup::fresh_metrics).collect(),
        }
    }

    /// Each instance's state, neural state and metrics, in order.
    pub fn results(&self) -> Vec<EpisodeResult> {
        (0..self.len())
            .map(|i| EpisodeResult {
                state: self.states[i],
                neural: self.neural[i],
                metrics: self.metrics[i],
            })
            .collect()
    }

    /// Number of instances.
    pub fn len(&self) -> usize {
        self.states.len()
    }

    /// True when the batch has no instance.
    pub fn is_empty(&self) -> bool {
        self.states.is_empty()
    }
}

/// Steps every instance of `batch` by `steps` steps (frozen instances stay as they are), in
/// parallel on the current rayon pool.
pub fn step_batch(c: &ModelConsts, terrains: &TerrainSet, batch: &mut Batch, steps: u32) {
    let Batch {
        params,
        disturbances,
        gains,
        states,
        neural,
        metrics,
    } = batch;
    states
        .par_iter_mut()
        .zip(neural.par_iter_mut())
        .zip(metrics.par_iter_mut())
        .zip(params.par_iter())
        .zip(disturbances.par_iter())
        .zip(gains.par_iter())
        .with_min_len(4)
        .for_each(
            |(((((state, neural), metrics), params), disturbance), gains)| {
                step_one(
                    c,
                    terrains,
                    params,
                    disturbance,
                    gains,
                    state,
                    neural,
                    metrics,
                    steps,
                );
            },
        );
}

/// Steps one instance by up to `steps` steps on the scalar path, stopping once it is frozen:
/// what [`step_batch`] does for each instance.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn step_one(
    c: &ModelConsts,
    terrains: &TerrainSet,
    params: &InstanceParams,
    disturbance: &Disturbance,
    gains: &Gains,
    state: &mut State,
    neural: &mut NeuralState,
    metrics: &mut Metrics,
    steps: u32,
) {
    // The gain table and terrain in the step's form once per instance, not per step.
    let view = TerrainView::of(terrains, params.terrain as usize);
    let mut d = Data::new(&view, params, disturbance, gains, *state, *neural, *metrics);
    let mut report = StepReport::default();
    for _ in 0..steps {
        if d.state.status & STATUS_FROZEN != 0 {
            break;
        }
        step_lanes::<f32, false>(c, &mut d, None, &mut report);
    }
    (*state, *neural, *metrics) = (d.state, d.neural, d.metrics);
}
