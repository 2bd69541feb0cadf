//! What a campaign records and where it stands: its stage, who proposed a point, every evaluated point, the final candidates,
//! the held-out results and the campaign's notes.

use engine::Gains;
use serde::{Deserialize, Serialize};

use super::stored::gains_as_table;
use crate::campaign::objective::Score;
use crate::search::space::ModelValues;

/// A stage's or method's name: a lower-case identifier of at most [`Name::MAX`] bytes, kept
/// inline so that it is `Copy`. Which names mean something is the registry's to say
/// ([`super::solver::kind`]); a state read back is checked against it
/// ([`super::RunState::check`]).
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
pub struct Name {
    len: u8,
    bytes: [u8; Name::MAX],
}

impl Name {
    /// The longest name.
    pub const MAX: usize = 31;

    /// `s` as a name (a compile-time error for a constant, a panic otherwise, when it is not
    /// one: see [`Name::parse`] for text read in).
    pub const fn new(s: &str) -> Self {
        match Self::parse(s) {
            Some(n) => n,
            None => panic!("a name is a lower-case identifier of at most 31 bytes"),
        }
    }

    /// `s` as a name, or None when it is not a lower-case identifier (letters, digits, `_`,
    /// starting with a letter) of at most [`Name::MAX`] bytes.
    pub const fn parse(s: &str) -> Option<Self> {
        let b = s.as_bytes();
        if b.is_empty() || b.len() > Self::MAX || !b[0].is_ascii_lowercase() {
            return None;
        }
        let mut bytes = [0u8; Self::MAX];
        let mut i = 0;
        while i < b.len() {
            let c = b[i];
            if !(c.is_ascii_lowercase() || c.is_ascii_digit() || c == b'_') {
                return None;
            }
            bytes[i] = c;
            i += 1;
        }
        Some(Self {
            len: b.len() as u8,
            bytes,
        })
    }

    /// The name.
    pub fn as_str(&self) -> &str {
        std::str::from_utf8(&self.bytes[..self.len as usize]).expect("a name is ASCII")
    }
}

impl std::fmt::Debug for Name {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:?}", self.as_str())
    }
}

impl Serialize for Name {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.as_str())
    }
}

impl<'de> Deserialize<'de> for Name {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let text = String::deserialize(d)?;
        Self::parse(&text).ok_or_else(|| {
            serde::de::Error::custom(format!(
                "{:?}: expected a lower-case name of at most {} bytes",
                engine::model::printable(&text),
                Self::MAX
            ))
        })
    }
}

/// Where a campaign stands: a solver's stage (`cma`, `refine`, `random`, or one registered), one
/// of the stages every campaign ends with (`select`, `test`), or `done`. Written by its name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Stage(pub Name);

impl Stage {
    /// CMA-ES generations.
    pub const CMA: Self = Self(Name::new("cma"));
    /// Trust-region refinement iterations.
    pub const REFINE: Self = Self(Name::new("refine"));
    /// Random-search batches.
    pub const RANDOM: Self = Self(Name::new("random"));
    /// Final choice on the validation set.
    pub const SELECT: Self = Self(Name::new("select"));
    /// Held-out test.
    pub const TEST: Self = Self(Name::new("test"));
    /// Finished.
    pub const DONE: Self = Self(Name::new("done"));

    /// The stage named `name` (None when it is not a name).
    pub fn named(name: &str) -> Option<Self> {
        Name::parse(name).map(Self)
    }

    /// The name as history.csv writes it.
    pub fn name(&self) -> &str {
        self.0.as_str()
    }

    /// Whether it is one of the stages every campaign ends with, or the end.
    pub fn is_final(self) -> bool {
        [Self::SELECT, Self::TEST, Self::DONE].contains(&self)
    }
}

/// Who proposed a point: a solver (by its stage's name), or the paper's Table 1.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Method(pub Name);

impl Method {
    /// CMA-ES.
    pub const CMA: Self = Self(Name::new("cma"));
    /// The trust-region refinement.
    pub const REFINE: Self = Self(Name::new("refine"));
    /// Random search.
    pub const RANDOM: Self = Self(Name::new("random"));
    /// The paper's Table 1.
    pub const TABLE1: Self = Self(Name::new("table1"));

    /// The method of a solver's stage.
    pub fn of_stage(stage: Stage) -> Self {
        Self(stage.0)
    }

    /// The name as reports write it.
    pub fn name(&self) -> &str {
        self.0.as_str()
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
