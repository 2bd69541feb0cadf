//! The `[section]` tables of a campaign file, each with its defaults (the paper preset's).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::campaign::objective::LossKind;
use crate::campaign::scenario::{Distribution, Family, FamilyKind};

/// Where CMA-ES starts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StartPoint {
    /// The base table's values, Table 1 unless `[search.base]` gives one (clamped into the
    /// bounds).
    Table1,
    /// The centre of the bounds.
    Center,
}

/// `[search]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SearchConfig {
    /// The solver that runs the search, by its registry name (`cma`; see `optimizer::run::kinds`).
    #[serde(skip_serializing_if = "is_cma")]
    pub method: String,
    /// `gain = [low, high]` for every searched gain.
    pub bounds: BTreeMap<String, [f64; 2]>,
    /// Initial mean of CMA-ES.
    pub start: StartPoint,
    /// The table every candidate starts from, a gain table as a file gives it (its schedule and
    /// blend included): a value the search does not name keeps its value here, and `start =
    /// "table1"` starts at its values. Absent: Table 1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub base: Option<engine::Gains>,
    /// Initial step size as a fraction of each gain's range.
    pub sigma0: f64,
    /// CMA-ES population λ (0: pycma's 4 + ⌊3 ln n⌋).
    pub population: usize,
    /// IPOP restarts (population doubled each time).
    pub max_restarts: u64,
    /// Reflexes on in every episode: none, all, or a list of tsr,vsr,tr,er,fr.
    pub reflexes: String,
}

impl Default for SearchConfig {
    fn default() -> Self {
        let bounds = [
            ("k_tsr", [2.0, 20.0]),
            ("k_tr", [0.0, 15.0]),
            ("k_er", [0.0, 15.0]),
            ("k_fr", [0.0, 150.0]),
            ("stumble_threshold", [3.0, 40.0]),
            ("p_e", [0.06, 0.3]),
            ("p_f", [0.04, 0.3]),
        ];
        Self {
            method: "cma".into(),
            bounds: bounds.iter().map(|(n, b)| (n.to_string(), *b)).collect(),
            start: StartPoint::Table1,
            base: None,
            sigma0: 0.15,
            population: 12,
            max_restarts: 4,
            reflexes: "all".into(),
        }
    }
}

/// Whether the search is CMA-ES (left out of a written campaign, which then reads as before).
fn is_cma(method: &str) -> bool {
    method == "cma"
}

/// The default search budget in episodes.
pub const DEFAULT_EPISODES: u64 = 12_000;

/// `[budget]`. (Each field defaults to absent, so that a file can give either.)
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BudgetConfig {
    /// Episodes of the search: CMA-ES (with the noise treatment's extra episodes) plus
    /// refinement. Random search runs exactly as many. One account for everything the search
    /// spends.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub episodes: Option<u64>,
    /// The older way to say it, in candidate evaluations: `episodes = evaluations ×
    /// scenarios.per_generation`. A file gives one of the two; the resolved campaign is in
    /// episodes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub evaluations: Option<u64>,
}

impl Default for BudgetConfig {
    fn default() -> Self {
        Self {
            episodes: Some(DEFAULT_EPISODES),
            evaluations: None,
        }
    }
}

/// `[noise]`: the treatment of a noisy ranking (after UH-CMA-ES, Hansen et al. 2009). Each CMA-ES
/// generation scores its candidates on a shared scenario set, split into two interleaved halves;
/// the rank correlation (Spearman) between the two halves' rankings says whether the noise of the
/// episodes scrambles the ranking. Below `low` the next generation gets `factor` times as many
/// episodes per candidate (up to `max_per_generation`), above `high` it gets `factor` times fewer
/// (down to `scenarios.per_generation`). Candidates are ranked on the whole set.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NoiseConfig {
    /// Adapt the episodes per candidate (false: always `scenarios.per_generation`).
    pub adaptive: bool,
    /// Most episodes per candidate in one generation.
    pub max_per_generation: usize,
    /// Rank correlation between the halves below which the episodes grow.
    pub low: f64,
    /// Rank correlation above which they shrink.
    pub high: f64,
    /// Growth (and shrink) factor, > 1.
    pub factor: f64,
    /// CMA-ES's learning-rate adaptation (LRA-CMA-ES, [`crate::search::lra`]): the mean's and the
    /// covariance's learning rates follow their updates' signal-to-noise ratio.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub learning_rate_adaptation: bool,
}

impl Default for NoiseConfig {
    fn default() -> Self {
        Self {
            adaptive: true,
            max_per_generation: 120,
            low: 0.3,
            high: 0.7,
            factor: 1.5,
            learning_rate_adaptation: false,
        }
    }
}

/// `[refine]`: the clarabel trust-region refinement after CMA-ES. Off by default: on the default
/// campaign at equal budget it did not measurably help (8 seeds, held-out success rates on 1000
/// episodes each: mean −0.9 points, median +0.6, two seeds 6–10 points worse).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RefineConfig {
    /// Whether to refine.
    pub enabled: bool,
    /// Evaluations of the budget given to refinement (CMA-ES gets the rest).
    pub evaluations: u64,
    /// Points per refinement iteration (incumbent, model step, and exploration points).
    pub batch: usize,
    /// Initial trust radius (unit-box coordinates, where each gain's range is 1).
    pub radius: f64,
    /// Smallest trust radius.
    pub min_radius: f64,
    /// Largest trust radius.
    pub max_radius: f64,
    /// Nearest evaluated points used for the fit (0: twice the quadratic's coefficients).
    pub neighbours: usize,
}

impl Default for RefineConfig {
    fn default() -> Self {
        Self {
            enabled: false,
            evaluations: 36,
            batch: 6,
            radius: 0.1,
            min_radius: 0.01,
            max_radius: 0.4,
            neighbours: 0,
        }
    }
}

/// `[objective]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ObjectiveConfig {
    /// Tie-breaking loss: time or cot.
    pub loss: LossKind,
    /// CVaR level (fraction of worst episodes averaged), in (0, 1].
    pub cvar_alpha: f64,
    /// J/(N·m): cap of the cost of transport.
    pub cot_cap: f64,
}

impl Default for ObjectiveConfig {
    fn default() -> Self {
        Self {
            loss: LossKind::Time,
            cvar_alpha: 0.25,
            cot_cap: 5.0,
        }
    }
}

/// `[scenarios]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ScenarioConfig {
    /// Scenarios per generation: every candidate of a generation meets the same set.
    pub per_generation: usize,
    /// s simulated per episode.
    pub duration_s: f64,
    /// Initial CPG phase range.
    pub phase: [f64; 2],
    /// Trunk start x range, m.
    pub start_x_m: [f64; 2],
    /// Terrain families.
    pub families: Vec<Family>,
    /// Domain randomisation: model value path → relative half-range (see
    /// [`Distribution::randomize_model`]).
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub randomize_model: BTreeMap<String, f64>,
    /// Model variants per scenario set, with `randomize_model`.
    pub model_variants: u32,
    /// The ground's μ drawn per scenario in `[low, high]` (absent: the model's).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub friction: Option<[f64; 2]>,
    /// A payload per scenario as a fraction of the trunk's mass in `[low, high]` (absent: none).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub payload: Option<[f64; 2]>,
    /// A knee touching the ground is a fall, as the trunk is (`engine::state::FLAG_KNEE_FALLS`):
    /// kneeling onto a block, or crawling, does not count as walking over it. On by default, as
    /// in `simulate`, `evaluate` and the experiments; `false` is the rule before (the trunk only).
    pub knee_is_fall: bool,
}

/// A family of `kind` over `difficulty` with the default layout (features 0–0.3 m after x = 1).
pub(crate) fn family(kind: FamilyKind, difficulty: [f64; 2]) -> Family {
    Family {
        kind,
        weight: 1.0,
        difficulty,
        position_m: [0.0, 0.3],
        slope_run_m: 1.0,
        bump_gap_m: [0.1, 0.25],
        bump_count: 4,
    }
}

impl Default for ScenarioConfig {
    fn default() -> Self {
        Self {
            per_generation: 20,
            duration_s: 20.0,
            phase: [0.0, 1.0],
            start_x_m: [-0.05, 0.05],
            families: vec![
                family(FamilyKind::SlopeUp, [0.0, 0.85]),
                family(FamilyKind::SlopeDown, [0.0, 0.85]),
                family(FamilyKind::Step, [0.0, 0.7]),
                family(FamilyKind::Bumps, [0.0, 0.85]),
                family(FamilyKind::Pair, [0.0, 0.7]),
                family(FamilyKind::Course, [0.3, 0.7]),
            ],
            randomize_model: BTreeMap::new(),
            model_variants: 4,
            friction: None,
            payload: None,
            knee_is_fall: true,
        }
    }
}

/// Distributions built from scenario sections in this process.
static DISTRIBUTIONS_BUILT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

/// How many distributions [`ScenarioConfig::distribution`] has built in this process (a test
/// counts them: a run builds one, not one per batch).
pub fn distributions_built() -> usize {
    DISTRIBUTIONS_BUILT.load(std::sync::atomic::Ordering::Relaxed)
}

impl ScenarioConfig {
    /// The instance flags its episodes carry beside `FLAG_STOP_WHEN_DECIDED`.
    pub fn flags(&self) -> u32 {
        engine::state::knee_fall_flag(self.knee_is_fall)
    }

    /// The distribution part (a run builds it once: [`crate::campaign::run::RunConfig::distribution`];
    /// [`distributions_built`] counts the builds).
    pub fn distribution(&self) -> Distribution {
        DISTRIBUTIONS_BUILT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        Distribution {
            families: self.families.clone(),
            phase: self.phase,
            start_x_m: self.start_x_m,
            randomize_model: self.randomize_model.clone(),
            model_variants: self.model_variants,
            friction: self.friction,
            payload: self.payload,
        }
    }
}

/// `[selection]`: the final choice among a few candidates on a validation set.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SelectionConfig {
    /// Candidates per method re-evaluated (the CMA-ES mean, the refined incumbent, and the best
    /// scored points).
    pub candidates: usize,
    /// Validation scenarios.
    pub scenarios: usize,
}

impl Default for SelectionConfig {
    fn default() -> Self {
        Self {
            candidates: 4,
            scenarios: 300,
        }
    }
}

/// `[report]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReportConfig {
    /// Held-out test episodes for each of the tuned gains, random search's and Table 1
    /// (fresh seeds: never used by the search or the selection).
    pub test_episodes: usize,
    /// Run the random-search baseline at the same budget.
    pub random_search: bool,
    /// The envelope (`quadcpg experiment envelope`) of the tuned table against Table 1 once the
    /// campaign is done, at the top of the report (absent: none).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub envelope: Option<EnvelopeConfig>,
}

/// `[report.envelope]`: how the report's envelope sweeps every family.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EnvelopeConfig {
    /// Starts per point.
    pub starts: usize,
    /// Points per family, over its default range.
    pub points: usize,
    /// s per episode.
    pub duration_s: f64,
    /// Widen a family's grid past its end, up to the family's limit, until both curves fall
    /// below 50% (`experiment envelope` without `--fixed-grid`).
    pub extend: bool,
}

impl Default for EnvelopeConfig {
    fn default() -> Self {
        Self {
            starts: 64,
            points: 6,
            duration_s: 20.0,
            extend: true,
        }
    }
}

impl Default for ReportConfig {
    fn default() -> Self {
        Self {
            test_episodes: 2000,
            random_search: false,
            envelope: None,
        }
    }
}
