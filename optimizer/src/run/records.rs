//! What a campaign records and where it stands: its stage, who proposed a point, every evaluated point, the final candidates,
//! the held-out results and the campaign's notes.

use engine::Gains;
use serde::{Deserialize, Serialize};

use super::solver::{self, FINAL_STAGES};
use super::stored::gains_as_table;
use crate::objective::Score;
use crate::search::space::ModelValues;

/// Where a campaign stands: a registered solver's stage (`cma`, `refine`, `random`, ...), or
/// one of the stages every campaign ends with (`select`, `test`) or `done`. Written by its name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Stage(&'static str);

impl Stage {
    /// CMA-ES generations.
    pub const CMA: Self = Self("cma");
    /// Trust-region refinement iterations.
    pub const REFINE: Self = Self("refine");
    /// Random-search batches.
    pub const RANDOM: Self = Self("random");
    /// Final choice on the validation set.
    pub const SELECT: Self = Self("select");
    /// Held-out test.
    pub const TEST: Self = Self("test");
    /// Finished.
    pub const DONE: Self = Self("done");

    /// The stage named `name`: a registered solver's, or a final stage.
    pub fn named(name: &str) -> Option<Self> {
        if let Some(f) = FINAL_STAGES.iter().find(|f| **f == name) {
            return Some(Self(f));
        }
        solver::kind(name).map(|k| Self(k.name))
    }

    /// The name as history.csv writes it.
    pub fn name(self) -> &'static str {
        self.0
    }

    /// Its registry entry, for a solver's stage (None for `select`, `test`, `done`).
    pub fn kind(self) -> Option<solver::SolverKind> {
        solver::kind(self.0)
    }
}

impl Serialize for Stage {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.0)
    }
}

impl<'de> Deserialize<'de> for Stage {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let name = String::deserialize(d)?;
        Self::named(&name).ok_or_else(|| {
            serde::de::Error::custom(format!(
                "unknown stage {:?}; expected a solver ({}) or one of {}",
                engine::model::printable(&name),
                solver::names(),
                FINAL_STAGES.join(", ")
            ))
        })
    }
}

/// Who proposed a point: a registered solver (by its stage's name), or the paper's Table 1.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Method(&'static str);

impl Method {
    /// CMA-ES.
    pub const CMA: Self = Self("cma");
    /// The trust-region refinement.
    pub const REFINE: Self = Self("refine");
    /// Random search.
    pub const RANDOM: Self = Self("random");
    /// The paper's Table 1.
    pub const TABLE1: Self = Self("table1");

    /// The method of a solver's stage.
    pub fn of_stage(stage: Stage) -> Self {
        Self(stage.name())
    }

    /// The name as reports write it.
    pub fn name(self) -> &'static str {
        self.0
    }

    /// Whether its points are the tuned method's (a solver of the search or its follower).
    pub fn is_tuned(self) -> bool {
        solver::kind(self.0).is_some_and(|k| k.tuned())
    }
}

impl Serialize for Method {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.0)
    }
}

impl<'de> Deserialize<'de> for Method {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let name = String::deserialize(d)?;
        if name == Self::TABLE1.0 {
            return Ok(Self::TABLE1);
        }
        solver::kind(&name).map(|k| Self(k.name)).ok_or_else(|| {
            serde::de::Error::custom(format!(
                "unknown method {:?}; expected a solver ({}) or table1",
                engine::model::printable(&name),
                solver::names()
            ))
        })
    }
}

/// One evaluated point of the search.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Record {
    /// Who proposed it.
    pub method: Method,
    /// Its method's batch number (the key of its scenario set).
    pub batch: u64,
    /// Position in the batch.
    pub index: u32,
    /// The method's evaluation count after this one.
    pub evaluation: u64,
    /// Unit-box coordinates.
    pub u: Vec<f64>,
    /// The searched gains' values.
    pub values: Vec<f64>,
    /// Its score on the batch's scenario set.
    pub score: Score,
    /// CMA-ES σ (for CMA records) or the trust radius (for refinement records).
    pub step: f64,
    /// What the point was: `sample`, `incumbent`, `model_step`, `explore`.
    pub role: String,
}

/// A candidate of the final selection.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Candidate {
    /// What it is (`cma mean`, `refined incumbent`, `cma best #2`, …).
    pub label: String,
    /// Its method.
    pub method: Method,
    /// The full gain table (in the checkpoint as `[[name, value], ...]`).
    #[serde(with = "gains_as_table")]
    pub gains: Gains,
    /// The searched model values (empty when only gains are searched), in the checkpoint as
    /// `[["model.<path>", value], ...]`.
    #[serde(default)]
    pub model_values: ModelValues,
    /// Its validation score (after the selection stage).
    pub validation: Option<Score>,
}

/// A held-out result with its Wilson interval.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Tested {
    /// Which candidate.
    pub label: String,
    /// The score on the test set.
    pub score: Score,
    /// Wilson 95% interval of the success rate.
    pub ci95: [f64; 2],
    /// Success rate per terrain family of the distribution, in its order: `(family, episodes,
    /// success rate)`.
    #[serde(default)]
    pub families: Vec<(String, u64, f64)>,
}

/// A budget-or-failure note of the campaign (a restart, a failed refinement subproblem, …).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Event {
    /// Stage.
    pub stage: Stage,
    /// Batch.
    pub batch: u64,
    /// What happened.
    pub message: String,
}

/// What the noise treatment saw in one CMA-ES generation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GenerationNote {
    /// CMA-ES batch.
    pub batch: u64,
    /// Episodes each candidate was scored on.
    pub per_candidate: usize,
    /// Spearman rank correlation between the candidates' scores on the two interleaved halves of
    /// the generation's scenario set (0 when either half ranks every candidate equal).
    pub rank_correlation: f64,
    /// The curriculum's level of each family that the generation drew from (empty without one).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub levels: Vec<u32>,
}

/// What a campaign has found and recorded.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Archive {
    /// Every search evaluation, in order.
    pub records: Vec<Record>,
    /// The final candidates (tuned first, then random search's) and Table 1's validation score.
    pub candidates: Vec<Candidate>,
    /// Table 1 on the validation set.
    pub table1_validation: Option<Score>,
    /// Index into `candidates` of the tuned choice.
    pub tuned: Option<usize>,
    /// Index into `candidates` of random search's choice.
    pub random_best: Option<usize>,
    /// Held-out results: tuned, random search (if run), Table 1.
    pub tested: Vec<Tested>,
    /// Notes.
    pub events: Vec<Event>,
    /// Episodes simulated.
    pub episodes: u64,
    /// The envelope of the tuned table against Table 1, once run (`[report.envelope]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub envelope: Option<crate::experiments::envelope::Envelope>,
}
