//! The random-search stage: uniform points of the box, at exactly the episodes the tuned method
//! spent, the baseline the tuned search must beat.

use serde::{Deserialize, Serialize};

use super::records::Record;
use super::solver::{Asked, Context, Flow, Solver, Spent, Start};
use super::work::{RandomPlan, WorkBatch};
use crate::campaign::objective::Outcome;
use crate::error::OptimizerError;
use crate::search::rng::{Purpose, Split, Stream};

/// Random search's state. The checkpoint writes its fields flat, as `random_batches`,
/// `random_evaluations`, `random_episodes`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RandomSearch {
    /// Batches run.
    #[serde(rename = "random_batches")]
    pub batches: u64,
    /// Evaluations.
    #[serde(rename = "random_evaluations")]
    pub evaluations: u64,
    /// Episodes spent.
    #[serde(rename = "random_episodes")]
    pub episodes: u64,
}

impl Solver for RandomSearch {
    type Plan = RandomPlan;

    fn start(_: &Start<'_>) -> Result<Self, OptimizerError> {
        Ok(Self::default())
    }

    fn batch(&self) -> u64 {
        self.batches
    }

    fn spent(&self) -> Spent {
        Spent {
            batches: self.batches,
            evaluations: self.evaluations,
            episodes: self.episodes,
        }
    }

    /// Uniform points, each on `scenarios.per_generation` episodes of the batch's set, until it
    /// has spent exactly as many episodes as the tuned method (the last point on the rest: a
    /// prefix of the set, though the whole set is run).
    fn ask(&mut self, cx: &mut Context<'_>) -> Result<Option<Asked<RandomPlan>>, OptimizerError> {
        let total = cx.search.tuned_episodes;
        if self.episodes >= total {
            return Ok(None);
        }
        let n = cx.space.dim();
        let batch = self.batches;
        let per = cx.campaign.scenarios.per_generation as u64;
        let left = total - self.episodes;
        let size = (cx.campaign.population(n) as u64).min(left.div_ceil(per));
        let points: Vec<Vec<f64>> = (0..size)
            .map(|i| {
                let mut rng = Stream::new(
                    cx.campaign.seed,
                    Split::Search,
                    Purpose::RandomSearch,
                    batch,
                    i,
                );
                (0..n).map(|_| rng.unit()).collect()
            })
            .collect();
        let (gains, model_values) = cx.points(&points);
        let scenarios = cx.search_set(batch, per as usize);
        Ok(Some(Asked {
            gains,
            model_values,
            scenarios,
            plan: RandomPlan { points, left },
        }))
    }

    fn tell(
        &mut self,
        cx: &mut Context<'_>,
        work: &WorkBatch,
        plan: RandomPlan,
        outcomes: &[Vec<Outcome>],
    ) -> Result<Flow, OptimizerError> {
        let RandomPlan { points, mut left } = plan;
        let per = work.scenarios.len() as u64;
        let objective = cx.objective();
        for (i, (u, o)) in points.iter().zip(outcomes).enumerate() {
            let take = per.min(left);
            left -= take;
            let s = objective.score(&o[..take as usize]);
            self.evaluations += 1;
            self.episodes += take;
            cx.archive.records.push(Record {
                method: cx.method(),
                batch: work.batch,
                index: i as u32,
                evaluation: self.evaluations,
                u: u.clone(),
                values: cx.space.values(u),
                score: s,
                step: 0.0,
                role: "sample".into(),
            });
        }
        self.batches += 1;
        Ok(Flow::Continue)
    }
}
