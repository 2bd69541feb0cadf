//! The face every stage of a campaign shows its driver (after argmin's solvers): a type with its
//! own state, asked for its next batch and told that batch's outcomes, over a [`Context`] that
//! holds what the stages share.

use engine::Gains;

use super::Stage;
use super::records::Event;
use super::work::WorkBatch;
use super::{Archive, RunConfig, SolverState};
use crate::campaign::Campaign;
use crate::error::OptimizerError;
use crate::objective::{Objective, Outcome};
use crate::scenario::{Distribution, Scenario};
use crate::search::rng::Split;
use crate::search::space::{ModelValues, SearchSpace};

/// A stage of the campaign: CMA-ES, refinement, random search, the selection, the held-out test.
pub(crate) trait Solver {
    /// What its tell needs beside the outcomes (a variant of [`super::Plan`]).
    type Plan;

    /// Its batch number: the key of its next scenario set (0 for a stage of one batch).
    fn batch(&self) -> u64;

    /// Its next batch, or None when it has nothing left to run (the driver then moves on).
    fn ask(&mut self, cx: &mut Context<'_>) -> Result<Option<Asked<Self::Plan>>, OptimizerError>;

    /// Takes the outcomes of the batch it asked for (one row per candidate, in scenario order).
    fn tell(
        &mut self,
        cx: &mut Context<'_>,
        work: &WorkBatch,
        plan: Self::Plan,
        outcomes: &[Vec<Outcome>],
    ) -> Result<Flow, OptimizerError>;
}

/// What a stage asks for: candidates (gain tables, and model values when the campaign searches
/// any) on a scenario set, with its plan.
pub(crate) struct Asked<P> {
    /// The candidates' gain tables.
    pub gains: Vec<Gains>,
    /// Their model values (None when no model value is searched).
    pub model_values: Option<Vec<ModelValues>>,
    /// The scenarios each candidate runs.
    pub scenarios: Vec<Scenario>,
    /// What the stage's tell needs.
    pub plan: P,
}

/// Whether a stage goes on after a tell.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Flow {
    /// It has more to run (its next ask says whether it has).
    Continue,
    /// It is finished: the driver moves to the next stage.
    Finished,
}

/// What the tuned search (CMA-ES and refinement) has reached and spent, as the stages after it
/// read it: refinement starts from it, random search matches its episodes, the selection takes
/// its candidates from it.
pub(crate) struct SearchSoFar {
    /// CMA-ES's mean (unit box).
    pub cma_mean: Vec<f64>,
    /// CMA-ES generations run.
    pub cma_batches: u64,
    /// CMA-ES evaluations.
    pub cma_evaluations: u64,
    /// Episodes CMA-ES has spent.
    pub cma_episodes: u64,
    /// Episodes CMA-ES and refinement have spent.
    pub tuned_episodes: u64,
    /// The refined incumbent, once refinement started.
    pub trust_center: Option<Vec<f64>>,
}

impl SearchSoFar {
    pub fn of(s: &SolverState) -> Self {
        Self {
            cma_mean: s.cma.ipop.cma.mean_phenotype(),
            cma_batches: s.cma.batches,
            cma_evaluations: s.cma.evaluations,
            cma_episodes: s.cma.episodes,
            tuned_episodes: s.tuned_episodes(),
            trust_center: s.refinement.trust.as_ref().map(|t| t.center.clone()),
        }
    }
}

/// What the stages share: the campaign, its search space (built once per ask or tell), the gain
/// table candidates start from, the archive they record into, and the tuned search's progress.
pub(crate) struct Context<'a> {
    /// The campaign.
    pub campaign: &'a Campaign,
    /// Its search space.
    pub space: &'a SearchSpace,
    /// Its scenario distribution.
    pub distribution: &'a Distribution,
    /// The gain table every candidate starts from.
    pub base_gains: Gains,
    /// What the campaign has recorded.
    pub archive: &'a mut Archive,
    /// The stage asking or told.
    pub stage: Stage,
    /// The tuned search's progress.
    pub search: SearchSoFar,
}

impl<'a> Context<'a> {
    pub fn new(
        config: &'a RunConfig,
        archive: &'a mut Archive,
        stage: Stage,
        search: SearchSoFar,
    ) -> Self {
        Self {
            campaign: &config.campaign,
            space: config.space(),
            distribution: config.distribution(),
            base_gains: config.base_gains(),
            archive,
            stage,
            search,
        }
    }

    /// The campaign's objective.
    pub fn objective(&self) -> Objective {
        self.campaign.objective()
    }

    /// Gain tables and, when model values are searched, each unit-box point's model values.
    pub fn points(&self, us: &[Vec<f64>]) -> (Vec<Gains>, Option<Vec<ModelValues>>) {
        let gains = us
            .iter()
            .map(|u| self.space.gains(&self.base_gains, u))
            .collect();
        let values = self
            .space
            .has_model()
            .then(|| us.iter().map(|u| self.space.model_values(u)).collect());
        (gains, values)
    }

    /// Search-set `batch` of the campaign's distribution, `n` scenarios.
    pub fn search_set(&self, batch: u64, n: usize) -> Vec<Scenario> {
        self.distribution
            .sample(self.campaign.seed, Split::Search, batch, n)
    }

    /// A set of `split` (the validation or the test set), `n` scenarios.
    pub fn set_of(&self, split: Split, n: usize) -> Vec<Scenario> {
        self.distribution.sample(self.campaign.seed, split, 0, n)
    }

    /// Notes an event of this stage.
    pub fn event(&mut self, batch: u64, message: String) {
        self.archive.events.push(Event {
            stage: self.stage,
            batch,
            message,
        });
    }
}
