//! What a campaign records and where it stands: its stage, who proposed a point, every evaluated point, the final candidates,
//! the held-out results and the campaign's notes.

use engine::Gains;
use serde::{Deserialize, Serialize};

use super::stored::gains_as_table;
use crate::objective::Score;
use crate::search::space::ModelValues;

/// Where a campaign stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Stage {
    /// CMA-ES generations.
    Cma,
    /// Trust-region refinement iterations.
    Refine,
    /// Random-search batches.
    Random,
    /// Final choice on the validation set.
    Select,
    /// Held-out test.
    Test,
    /// Finished.
    Done,
}

impl Stage {
    /// The name as history.csv writes it.
    pub fn name(self) -> &'static str {
        match self {
            Self::Cma => "cma",
            Self::Refine => "refine",
            Self::Random => "random",
            Self::Select => "select",
            Self::Test => "test",
            Self::Done => "done",
        }
    }
}

/// Who proposed a point.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// CMA-ES.
    Cma,
    /// The trust-region refinement.
    Refine,
    /// Random search.
    Random,
    /// The paper's Table 1.
    Table1,
}

impl Method {
    /// The name as reports write it.
    pub fn name(self) -> &'static str {
        match self {
            Self::Cma => "cma",
            Self::Refine => "refine",
            Self::Random => "random",
            Self::Table1 => "table1",
        }
    }

    pub(crate) fn is_tuned(self) -> bool {
        matches!(self, Self::Cma | Self::Refine)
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
