//! The refinement stage: a trust region around the best point CMA-ES found, each iteration the
//! incumbent, the step a convex quadratic fit proposes ([`crate::search::refine`]) and exploration points
//! on one fresh common scenario set.

use serde::{Deserialize, Serialize};

use super::records::Record;
use super::solver::{self, Asked, Context, Flow, Solver, Spent, Start};
use super::work::{RefinePlan, TrustRegion, WorkBatch};
use crate::campaign::objective::{Outcome, Score};
use crate::error::OptimizerError;
use crate::search::linalg::{distance, norm};
use crate::search::refine::{convexify, fit_quadratic, quadratic_terms, trust_region_step};
use crate::search::rng::{Purpose, Split, Stream};

/// The trust-region refinement's state. The checkpoint writes its fields flat, as `trust`,
/// `refine_batches`, `refine_evaluations`, `refine_episodes`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Refinement {
    /// The trust region, once refinement started.
    pub trust: Option<TrustRegion>,
    /// Iterations run.
    #[serde(rename = "refine_batches")]
    pub batches: u64,
    /// Evaluations.
    #[serde(rename = "refine_evaluations")]
    pub evaluations: u64,
    /// Episodes spent.
    #[serde(rename = "refine_episodes")]
    pub episodes: u64,
}

/// The tuned method's records (CMA-ES and refinement).
fn tuned_records<'r>(cx: &'r Context<'_>) -> impl Iterator<Item = &'r Record> {
    cx.archive
        .records
        .iter()
        .filter(|r| solver::tuned(r.method))
}

impl Refinement {
    /// Starts the trust region at the best-scored point of the search before it (under noise a
    /// lucky one, but every iteration re-evaluates the incumbent beside its challengers on a
    /// fresh common set), or where that search stands (CMA-ES's mean) when nothing was evaluated.
    pub(crate) fn start(&mut self, cx: &Context<'_>) {
        let best = tuned_records(cx)
            .min_by(|a, b| {
                a.score
                    .score
                    .total_cmp(&b.score.score)
                    .then(a.evaluation.cmp(&b.evaluation))
            })
            .map(|r| r.u.clone());
        self.trust = Some(TrustRegion {
            center: best
                .or_else(|| cx.search.centre.clone())
                .unwrap_or_else(|| vec![0.5; cx.space.dim()]),
            radius: cx.campaign.refine.radius,
            iterations: 0,
            accepted: 0,
            failures: 0,
        });
    }

    /// The model step, or why there is none.
    fn model_step(
        cx: &Context<'_>,
        center: &[f64],
        radius: f64,
    ) -> Result<(Vec<f64>, f64), String> {
        let n = center.len();
        let terms = quadratic_terms(n);
        let want = if cx.campaign.refine.neighbours > 0 {
            cx.campaign.refine.neighbours
        } else {
            2 * terms
        };
        let mut near: Vec<(f64, &Record)> = tuned_records(cx)
            .map(|r| (distance(&r.u, center), r))
            .collect();
        near.sort_by(|a, b| {
            a.0.total_cmp(&b.0)
                .then(a.1.evaluation.cmp(&b.1.evaluation))
        });
        near.truncate(want);
        let points: Vec<Vec<f64>> = near.iter().map(|(_, r)| r.u.clone()).collect();
        let values: Vec<f64> = near.iter().map(|(_, r)| r.score.score).collect();
        let scale = near.last().map_or(radius, |(d, _)| d.max(radius));
        let q = fit_quadratic(&points, &values, center, scale).map_err(|e| e.to_string())?;
        let (q, _) = convexify(&q);
        let lo = vec![0.0; n];
        let hi = vec![1.0; n];
        let step = trust_region_step(&q, center, &lo, &hi, radius).map_err(|e| e.to_string())?;
        Ok((step.x, step.predicted_decrease))
    }
}

impl Solver for Refinement {
    type Plan = RefinePlan;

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

    fn enter(&mut self, cx: &Context<'_>) {
        self.start(cx);
    }

    fn offers(&self) -> Vec<(String, Vec<f64>)> {
        self.trust
            .iter()
            .map(|t| ("refined incumbent".into(), t.center.clone()))
            .collect()
    }

    fn check(&self, n: usize) -> Result<(), String> {
        match &self.trust {
            Some(t) if t.center.len() != n => {
                Err("the trust region's dimension differs from the campaign's".into())
            }
            _ => Ok(()),
        }
    }

    fn ask(&mut self, cx: &mut Context<'_>) -> Result<Option<Asked<RefinePlan>>, OptimizerError> {
        let k = cx.campaign.refine.batch;
        let per = cx.campaign.scenarios.per_generation;
        let budget = cx.campaign.search_episodes();
        if cx.search.before.episodes + self.episodes + (k * per) as u64 > budget {
            return Ok(None);
        }
        if self.trust.is_none() {
            self.start(cx);
        }
        let tr = self.trust.clone().expect("started above");
        let n = cx.space.dim();
        let batch = self.batches;
        let step = Self::model_step(cx, &tr.center, tr.radius);
        let mut points = vec![tr.center.clone()];
        let mut roles = vec!["incumbent".to_string()];
        let predicted = match &step {
            Ok((x, pred)) => {
                points.push(x.clone());
                roles.push("model_step".into());
                Some(*pred)
            }
            Err(e) => {
                cx.event(batch, format!("refinement subproblem failed: {e}"));
                None
            }
        };
        let mut rng = Stream::new(cx.campaign.seed, Split::Search, Purpose::Refine, batch, 0);
        while points.len() < k {
            let z: Vec<f64> = (0..n).map(|_| rng.normal()).collect();
            let zn = norm(&z).max(1e-12);
            let p: Vec<f64> = (0..n)
                .map(|i| (tr.center[i] + tr.radius * z[i] / zn).clamp(0.0, 1.0))
                .collect();
            points.push(p);
            roles.push("explore".into());
        }
        let (gains, model_values) = cx.points(&points);
        // Refinement continues the search-set numbering after the search before it.
        let generations = cx.search.before.batches;
        let scenarios = cx.search_set(generations + batch, per);
        Ok(Some(Asked {
            gains,
            model_values,
            scenarios,
            plan: RefinePlan {
                points,
                roles,
                predicted,
                trust: tr,
            },
        }))
    }

    fn tell(
        &mut self,
        cx: &mut Context<'_>,
        work: &WorkBatch,
        plan: RefinePlan,
        outcomes: &[Vec<Outcome>],
    ) -> Result<Flow, OptimizerError> {
        let RefinePlan {
            points,
            roles,
            predicted,
            trust: mut tr,
        } = plan;
        let batch = work.batch;
        let per = work.scenarios.len();
        let objective = cx.objective();
        let scores: Vec<Score> = outcomes.iter().map(|o| objective.score(o)).collect();
        self.episodes += (points.len() * per) as u64;
        for (i, ((u, s), role)) in points.iter().zip(&scores).zip(&roles).enumerate() {
            self.evaluations += 1;
            cx.archive.records.push(Record {
                method: cx.method(),
                batch,
                index: i as u32,
                evaluation: cx.search.before.evaluations + self.evaluations,
                u: u.clone(),
                values: cx.space.values(u),
                score: s.clone(),
                step: tr.radius,
                role: role.clone(),
            });
        }
        let r = &cx.campaign.refine;
        let (min_r, max_r) = (r.min_radius, r.max_radius);
        tr.iterations += 1;
        match predicted {
            Some(pred) => {
                let f0 = scores[0].score;
                let f1 = scores[1].score;
                let actual = f0 - f1;
                let rho = if pred > 1e-12 { actual / pred } else { 0.0 };
                let step_len = distance(&points[1], &tr.center);
                if f1 < f0 {
                    tr.center = points[1].clone();
                    tr.accepted += 1;
                }
                if rho >= 0.75 && step_len >= 0.9 * tr.radius {
                    tr.radius = (2.0 * tr.radius).min(max_r);
                } else if rho < 0.25 {
                    tr.radius = (0.5 * tr.radius).max(min_r);
                }
            }
            None => {
                tr.failures += 1;
                tr.radius = (0.5 * tr.radius).max(min_r);
            }
        }
        self.trust = Some(tr);
        self.batches += 1;
        Ok(Flow::Continue)
    }
}
