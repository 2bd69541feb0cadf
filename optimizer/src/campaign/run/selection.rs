//! The selection stage: the final candidates of each method (for the tuned method the CMA-ES
//! mean, the refined incumbent and its best-scored points; for random search its best-scored
//! points) and Table 1 on one validation set; each method's best there is its choice.

use engine::Gains;

use super::records::{Candidate, Method, Record};
use super::solver::{self, Asked, Context, Flow, Solver, Start};
use super::work::{SelectPlan, WorkBatch};
use crate::campaign::objective::{Outcome, Score};
use crate::error::OptimizerError;
use crate::search::linalg::distance;
use crate::search::rng::Split;
use crate::search::space::ModelValues;

/// The selection. Its results (the candidates with their validation scores and each method's
/// choice) are the archive's; it keeps no state of its own.
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
pub struct Selection;

/// As many candidates for each method, in the order the selection breaks ties by.
fn candidates(cx: &Context<'_>) -> Vec<Candidate> {
    let space = &cx.space;
    let k = cx.campaign.selection.candidates;
    let table = |u: &[f64]| space.gains(&cx.base_gains, u);
    let model_values = |u: &[f64]| space.model_values(u);
    let mut out: Vec<Candidate> = Vec::new();
    let mut tuned: Vec<(String, Vec<f64>)> = cx.search.offers.clone();
    let search = Method::of_stage(super::search_stage(cx.campaign));
    let best_of = |pred: &dyn Fn(&Record) -> bool| {
        let mut v: Vec<&Record> = cx.archive.records.iter().filter(|r| pred(r)).collect();
        v.sort_by(|a, b| {
            a.score
                .score
                .total_cmp(&b.score.score)
                .then(a.evaluation.cmp(&b.evaluation))
        });
        v
    };
    let tuned_best = best_of(&|r: &Record| solver::tuned(r.method));
    for (i, r) in tuned_best.iter().enumerate() {
        if tuned.len() >= k {
            break;
        }
        if tuned.iter().all(|(_, u)| distance(u, &r.u) > 1e-12) {
            tuned.push((format!("{} best #{}", r.method.name(), i + 1), r.u.clone()));
        }
    }
    tuned.truncate(k);
    for (label, u) in tuned {
        out.push(Candidate {
            label,
            method: search,
            gains: table(&u),
            model_values: model_values(&u),
            validation: None,
        });
    }
    if cx.campaign.report.random_search {
        let random_best = best_of(&|r: &Record| r.method == Method::RANDOM);
        for (i, r) in random_best.iter().take(k).enumerate() {
            out.push(Candidate {
                label: format!("random best #{}", i + 1),
                method: Method::RANDOM,
                gains: table(&r.u),
                model_values: model_values(&r.u),
                validation: None,
            });
        }
    }
    out
}

impl Solver for Selection {
    type Plan = SelectPlan;

    fn start(_: &Start<'_>) -> Result<Self, OptimizerError> {
        Ok(Self)
    }

    fn batch(&self) -> u64 {
        0
    }

    fn ask(&mut self, cx: &mut Context<'_>) -> Result<Option<Asked<SelectPlan>>, OptimizerError> {
        let candidates = candidates(cx);
        let scenarios = cx.set_of(Split::Validation, cx.campaign.selection.scenarios);
        let mut gains: Vec<Gains> = candidates.iter().map(|c| c.gains).collect();
        gains.push(cx.base_gains);
        let model_values = cx.space.has_model().then(|| {
            let mut v: Vec<_> = candidates.iter().map(|c| c.model_values.clone()).collect();
            // Table 1 on the base model.
            v.push(ModelValues::default());
            v
        });
        Ok(Some(Asked {
            gains,
            model_values,
            scenarios,
            plan: SelectPlan { candidates },
        }))
    }

    fn tell(
        &mut self,
        cx: &mut Context<'_>,
        _work: &WorkBatch,
        plan: SelectPlan,
        outcomes: &[Vec<Outcome>],
    ) -> Result<Flow, OptimizerError> {
        let mut candidates = plan.candidates;
        let objective = cx.objective();
        let scores: Vec<Score> = outcomes.iter().map(|o| objective.score(o)).collect();
        for (c, s) in candidates.iter_mut().zip(&scores) {
            c.validation = Some(s.clone());
        }
        cx.archive.table1_validation = scores.last().cloned();
        let pick = |tuned: bool| {
            candidates
                .iter()
                .enumerate()
                .filter(|(_, c)| solver::tuned(c.method) == tuned && c.method != Method::TABLE1)
                .min_by(|(i, a), (j, b)| {
                    let score =
                        |c: &Candidate| c.validation.as_ref().map_or(f64::INFINITY, |s| s.score);
                    score(a).total_cmp(&score(b)).then(i.cmp(j))
                })
                .map(|(i, _)| i)
        };
        cx.archive.tuned = pick(true);
        cx.archive.random_best = pick(false);
        cx.archive.candidates = candidates;
        Ok(Flow::Finished)
    }
}
