//! A batch of a campaign's work ([`WorkBatch`]): every candidate a stage asked for on every
//! scenario of its set, with the stage's [`Plan`], what its tell needs beside the outcomes.

use engine::{Gains, Model};
use serde::{Deserialize, Serialize};

use super::Stage;
use super::records::Candidate;
use super::stored::StoredModel;
use crate::campaign::evaluate::Evaluator;
use crate::campaign::objective::Outcome;
use crate::campaign::scenario::Scenario;
use crate::error::OptimizerError;
use crate::search::space::{ModelValues, assign_model_values};

/// What a batch's tell needs besides the outcomes: the points asked, and the stage's own
/// context, as its stage's plan type wrote it. The checkpoint writes `{"<stage>": {...}}`.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// The stage whose plan it is.
    pub stage: Stage,
    /// The plan, as that stage's plan type serialises.
    pub body: serde_json::Value,
}

impl Serialize for Plan {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut m = s.serialize_map(Some(1))?;
        m.serialize_entry(self.stage.name(), &self.body)?;
        m.end()
    }
}

impl<'de> Deserialize<'de> for Plan {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        let m = serde_json::Map::<String, serde_json::Value>::deserialize(d)?;
        let mut it = m.into_iter();
        match (it.next(), it.next()) {
            (Some((name, body)), None) => {
                let stage = Stage::named(&name).ok_or_else(|| {
                    D::Error::custom(format!(
                        "a plan of stage {:?}: expected a stage's name",
                        engine::model::printable(&name)
                    ))
                })?;
                Ok(Self { stage, body })
            }
            _ => Err(D::Error::custom(
                "expected one stage's plan: {\"<stage>\": {...}}",
            )),
        }
    }
}

/// A CMA-ES generation: the population (unit box) and σ.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CmaPlan {
    /// The population.
    pub points: Vec<Vec<f64>>,
    /// σ when asked.
    pub sigma: f64,
}

/// The trust region's state: what a refinement batch is planned from (the refinement keeps it).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrustRegion {
    /// The incumbent (unit box).
    pub center: Vec<f64>,
    /// Trust radius.
    pub radius: f64,
    /// Iterations done.
    pub iterations: u64,
    /// Model steps accepted.
    pub accepted: u64,
    /// Subproblems that failed (reported, not fatal).
    pub failures: u64,
}

/// A refinement iteration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RefinePlan {
    /// Incumbent, model step (if any), exploration points.
    pub points: Vec<Vec<f64>>,
    /// Each point's role.
    pub roles: Vec<String>,
    /// The model step's predicted decrease (None: the subproblem failed).
    pub predicted: Option<f64>,
    /// The trust region when asked.
    pub trust: TrustRegion,
}

/// A random-search batch.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RandomPlan {
    /// The points.
    pub points: Vec<Vec<f64>>,
    /// Episodes random search had left to spend.
    pub left: u64,
}

/// The selection: the candidates, then Table 1.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SelectPlan {
    /// The final candidates.
    pub candidates: Vec<Candidate>,
}

/// The held-out test: tuned, random search's best (if run), Table 1.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TestPlan {
    /// Their labels.
    pub labels: Vec<String>,
}

/// One batch of a campaign's work, as [`super::RunState::ask`] gives it: every candidate on
/// every scenario. Item `k` is candidate `k / scenarios.len()` on scenario `k % scenarios.len()`,
/// and its outcome is a function of the item alone (its gains, its model, its scenario), so the
/// items may run anywhere, in any pieces ([`WorkBatch::run`]). Serialisable, to ship to workers.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WorkBatch {
    /// The stage that asked.
    pub stage: Stage,
    /// Its batch number.
    pub batch: u64,
    /// The candidates' gain tables.
    pub gains: Vec<Gains>,
    /// Each candidate's searched model values (None when the campaign searches no model value).
    pub model_values: Option<Vec<ModelValues>>,
    /// The campaign's base model (written as its `model_toml`).
    #[serde(rename = "model_toml", default = "StoredModel::unstated")]
    pub model: StoredModel,
    /// The scenarios.
    pub scenarios: Vec<Scenario>,
    /// s, episode horizon.
    pub duration_s: f64,
    /// Reflex bits.
    pub reflexes: u32,
    /// A knee on the ground is a fall (`scenarios.knee_is_fall`).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub knee_is_fall: bool,
    /// What the stage's tell needs.
    pub plan: Plan,
}

impl WorkBatch {
    /// Number of items: candidates × scenarios.
    pub fn len(&self) -> usize {
        self.gains.len() * self.scenarios.len()
    }

    /// Whether the batch has no item.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// `(candidate, scenario)` of item `k`.
    pub fn item(&self, k: usize) -> (usize, usize) {
        let s = self.scenarios.len().max(1);
        (k / s, k % s)
    }

    /// The instance flags its episodes carry beside `FLAG_STOP_WHEN_DECIDED`.
    pub fn flags(&self) -> u32 {
        engine::state::knee_fall_flag(self.knee_is_fall)
    }

    /// The base model of the batch.
    pub fn base_model(&self) -> &Model {
        self.model.model()
    }

    /// The outcomes of items `range` (in order) on `backend`.
    pub fn run(
        &self,
        backend: &mut dyn engine::Backend,
        range: std::ops::Range<usize>,
    ) -> Result<Vec<Outcome>, OptimizerError> {
        self.run_counted(backend, range).map(|(o, _)| o)
    }

    /// [`Self::run`], with the steps its episodes took and the seconds spent stepping them.
    pub fn run_counted(
        &self,
        backend: &mut dyn engine::Backend,
        range: std::ops::Range<usize>,
    ) -> Result<(Vec<Outcome>, (u64, f64)), OptimizerError> {
        if range.start > range.end || range.end > self.len() {
            return Err(OptimizerError::Input(format!(
                "items {}..{} of a batch of {}",
                range.start,
                range.end,
                self.len()
            )));
        }
        let base = self.base_model();
        let models: Option<Vec<Model>> = self
            .model_values
            .as_ref()
            .map(|v| v.iter().map(|v| assign_model_values(base, v)).collect());
        let pairs: Vec<(usize, usize)> = range.map(|k| self.item(k)).collect();
        let mut runner = Evaluator::new(backend, base);
        runner.flags = self.flags();
        let outcomes = runner.outcomes_of_pairs(
            &self.gains,
            models.as_deref(),
            &self.scenarios,
            &pairs,
            self.duration_s,
            self.reflexes,
        )?;
        Ok((outcomes, (runner.instance_steps, runner.stepping_s)))
    }
}
