//! The held-out stage: the tuned choice, random search's (if run) and Table 1 on fresh seeds
//! that no search or selection saw, with Wilson intervals and per-family rates.

use engine::Gains;

use super::records::Tested;
use super::solver::{Asked, Context, Flow, Solver, Start};
use super::work::{TestPlan, WorkBatch};
use crate::campaign::objective::{Outcome, family_scores, wilson95};
use crate::error::OptimizerError;
use crate::search::rng::Split;
use crate::search::space::ModelValues;

/// The held-out test. Its results are the archive's `tested`; it keeps no state of its own.
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
pub struct HeldOut;

impl Solver for HeldOut {
    type Plan = TestPlan;

    fn start(_: &Start<'_>) -> Result<Self, OptimizerError> {
        Ok(Self)
    }

    fn batch(&self) -> u64 {
        0
    }

    fn ask(&mut self, cx: &mut Context<'_>) -> Result<Option<Asked<TestPlan>>, OptimizerError> {
        let n = cx.campaign.report.test_episodes;
        if n == 0 {
            return Ok(None);
        }
        let scenarios = cx.set_of(Split::Test, n);
        let mut labels: Vec<String> = Vec::new();
        let mut gains: Vec<Gains> = Vec::new();
        let mut values: Vec<ModelValues> = Vec::new();
        let archive = &cx.archive;
        for (label, idx) in [
            ("tuned", archive.tuned),
            ("random search", archive.random_best),
        ] {
            if let Some(i) = idx {
                labels.push(label.into());
                gains.push(archive.candidates[i].gains);
                values.push(archive.candidates[i].model_values.clone());
            }
        }
        labels.push("table1".into());
        gains.push(cx.base_gains);
        values.push(ModelValues::default());
        Ok(Some(Asked {
            gains,
            model_values: cx.space.has_model().then_some(values),
            scenarios,
            plan: TestPlan { labels },
        }))
    }

    fn tell(
        &mut self,
        cx: &mut Context<'_>,
        work: &WorkBatch,
        plan: TestPlan,
        outcomes: &[Vec<Outcome>],
    ) -> Result<Flow, OptimizerError> {
        let objective = cx.objective();
        let families = &cx.campaign.scenarios.families;
        cx.archive.tested = plan
            .labels
            .into_iter()
            .zip(outcomes)
            .map(|(label, o)| {
                let score = objective.score(o);
                let per_family = family_scores(&objective, families, &work.scenarios, o)
                    .into_iter()
                    .map(|(name, sc)| (name.to_string(), sc.episodes, sc.success_rate))
                    .collect();
                Tested {
                    label,
                    ci95: wilson95(score.successes, score.episodes),
                    score,
                    families: per_family,
                }
            })
            .collect();
        Ok(Flow::Finished)
    }
}
