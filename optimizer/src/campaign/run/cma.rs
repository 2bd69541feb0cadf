//! The CMA-ES stage: IPOP-CMA-ES generations, with the noise treatment (each generation's
//! episodes per candidate adapted to how well its two halves agree on the ranking) and, when the
//! campaign has one, the curriculum's levels drawing its scenario sets.

use engine::Model;
use serde::{Deserialize, Serialize};

use super::records::{GenerationNote, Record};
use super::solver::{Asked, Context, Flow, Solver, Spent, Start};
use super::work::{CmaPlan, WorkBatch};
use crate::campaign::curriculum::Curriculum;
use crate::campaign::file::{Campaign, StartPoint};
use crate::campaign::objective::{Outcome, Score};
use crate::campaign::scenario::Scenario;
use crate::error::OptimizerError;
use crate::search::cmaes::{Bounds, CmaOptions, Ipop};
use crate::search::rng::{Purpose, Split, stream_seed};
use crate::search::space::SearchSpace;

/// CMA-ES with IPOP restarts, its noise treatment and its curriculum. The checkpoint writes its
/// fields flat, as `ipop`, `cma_batches`, …, `curriculum`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CmaSearch {
    /// CMA-ES with IPOP restarts.
    pub ipop: Ipop,
    /// Generations run (over every restart).
    #[serde(rename = "cma_batches")]
    pub batches: u64,
    /// Evaluations.
    #[serde(rename = "cma_evaluations")]
    pub evaluations: u64,
    /// Episodes spent.
    #[serde(rename = "cma_episodes")]
    pub episodes: u64,
    /// Episodes per candidate of the next generation (the noise treatment adapts it).
    #[serde(rename = "cma_per_candidate")]
    pub per_candidate: usize,
    /// Per generation: episodes per candidate and the halves' rank correlation.
    pub generations: Vec<GenerationNote>,
    /// The curriculum's levels (None: the campaign has none, or was written before it existed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub curriculum: Option<Curriculum>,
}

impl CmaSearch {
    /// CMA-ES at the campaign's start point (its base table on `base`, or the box's centre).
    pub fn new(
        campaign: &Campaign,
        space: &SearchSpace,
        base: &Model,
    ) -> Result<Self, OptimizerError> {
        let n = space.dim();
        let x0 = match campaign.search.start {
            StartPoint::Table1 => space.unit_of(&campaign.base_gains(), base),
            StartPoint::Center => vec![0.5; n],
        };
        let options = CmaOptions {
            popsize: campaign.population(n),
            lr_adapt: campaign.noise.learning_rate_adaptation,
            ..CmaOptions::default()
        };
        let seed = stream_seed(campaign.seed, Split::Search as u64, Purpose::Cma, 0, 0);
        let ipop = Ipop::new(
            &x0,
            campaign.search.sigma0,
            Some(Bounds::unit(n)),
            options,
            seed,
            campaign.search.max_restarts,
        )
        .map_err(|e| OptimizerError::Input(format!("search: {e}")))?;
        Ok(Self {
            ipop,
            batches: 0,
            evaluations: 0,
            episodes: 0,
            per_candidate: campaign.scenarios.per_generation,
            generations: Vec::new(),
            curriculum: campaign
                .curriculum
                .enabled
                .then(|| Curriculum::new(&campaign.curriculum, campaign.scenarios.families.len())),
        })
    }

    /// A generation's set: from the curriculum's bands when the campaign has one.
    fn scenario_set(&self, cx: &Context<'_>, batch: u64, n: usize) -> Vec<Scenario> {
        let c = cx.campaign;
        match &self.curriculum {
            Some(cur) => cur.distribution(&c.curriculum, cx.distribution).sample(
                c.seed,
                Split::Search,
                batch,
                n,
            ),
            None => cx.search_set(batch, n),
        }
    }
}

/// The noise treatment: the next generation's episodes per candidate, from this one's and the
/// rank correlation between its halves.
fn adapt_per_candidate(campaign: &Campaign, per: usize, rho: f64) -> usize {
    let nz = &campaign.noise;
    let min = campaign.scenarios.per_generation;
    if !nz.adaptive {
        return min;
    }
    let next = if rho < nz.low {
        (per as f64 * nz.factor).ceil() as usize
    } else if rho > nz.high {
        (per as f64 / nz.factor).floor() as usize
    } else {
        per
    };
    next.clamp(min, nz.max_per_generation.max(min))
}

impl Solver for CmaSearch {
    type Plan = CmaPlan;

    fn start(cx: &Start<'_>) -> Result<Self, OptimizerError> {
        Self::new(cx.campaign, cx.space, cx.model)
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

    fn offers(&self) -> Vec<(String, Vec<f64>)> {
        vec![("cma mean".into(), self.ipop.cma.mean_phenotype())]
    }

    fn check(&self, n: usize) -> Result<(), String> {
        let cma = &self.ipop.cma;
        if cma.n != n || cma.mean.len() != n || cma.cov.len() != n * n {
            return Err(format!(
                "the CMA-ES state has dimension {} but the campaign searches {n} gains",
                cma.n
            ));
        }
        Ok(())
    }

    fn progress(&self) -> String {
        self.generations.last().map_or(String::new(), |g| {
            format!(
                " ({} per candidate, halves' rank correlation {:.2})",
                g.per_candidate, g.rank_correlation
            )
        })
    }

    fn ask(&mut self, cx: &mut Context<'_>) -> Result<Option<Asked<CmaPlan>>, OptimizerError> {
        let lambda = self.ipop.cma.lambda as u64;
        let left = cx.campaign.cma_budget().saturating_sub(self.episodes);
        let min = cx.campaign.scenarios.per_generation as u64;
        // The generation's episodes per candidate: as the noise treatment asks, or what the
        // budget has left (at least `scenarios.per_generation`).
        let per = (self.per_candidate as u64).min(left / lambda.max(1));
        if per < min {
            return Ok(None);
        }
        let points = self.ipop.ask();
        let (gains, model_values) = cx.points(&points);
        let scenarios = self.scenario_set(cx, self.batches, per as usize);
        let sigma = self.ipop.cma.sigma;
        Ok(Some(Asked {
            gains,
            model_values,
            scenarios,
            plan: CmaPlan { points, sigma },
        }))
    }

    fn tell(
        &mut self,
        cx: &mut Context<'_>,
        work: &WorkBatch,
        plan: CmaPlan,
        outcomes: &[Vec<Outcome>],
    ) -> Result<Flow, OptimizerError> {
        let CmaPlan { points: pop, sigma } = plan;
        let batch = work.batch;
        let per = work.scenarios.len();
        self.episodes += (pop.len() * per) as u64;
        let objective = cx.objective();
        let scores: Vec<Score> = outcomes.iter().map(|o| objective.score(o)).collect();
        // The halves interleave, so that each holds every family (sets are family-ordered).
        let half = |o: &[Outcome], k: usize| -> f64 {
            let part: Vec<Outcome> = o.iter().skip(k).step_by(2).copied().collect();
            objective.score(&part).score
        };
        let a: Vec<f64> = outcomes.iter().map(|o| half(o, 0)).collect();
        let b: Vec<f64> = outcomes.iter().map(|o| half(o, 1)).collect();
        let rho = rank_correlation(&a, &b);
        let levels = self
            .curriculum
            .as_ref()
            .map_or_else(Vec::new, |c| c.levels.clone());
        self.generations.push(GenerationNote {
            batch,
            per_candidate: per,
            rank_correlation: rho,
            levels,
        });
        if let Some(cur) = self.curriculum.as_mut() {
            let c = cx.campaign;
            let names: Vec<&str> = c.scenarios.families.iter().map(|f| f.kind.name()).collect();
            for m in cur.tell(&c.curriculum, &names, &work.scenarios, outcomes) {
                cx.event(batch, m);
            }
        }
        self.per_candidate = adapt_per_candidate(cx.campaign, per, rho);
        for (i, (u, s)) in pop.iter().zip(&scores).enumerate() {
            self.evaluations += 1;
            cx.archive.records.push(Record {
                method: cx.method(),
                batch,
                index: i as u32,
                evaluation: self.evaluations,
                u: u.clone(),
                values: cx.space.values(u),
                score: s.clone(),
                step: sigma,
                role: "sample".into(),
            });
        }
        let values: Vec<f64> = scores.iter().map(|s| s.score).collect();
        let restarts = self.ipop.restarts;
        let stopped = self
            .ipop
            .tell(&values)
            .map_err(|e| OptimizerError::Internal(format!("CMA-ES: {e}")))?;
        self.batches += 1;
        if let Some(reason) = stopped {
            let restarted = self.ipop.restarts > restarts;
            let msg = if restarted {
                format!(
                    "CMA-ES run {restarts} stopped ({reason:?}); IPOP restart with population {}",
                    self.ipop.cma.lambda
                )
            } else {
                format!("CMA-ES stopped ({reason:?}); no restart left")
            };
            cx.event(batch, msg);
            if !restarted {
                return Ok(Flow::Finished);
            }
        }
        Ok(Flow::Continue)
    }
}

/// The Spearman rank correlation of two equally long samples (average ranks for ties); 0 when
/// either has no spread.
pub fn rank_correlation(a: &[f64], b: &[f64]) -> f64 {
    fn ranks(v: &[f64]) -> Vec<f64> {
        let mut idx: Vec<usize> = (0..v.len()).collect();
        idx.sort_by(|&i, &j| v[i].total_cmp(&v[j]).then(i.cmp(&j)));
        let mut r = vec![0.0; v.len()];
        let mut k = 0;
        while k < idx.len() {
            let mut e = k;
            while e + 1 < idx.len() && v[idx[e + 1]] == v[idx[k]] {
                e += 1;
            }
            let avg = 0.5 * (k + e) as f64;
            for &i in &idx[k..=e] {
                r[i] = avg;
            }
            k = e + 1;
        }
        r
    }
    let n = a.len().min(b.len());
    if n < 2 {
        return 0.0;
    }
    let (ra, rb) = (ranks(&a[..n]), ranks(&b[..n]));
    let mean = (n as f64 - 1.0) / 2.0;
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for i in 0..n {
        let (x, y) = (ra[i] - mean, rb[i] - mean);
        sab += x * y;
        saa += x * x;
        sbb += y * y;
    }
    if saa <= 0.0 || sbb <= 0.0 {
        0.0
    } else {
        sab / (saa * sbb).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::rank_correlation;

    #[test]
    fn rank_correlation_is_spearmans_rho() {
        // Same order: 1; reversed: -1; ties get average ranks.
        assert_eq!(rank_correlation(&[1.0, 2.0, 3.0], &[10.0, 20.0, 30.0]), 1.0);
        assert_eq!(rank_correlation(&[1.0, 2.0, 3.0], &[3.0, 2.0, 1.0]), -1.0);
        // x = 1..5, y = 2,1,4,3,5: Σd² = 4, ρ = 1 − 6·4/(5·24) = 0.8.
        let r = rank_correlation(&[1.0, 2.0, 3.0, 4.0, 5.0], &[2.0, 1.0, 4.0, 3.0, 5.0]);
        assert!((r - 0.8).abs() < 1e-12, "{r}");
        // No spread in one half: no information, 0.
        assert_eq!(rank_correlation(&[1.0, 1.0, 1.0], &[1.0, 2.0, 3.0]), 0.0);
        // Ties: [1, 1, 2] ranks (0.5, 0.5, 2) against (0, 1, 2): ρ = 0.866.
        let r = rank_correlation(&[1.0, 1.0, 2.0], &[1.0, 2.0, 3.0]);
        assert!((r - 0.75f64.sqrt()).abs() < 1e-12, "{r}");
    }
}
