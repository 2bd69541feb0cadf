//! A gain table's success rate on held-out scenarios (a split whose random streams no search
//! uses), with its Wilson 95% interval, beside Table 1's on the same scenarios, overall and per
//! terrain family: what `quadcpg evaluate` prints and the Python package's `evaluate` returns.

use engine::{Backend, Gains, Model};
use serde::Serialize;

use crate::campaign::evaluate::Evaluator;
use crate::campaign::file::Campaign;
use crate::campaign::objective::{Score, family_scores, wilson95};
use crate::campaign::scenario::scenarios_hash;
use crate::error::OptimizerError;
use crate::search::rng::Split;

/// One gain table's held-out result.
#[derive(Serialize)]
pub struct Side {
    /// Success rate.
    pub success_rate: f64,
    /// Its Wilson 95% interval.
    pub ci95: [f64; 2],
    /// Successful episodes.
    pub successes: u64,
    /// m/s, mean over episodes.
    pub mean_speed_mps: f64,
    /// Fraction of episodes that fell.
    pub fell_rate: f64,
    /// s, CVaR of the time to cross (failures penalised).
    pub cvar_time_s: f64,
    /// CVaR of the cost of transport (failures penalised).
    pub cvar_cot: f64,
}

impl Side {
    /// The side of a score.
    pub fn of(s: &Score) -> Self {
        Self {
            success_rate: s.success_rate,
            ci95: wilson95(s.successes, s.episodes),
            successes: s.successes,
            mean_speed_mps: s.mean_speed_mps,
            fell_rate: s.fell_rate,
            cvar_time_s: s.cvar_time_s,
            cvar_cot: s.cvar_cot,
        }
    }
}

/// One terrain family's held-out result.
#[derive(Serialize)]
pub struct FamilyRow {
    /// The family's kind.
    pub family: &'static str,
    /// Its episodes.
    pub episodes: u64,
    /// The table's success rate on them.
    pub success_rate: f64,
    /// Table 1's (when scored).
    pub table1_success_rate: Option<f64>,
}

/// The held-out result: `quadcpg evaluate --json`.
#[derive(Serialize)]
pub struct Evaluation {
    /// The table's name (its file).
    pub gains: String,
    /// Episodes per table.
    pub episodes: u64,
    /// The tuned table's result, at the top level (`success_rate`, `ci95`, ...).
    #[serde(flatten)]
    pub tuned: Side,
    /// Seed of the held-out split.
    pub seed: u64,
    /// Table 1's result on the same scenarios.
    pub table1: Option<Side>,
    /// The tuned table's interval lies entirely above Table 1's.
    pub beats_table1: bool,
    /// Per terrain family of the distribution, in its order.
    pub families: Vec<FamilyRow>,
    /// The rate asked for.
    pub min_success: Option<f64>,
    /// Whether the rate reached it (true when none was asked).
    pub passed: bool,
    /// The campaign whose distribution was drawn.
    pub campaign: String,
    /// s, horizon.
    pub duration_s: f64,
    /// Hash of the scenario set.
    pub scenario_hash: String,
    /// Backend name.
    pub backend: &'static str,
    /// Its device.
    pub adapter: String,
}

/// What [`heldout`] is asked for.
#[derive(Clone, Debug)]
pub struct HeldoutRequest<'a> {
    /// The table to score.
    pub gains: Gains,
    /// How the table is named in the output (its file).
    pub label: String,
    /// The model.
    pub model: &'a Model,
    /// Whose scenario distribution, horizon, reflexes and objective.
    pub campaign: &'a Campaign,
    /// Episodes.
    pub episodes: usize,
    /// Seed of the held-out split.
    pub seed: u64,
    /// Score Table 1 beside it.
    pub table1: bool,
    /// The rate it must reach (`passed`).
    pub min_success: Option<f64>,
}

/// Scores a gain table (and Table 1) on `episodes` held-out scenarios of the campaign's
/// distribution drawn from `seed`.
pub fn heldout(
    backend: &mut dyn Backend,
    r: &HeldoutRequest,
) -> Result<Evaluation, OptimizerError> {
    let campaign = r.campaign;
    let scenarios = campaign
        .scenarios
        .distribution()
        .sample(r.seed, Split::Heldout, 0, r.episodes);
    let (name, adapter) = (backend.name(), backend.adapter());
    let mut runner = Evaluator::new(backend, r.model);
    runner.flags = campaign.scenarios.flags();
    let tables: Vec<Gains> = if r.table1 {
        vec![r.gains, Gains::default()]
    } else {
        vec![r.gains]
    };
    let outcomes = runner.outcomes_with_models(
        &tables,
        None,
        &scenarios,
        campaign.scenarios.duration_s,
        campaign.reflex_bits(),
    )?;
    let objective = campaign.objective();
    let tuned = objective.score(&outcomes[0]);
    let table1 = outcomes.get(1).map(|o| objective.score(o));
    let t = Side::of(&tuned);
    let b = table1.as_ref().map(Side::of);
    let passed = r.min_success.is_none_or(|m| tuned.success_rate >= m);
    let fam = &campaign.scenarios.families;
    let t1_families = outcomes
        .get(1)
        .map(|o| family_scores(&objective, fam, &scenarios, o));
    let families = family_scores(&objective, fam, &scenarios, &outcomes[0])
        .into_iter()
        .enumerate()
        .map(|(k, (family, s))| FamilyRow {
            family,
            episodes: s.episodes,
            success_rate: s.success_rate,
            table1_success_rate: t1_families.as_ref().map(|v| v[k].1.success_rate),
        })
        .collect();
    Ok(Evaluation {
        gains: r.label.clone(),
        episodes: tuned.episodes,
        seed: r.seed,
        beats_table1: b.as_ref().is_some_and(|b| t.ci95[0] > b.ci95[1]),
        tuned: t,
        table1: b,
        families,
        min_success: r.min_success,
        passed,
        campaign: campaign.name.clone(),
        duration_s: campaign.scenarios.duration_s,
        scenario_hash: scenarios_hash(&scenarios),
        backend: name,
        adapter,
    })
}
