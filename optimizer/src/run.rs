//! A campaign as an explicit state machine: [`RunState`] holds everything (campaign, CMA-ES
//! state, trust region, every evaluation, the counters that key the random streams), and
//! [`RunState::advance`] runs one batch — a CMA-ES generation, a refinement iteration, a
//! random-search batch, the selection or the held-out test — and updates it. A checkpoint is
//! the state as JSON, so a campaign resumed from any checkpoint ends exactly as an uninterrupted
//! one on the same backend.
//!
//! Stages: CMA-ES (with IPOP restarts) → trust-region refinement (if enabled) → random search at
//! the same evaluation count → selection of the final candidates on a validation set →
//! held-out test of the tuned gains, random search's best and Table 1 on fresh seeds → done.

use engine::{GainId, Gains, Model};
use serde::{Deserialize, Serialize};

use crate::campaign::{Campaign, StartPoint};
use crate::cmaes::{Bounds, CmaOptions, Ipop};
use crate::curriculum::Curriculum;
use crate::error::OptimizerError;
use crate::evaluate::Evaluator;
use crate::linalg::{distance, norm};
use crate::objective::{Outcome, Score, family_scores, wilson95};
use crate::provenance::Provenance;
use crate::refine::{convexify, fit_quadratic, quadratic_terms, trust_region_step};
use crate::rng::{Purpose, Split, Stream, stream_seed};
use crate::scenario::{Scenario, scenarios_hash};
use crate::space::{
    ModelValues, SearchSpace, apply_model_values, assign_model_values, set_model_value,
};

/// The checkpoint's format name.
pub const CHECKPOINT_FORMAT: &str = "quadcpg-campaign-checkpoint";
/// The checkpoint's format version.
pub const CHECKPOINT_VERSION: u32 = 2;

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

    fn is_tuned(self) -> bool {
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

/// The trust region's state.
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

/// A full gain table as `(gain, value)` in table order (values as f64, exactly the f32 gains);
/// serialised as `[[name, value], ...]`.
pub type GainTable = Vec<(GainId, f64)>;

/// The table of `g`.
pub fn gain_table(g: &Gains) -> GainTable {
    g.values()
        .into_iter()
        .map(|(id, v)| (id, f64::from(v)))
        .collect()
}

/// The gains of a table: the defaults, with each listed gain set (a gain the table leaves out,
/// one added after it was written, keeps its default).
pub fn gains_of(table: &GainTable) -> Gains {
    let mut g = Gains::default();
    for &(id, v) in table {
        g.set(id, v as f32);
    }
    g
}

/// A campaign's stored model (see [`RunConfig::model_toml`]): the TOML, or for a checkpoint that
/// names none, [`Model::before_ankle`], the built-in model of the builds that wrote such
/// checkpoints.
pub fn stored_model(model_toml: Option<&str>) -> Result<Model, engine::ModelError> {
    match model_toml {
        Some(t) => Model::from_toml_str(t),
        None => Ok(Model::before_ankle()),
    }
}

/// A [`Gains`] written as its table, `[[name, value], ...]` in table order (the checkpoint's
/// form); reading it back refuses a name that is not a gain.
mod gains_as_table {
    use super::{GainTable, Gains, gain_table, gains_of};
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub fn serialize<S: Serializer>(g: &Gains, s: S) -> Result<S::Ok, S::Error> {
        gain_table(g).serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Gains, D::Error> {
        // A name that is not a gain is refused by `GainId`'s own deserialisation.
        Ok(gains_of(&GainTable::deserialize(d)?))
    }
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

/// Everything a campaign is: what it was asked to do ([`RunConfig`]), where its search stands
/// ([`SolverState`]), what it has found ([`Archive`]), and the batch handed out and not yet told.
/// Stages move in one place, [`RunState::enter`]. The checkpoint keeps the flat JSON object of
/// earlier versions (the three parts are flattened into it, in the same field order).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunState {
    /// The campaign, its model and provenance: fixed when the run starts.
    #[serde(flatten)]
    pub config: RunConfig,
    /// The search's state: the stage, CMA-ES, the trust region, what each stage has spent.
    #[serde(flatten)]
    pub solver: SolverState,
    /// What the run has found: every evaluation, the final candidates, the held-out results.
    #[serde(flatten)]
    pub archive: Archive,
    /// The batch [`RunState::ask`] gave and [`RunState::tell`] has not yet consumed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pending: Option<WorkBatch>,
}

/// What a campaign was asked to do: fixed when the run starts.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunConfig {
    /// The resolved campaign.
    pub campaign: Campaign,
    /// The model as TOML. Every campaign since the passive ankle stores its model here, the
    /// built-in one too, so that a later build's different default cannot change a resumed
    /// campaign's robot. None: a checkpoint of a build before the ankle on its built-in model,
    /// which was [`Model::before_ankle`].
    pub model_toml: Option<String>,
    /// Provenance.
    pub provenance: Provenance,
    /// The gain table every candidate starts from (Table 1 and the unstated gains: the knee PD,
    /// the torque gain, the switches): a gain the campaign does not search keeps its value here,
    /// and the report's "Table 1" is this table. Stored since the passive ankle's release, so
    /// that a later build's different default gains cannot change a resumed campaign's
    /// controller. None: a checkpoint written before; its base was that build's
    /// `Gains::default()`, which is this build's too (no default gain has changed since). A
    /// build that changes a default gain must return the old table for None
    /// ([`RunState::base_gains`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub base_gains: Option<GainTable>,
}

/// Where a campaign's search stands.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SolverState {
    /// Where the campaign stands.
    pub stage: Stage,
    /// CMA-ES with IPOP restarts.
    pub ipop: Ipop,
    /// CMA-ES generations run (over every restart).
    pub cma_batches: u64,
    /// CMA-ES evaluations.
    pub cma_evaluations: u64,
    /// Episodes CMA-ES has spent.
    pub cma_episodes: u64,
    /// Episodes per candidate of the next CMA-ES generation (the noise treatment adapts it).
    pub cma_per_candidate: usize,
    /// Per CMA-ES generation: episodes per candidate and the halves' rank correlation.
    pub generations: Vec<GenerationNote>,
    /// The curriculum's levels (None: the campaign has none, or was written before it existed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub curriculum: Option<Curriculum>,
    /// The trust region, once refinement started.
    pub trust: Option<TrustRegion>,
    /// Refinement iterations run.
    pub refine_batches: u64,
    /// Refinement evaluations.
    pub refine_evaluations: u64,
    /// Episodes refinement has spent.
    pub refine_episodes: u64,
    /// Random-search batches run.
    pub random_batches: u64,
    /// Random-search evaluations.
    pub random_evaluations: u64,
    /// Episodes random search has spent.
    pub random_episodes: u64,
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
    pub envelope: Option<crate::envelope::Envelope>,
}

/// What one `advance` did (for progress display).
#[derive(Clone, Debug, PartialEq)]
pub struct Progress {
    /// Stage of the batch just run.
    pub stage: Stage,
    /// Its batch number.
    pub batch: u64,
    /// Episodes run in it.
    pub episodes: u64,
}

/// What a batch's [`RunState::tell`] needs besides the outcomes: the points asked, and the
/// stage's own context.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Plan {
    /// A CMA-ES generation: the population (unit box) and σ.
    Cma {
        /// The population.
        points: Vec<Vec<f64>>,
        /// σ when asked.
        sigma: f64,
    },
    /// A refinement iteration.
    Refine {
        /// Incumbent, model step (if any), exploration points.
        points: Vec<Vec<f64>>,
        /// Each point's role.
        roles: Vec<String>,
        /// The model step's predicted decrease (None: the subproblem failed).
        predicted: Option<f64>,
        /// The trust region when asked.
        trust: TrustRegion,
    },
    /// A random-search batch.
    Random {
        /// The points.
        points: Vec<Vec<f64>>,
        /// Episodes random search had left to spend.
        left: u64,
    },
    /// The selection: the candidates, then Table 1.
    Select {
        /// The final candidates.
        candidates: Vec<Candidate>,
    },
    /// The held-out test: tuned, random search's best (if run), Table 1.
    Test {
        /// Their labels.
        labels: Vec<String>,
    },
}

/// One batch of a campaign's work, as [`RunState::ask`] gives it: every candidate on every
/// scenario. Item `k` is candidate `k / scenarios.len()` on scenario `k % scenarios.len()`, and
/// its outcome is a function of the item alone (its gains, its model, its scenario), so the items
/// may run anywhere, in any pieces ([`WorkBatch::run`]). Serialisable, to ship to workers.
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
    /// The campaign's base model as TOML (None: [`Model::before_ankle`], see
    /// [`RunConfig::model_toml`]).
    pub model_toml: Option<String>,
    /// The scenarios.
    pub scenarios: Vec<Scenario>,
    /// s, episode horizon.
    pub duration_s: f64,
    /// Reflex bits.
    pub reflexes: u32,
    /// A knee on the ground is a fall (`scenarios.knee_is_fall`).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub knee_is_fall: bool,
    /// What [`RunState::tell`] needs.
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
    pub fn base_model(&self) -> Result<Model, OptimizerError> {
        stored_model(self.model_toml.as_deref())
            .map_err(|e| OptimizerError::Input(format!("model: {}: {}", e.field, e.message)))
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
        let base = self.base_model()?;
        let models: Option<Vec<Model>> = self
            .model_values
            .as_ref()
            .map(|v| v.iter().map(|v| assign_model_values(&base, v)).collect());
        let pairs: Vec<(usize, usize)> = range.map(|k| self.item(k)).collect();
        let mut runner = Evaluator::new(backend, &base);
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

impl RunState {
    /// A fresh campaign.
    pub fn new(
        campaign: Campaign,
        model_toml: Option<String>,
        provenance: Provenance,
    ) -> Result<Self, OptimizerError> {
        campaign
            .validate()
            .map_err(|e| OptimizerError::Input(e.to_string()))?;
        let space = campaign
            .space()
            .map_err(|e| OptimizerError::Input(e.to_string()))?;
        let n = space.dim();
        let base = match &model_toml {
            Some(text) => Model::from_toml_str(text)
                .map_err(|e| OptimizerError::Input(format!("model: {e}")))?,
            None => Model::default(),
        };
        // The built-in model is stored too (see `RunConfig::model_toml`).
        let model_toml = Some(model_toml.unwrap_or_else(|| base.to_toml_string()));
        for (p, id) in space
            .params
            .iter()
            .filter_map(|p| p.id.model().map(|id| (p, id)))
        {
            for v in [p.lo, p.hi] {
                set_model_value(&base, id, v as f32).map_err(|e| {
                    OptimizerError::Input(format!("search.bounds.{e} (with the given --model)"))
                })?;
            }
        }
        let x0 = match campaign.search.start {
            StartPoint::Table1 => space.unit_of(&Gains::default(), &base),
            StartPoint::Center => vec![0.5; n],
        };
        let options = CmaOptions {
            popsize: campaign.population(n),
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
            solver: SolverState {
                cma_per_candidate: campaign.scenarios.per_generation,
                stage: Stage::Cma,
                ipop,
                cma_batches: 0,
                cma_evaluations: 0,
                cma_episodes: 0,
                generations: Vec::new(),
                curriculum: campaign.curriculum.enabled.then(|| {
                    Curriculum::new(&campaign.curriculum, campaign.scenarios.families.len())
                }),
                trust: None,
                refine_batches: 0,
                refine_evaluations: 0,
                refine_episodes: 0,
                random_batches: 0,
                random_evaluations: 0,
                random_episodes: 0,
            },
            config: RunConfig {
                campaign,
                model_toml,
                provenance,
                base_gains: Some(gain_table(&Gains::default())),
            },
            archive: Archive {
                records: Vec::new(),
                candidates: Vec::new(),
                table1_validation: None,
                tuned: None,
                random_best: None,
                tested: Vec::new(),
                events: Vec::new(),
                episodes: 0,
                envelope: None,
            },
            pending: None,
        })
    }

    /// The model the campaign runs (the built-in one, or its `--model`; see
    /// [`RunConfig::model_toml`] for a checkpoint that names none). Valid: checked when the
    /// state was made ([`RunState::new`] parses it) or loaded ([`RunState::check`]).
    pub fn base_model(&self) -> Model {
        stored_model(self.config.model_toml.as_deref())
            .expect("the stored model is checked when the state is made or loaded")
    }

    /// The gain table the campaign's candidates start from (see [`RunConfig::base_gains`]).
    pub fn base_gains(&self) -> Gains {
        self.config
            .base_gains
            .as_ref()
            .map_or_else(Gains::default, gains_of)
    }

    /// Gain tables and, when model values are searched, models of unit-box points.
    fn tables_of(
        &self,
        us: &[Vec<f64>],
    ) -> Result<(Vec<Gains>, Option<Vec<Model>>), OptimizerError> {
        let space = self.space();
        let base = self.base_gains();
        let gains = us.iter().map(|u| space.gains(&base, u)).collect();
        let models = self.models_from(us.iter().map(|u| space.model_values(u)));
        Ok((gains, models))
    }

    /// The base model with each set of searched model values applied (None when no model value
    /// is searched).
    fn models_from(&self, values: impl Iterator<Item = ModelValues>) -> Option<Vec<Model>> {
        if !self.space().has_model() {
            return None;
        }
        let base = self.base_model();
        Some(values.map(|v| assign_model_values(&base, &v)).collect())
    }

    /// The search space (valid: checked when the state was made or loaded).
    pub fn space(&self) -> SearchSpace {
        self.config
            .campaign
            .space()
            .expect("the campaign was validated when the state was built")
    }

    /// Checks a state read from a checkpoint hangs together.
    pub fn check(&self) -> Result<(), String> {
        self.config.campaign.validate().map_err(|e| e.to_string())?;
        stored_model(self.config.model_toml.as_deref())
            .map_err(|e| format!("model_toml: {}: {}", e.field, e.message))?;
        let n = self.space().dim();
        if self.solver.ipop.cma.n != n
            || self.solver.ipop.cma.mean.len() != n
            || self.solver.ipop.cma.cov.len() != n * n
        {
            return Err(format!(
                "the CMA-ES state has dimension {} but the campaign searches {n} gains",
                self.solver.ipop.cma.n
            ));
        }
        if let Some(r) = self.archive.records.iter().find(|r| r.u.len() != n) {
            return Err(format!(
                "record {} of batch {} has {} coordinates; expected {n}",
                r.index,
                r.batch,
                r.u.len()
            ));
        }
        if self
            .solver
            .trust
            .as_ref()
            .is_some_and(|t| t.center.len() != n)
        {
            return Err("the trust region's dimension differs from the campaign's".into());
        }
        for idx in [self.archive.tuned, self.archive.random_best]
            .into_iter()
            .flatten()
        {
            if idx >= self.archive.candidates.len() {
                return Err(format!(
                    "candidate index {idx} but only {} candidates",
                    self.archive.candidates.len()
                ));
            }
        }
        Ok(())
    }

    /// Evaluations of the tuned method (CMA-ES plus refinement).
    pub fn tuned_evaluations(&self) -> u64 {
        self.solver.cma_evaluations + self.solver.refine_evaluations
    }

    /// Episodes the tuned method (CMA-ES plus refinement) has spent.
    pub fn tuned_episodes(&self) -> u64 {
        self.solver.cma_episodes + self.solver.refine_episodes
    }

    /// Episodes the whole campaign will have run when done (for an ETA; the search part is
    /// exact, IPOP population changes aside).
    pub fn planned_episodes(&self) -> u64 {
        let c = &self.config.campaign;
        let search = c.search_episodes();
        let random = if c.report.random_search { search } else { 0 };
        let methods = if c.report.random_search { 2 } else { 1 };
        let select = (methods * c.selection.candidates as u64 + 1) * c.selection.scenarios as u64;
        let test = (methods + 1) * c.report.test_episodes as u64;
        search + random + select + test
    }

    /// The best search score so far of the tuned method and of random search.
    pub fn best_scores(&self) -> (Option<&Record>, Option<&Record>) {
        let best = |tuned: bool| {
            self.archive
                .records
                .iter()
                .filter(|r| r.method.is_tuned() == tuned && r.method != Method::Table1)
                .min_by(|a, b| a.score.score.total_cmp(&b.score.score))
        };
        (best(true), best(false))
    }

    fn search_set(&self, batch: u64, n: usize) -> Vec<Scenario> {
        self.config.campaign.scenarios.distribution().sample(
            self.config.campaign.seed,
            Split::Search,
            batch,
            n,
        )
    }

    /// A CMA-ES generation's set: from the curriculum's bands when the campaign has one.
    fn cma_set(&self, batch: u64, n: usize) -> Vec<Scenario> {
        let c = &self.config.campaign;
        match &self.solver.curriculum {
            Some(cur) => cur
                .distribution(&c.curriculum, &c.scenarios.distribution())
                .sample(c.seed, Split::Search, batch, n),
            None => self.search_set(batch, n),
        }
    }

    /// The noise treatment: the next generation's episodes per candidate, from this one's and the
    /// rank correlation between its halves.
    fn adapt_per_candidate(&self, per: usize, rho: f64) -> usize {
        let nz = &self.config.campaign.noise;
        let min = self.config.campaign.scenarios.per_generation;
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

    fn event(&mut self, batch: u64, message: String) {
        self.archive.events.push(Event {
            stage: self.solver.stage,
            batch,
            message,
        });
    }

    /// The stage after the search.
    /// Moves the campaign to stage `next`: the one place a stage changes. Entering refinement
    /// starts its trust region.
    fn enter(&mut self, next: Stage) {
        if next == Stage::Refine {
            self.start_refine();
        }
        self.solver.stage = next;
    }

    /// The stage after CMA-ES: refinement when enabled, else what follows the search.
    fn after_cma(&self) -> Stage {
        if self.config.campaign.refine.enabled {
            Stage::Refine
        } else {
            self.after_search()
        }
    }

    fn after_search(&self) -> Stage {
        if self.config.campaign.report.random_search {
            Stage::Random
        } else {
            Stage::Select
        }
    }

    /// Runs the next batch of the campaign (or moves to the next stage when the current one is
    /// spent): [`Self::ask`], every item of the batch on `runner`, [`Self::tell`]. Does nothing
    /// once done.
    pub fn advance(&mut self, runner: &mut Evaluator) -> Result<Option<Progress>, OptimizerError> {
        let Some(work) = self.ask()? else {
            return Ok(None);
        };
        let (outcomes, (steps, stepping_s)) =
            work.run_counted(&mut *runner.backend, 0..work.len())?;
        runner.episodes += outcomes.len() as u64;
        runner.instance_steps += steps;
        runner.stepping_s += stepping_s;
        self.tell(outcomes).map(Some)
    }

    /// The next batch of work: every candidate of the stage's next batch on every scenario of its
    /// set, each pair an item ([`WorkBatch`]). Moves through stages that have nothing left to
    /// run; `None` once the campaign is done. Asking again before [`Self::tell`] returns the same
    /// batch (it is kept in the state, and a checkpoint written in between keeps it too). What a
    /// batch holds is a pure function of the campaign, its master seed and the state: a
    /// campaign resumed from a checkpoint asks for the same work.
    pub fn ask(&mut self) -> Result<Option<WorkBatch>, OptimizerError> {
        if let Some(w) = &self.pending {
            return Ok(Some(w.clone()));
        }
        loop {
            let plan = match self.solver.stage {
                Stage::Cma => self.cma_ask()?,
                Stage::Refine => self.refine_ask()?,
                Stage::Random => self.random_ask()?,
                Stage::Select => Some(self.select_ask()?),
                Stage::Test => self.test_ask(),
                Stage::Done => return Ok(None),
            };
            if let Some(w) = plan {
                self.pending = Some(w.clone());
                return Ok(Some(w));
            }
        }
    }

    /// Advances the campaign with the outcomes of every item of the batch [`Self::ask`] gave, in
    /// item order (candidate-major: item `c · scenarios + s`). They may have been computed
    /// anywhere, in any order and in any pieces: an outcome depends on its item only.
    pub fn tell(&mut self, outcomes: Vec<Outcome>) -> Result<Progress, OptimizerError> {
        let Some(work) = self.pending.clone() else {
            return Err(OptimizerError::Input(
                "tell without a batch: ask for one first".into(),
            ));
        };
        if outcomes.len() != work.len() {
            return Err(OptimizerError::Input(format!(
                "tell: {} outcomes for a batch of {} items ({} candidates × {} scenarios)",
                outcomes.len(),
                work.len(),
                work.gains.len(),
                work.scenarios.len()
            )));
        }
        let per = work.scenarios.len().max(1);
        let rows: Vec<Vec<Outcome>> = outcomes.chunks(per).map(<[Outcome]>::to_vec).collect();
        self.archive.episodes += outcomes.len() as u64;
        let infeasible = outcomes.iter().filter(|o| o.infeasible).count();
        if infeasible > 0 {
            self.event(
                work.batch,
                format!(
                    "{infeasible} of {} episodes ran on models that do not validate (a searched \
                     value with a scenario's randomisation unstable at sim.dt): scored as failures",
                    outcomes.len()
                ),
            );
        }
        let silent = outcomes.iter().filter(|o| o.silent).count();
        if silent > 0 {
            self.event(
                work.batch,
                format!(
                    "{silent} of {} episodes were not run: their candidate's CPG does not \
                     oscillate (quadcpg cpg): scored as failures",
                    outcomes.len()
                ),
            );
        }
        let progress = Progress {
            stage: work.stage,
            batch: work.batch,
            episodes: outcomes.len() as u64,
        };
        match work.plan.clone() {
            Plan::Cma { points, sigma } => self.cma_tell(&work, &points, sigma, &rows)?,
            Plan::Refine {
                points,
                roles,
                predicted,
                trust,
            } => self.refine_tell(&work, &points, &roles, predicted, trust, &rows),
            Plan::Random { points, left } => self.random_tell(&work, &points, left, &rows),
            Plan::Select { candidates } => self.select_tell(candidates, &rows),
            Plan::Test { labels } => self.test_tell(&work, labels, &rows),
        }
        self.pending = None;
        Ok(progress)
    }

    fn batch_of(&self, stage: Stage) -> u64 {
        match stage {
            Stage::Cma => self.solver.cma_batches,
            Stage::Refine => self.solver.refine_batches,
            Stage::Random => self.solver.random_batches,
            _ => 0,
        }
    }

    /// A batch of the current stage: `gains[c]` (with `model_values[c]` when model values are
    /// searched) on every scenario.
    fn work(
        &self,
        gains: Vec<Gains>,
        model_values: Option<Vec<ModelValues>>,
        scenarios: Vec<Scenario>,
        plan: Plan,
    ) -> WorkBatch {
        WorkBatch {
            stage: self.solver.stage,
            batch: self.batch_of(self.solver.stage),
            gains,
            model_values,
            model_toml: self.config.model_toml.clone(),
            scenarios,
            duration_s: self.config.campaign.scenarios.duration_s,
            reflexes: self.config.campaign.reflex_bits(),
            knee_is_fall: self.config.campaign.scenarios.knee_is_fall,
            plan,
        }
    }

    /// Gain tables and, when model values are searched, each point's model values.
    fn tables_and_values(
        &self,
        us: &[Vec<f64>],
    ) -> Result<(Vec<Gains>, Option<Vec<ModelValues>>), OptimizerError> {
        let (gains, models) = self.tables_of(us)?;
        let space = self.space();
        let values = models.map(|_| us.iter().map(|u| space.model_values(u)).collect());
        Ok((gains, values))
    }

    fn cma_ask(&mut self) -> Result<Option<WorkBatch>, OptimizerError> {
        let lambda = self.solver.ipop.cma.lambda as u64;
        let left = self
            .config
            .campaign
            .cma_budget()
            .saturating_sub(self.solver.cma_episodes);
        let min = self.config.campaign.scenarios.per_generation as u64;
        // The generation's episodes per candidate: as the noise treatment asks, or what the
        // budget has left (at least `scenarios.per_generation`).
        let per = (self.solver.cma_per_candidate as u64).min(left / lambda.max(1));
        if per < min {
            self.enter(self.after_cma());
            return Ok(None);
        }
        let pop = self.solver.ipop.ask();
        let (gains, values) = self.tables_and_values(&pop)?;
        let scenarios = self.cma_set(self.solver.cma_batches, per as usize);
        let plan = Plan::Cma {
            points: pop,
            sigma: self.solver.ipop.cma.sigma,
        };
        Ok(Some(self.work(gains, values, scenarios, plan)))
    }

    fn cma_tell(
        &mut self,
        work: &WorkBatch,
        pop: &[Vec<f64>],
        sigma: f64,
        outcomes: &[Vec<Outcome>],
    ) -> Result<(), OptimizerError> {
        let space = self.space();
        let batch = work.batch;
        let per = work.scenarios.len();
        self.solver.cma_episodes += (pop.len() * per) as u64;
        let objective = self.config.campaign.objective();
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
            .solver
            .curriculum
            .as_ref()
            .map_or_else(Vec::new, |c| c.levels.clone());
        self.solver.generations.push(GenerationNote {
            batch,
            per_candidate: per,
            rank_correlation: rho,
            levels,
        });
        if let Some(mut cur) = self.solver.curriculum.take() {
            let c = &self.config.campaign;
            let names: Vec<&str> = c.scenarios.families.iter().map(|f| f.kind.name()).collect();
            let moved = cur.tell(&c.curriculum, &names, &work.scenarios, outcomes);
            self.solver.curriculum = Some(cur);
            for m in moved {
                self.event(batch, m);
            }
        }
        self.solver.cma_per_candidate = self.adapt_per_candidate(per, rho);
        for (i, (u, s)) in pop.iter().zip(&scores).enumerate() {
            self.solver.cma_evaluations += 1;
            self.archive.records.push(Record {
                method: Method::Cma,
                batch,
                index: i as u32,
                evaluation: self.solver.cma_evaluations,
                u: u.clone(),
                values: space.values(u),
                score: s.clone(),
                step: sigma,
                role: "sample".into(),
            });
        }
        let values: Vec<f64> = scores.iter().map(|s| s.score).collect();
        let restarts = self.solver.ipop.restarts;
        let stopped = self
            .solver
            .ipop
            .tell(&values)
            .map_err(|e| OptimizerError::Internal(format!("CMA-ES: {e}")))?;
        self.solver.cma_batches += 1;
        if let Some(reason) = stopped {
            let msg = if self.solver.ipop.restarts > restarts {
                format!(
                    "CMA-ES run {restarts} stopped ({reason:?}); IPOP restart with population {}",
                    self.solver.ipop.cma.lambda
                )
            } else {
                format!("CMA-ES stopped ({reason:?}); no restart left")
            };
            self.event(batch, msg);
            if self.solver.ipop.restarts == restarts {
                self.enter(self.after_cma());
            }
        }
        Ok(())
    }

    /// The trust region starts at the best-scored point of CMA-ES (under noise a lucky one, but
    /// every iteration re-evaluates the incumbent beside its challengers on a fresh common set),
    /// or at the CMA-ES mean when nothing was evaluated.
    fn start_refine(&mut self) {
        let best = self
            .archive
            .records
            .iter()
            .filter(|r| r.method.is_tuned())
            .min_by(|a, b| {
                a.score
                    .score
                    .total_cmp(&b.score.score)
                    .then(a.evaluation.cmp(&b.evaluation))
            })
            .map(|r| r.u.clone());
        self.solver.trust = Some(TrustRegion {
            center: best.unwrap_or_else(|| self.solver.ipop.cma.mean_phenotype()),
            radius: self.config.campaign.refine.radius,
            iterations: 0,
            accepted: 0,
            failures: 0,
        });
    }

    /// The model step of the refinement, or why there is none.
    fn model_step(&self, center: &[f64], radius: f64) -> Result<(Vec<f64>, f64), String> {
        let n = center.len();
        let terms = quadratic_terms(n);
        let want = if self.config.campaign.refine.neighbours > 0 {
            self.config.campaign.refine.neighbours
        } else {
            2 * terms
        };
        let mut near: Vec<(f64, &Record)> = self
            .archive
            .records
            .iter()
            .filter(|r| r.method.is_tuned())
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

    fn refine_ask(&mut self) -> Result<Option<WorkBatch>, OptimizerError> {
        let k = self.config.campaign.refine.batch;
        let per = self.config.campaign.scenarios.per_generation;
        let budget = self.config.campaign.search_episodes();
        if self.tuned_episodes() + (k * per) as u64 > budget {
            self.enter(self.after_search());
            return Ok(None);
        }
        let Some(tr) = self.solver.trust.clone() else {
            self.start_refine();
            return Ok(None);
        };
        let n = self.space().dim();
        let batch = self.solver.refine_batches;
        let step = self.model_step(&tr.center, tr.radius);
        let mut points = vec![tr.center.clone()];
        let mut roles = vec!["incumbent".to_string()];
        let predicted = match &step {
            Ok((x, pred)) => {
                points.push(x.clone());
                roles.push("model_step".into());
                Some(*pred)
            }
            Err(e) => {
                self.event(batch, format!("refinement subproblem failed: {e}"));
                None
            }
        };
        let mut rng = Stream::new(
            self.config.campaign.seed,
            Split::Search,
            Purpose::Refine,
            batch,
            0,
        );
        while points.len() < k {
            let z: Vec<f64> = (0..n).map(|_| rng.normal()).collect();
            let zn = norm(&z).max(1e-12);
            let p: Vec<f64> = (0..n)
                .map(|i| (tr.center[i] + tr.radius * z[i] / zn).clamp(0.0, 1.0))
                .collect();
            points.push(p);
            roles.push("explore".into());
        }
        let (gains, values) = self.tables_and_values(&points)?;
        // Refinement continues the search-set numbering after CMA-ES.
        let scenarios = self.search_set(self.solver.cma_batches + batch, per);
        let plan = Plan::Refine {
            points,
            roles,
            predicted,
            trust: tr,
        };
        Ok(Some(self.work(gains, values, scenarios, plan)))
    }

    fn refine_tell(
        &mut self,
        work: &WorkBatch,
        points: &[Vec<f64>],
        roles: &[String],
        predicted: Option<f64>,
        tr: TrustRegion,
        outcomes: &[Vec<Outcome>],
    ) {
        let space = self.space();
        let batch = work.batch;
        let per = work.scenarios.len();
        let objective = self.config.campaign.objective();
        let scores: Vec<Score> = outcomes.iter().map(|o| objective.score(o)).collect();
        self.solver.refine_episodes += (points.len() * per) as u64;
        for (i, ((u, s), role)) in points.iter().zip(&scores).zip(roles).enumerate() {
            self.solver.refine_evaluations += 1;
            self.archive.records.push(Record {
                method: Method::Refine,
                batch,
                index: i as u32,
                evaluation: self.solver.cma_evaluations + self.solver.refine_evaluations,
                u: u.clone(),
                values: space.values(u),
                score: s.clone(),
                step: tr.radius,
                role: role.clone(),
            });
        }
        let r = &self.config.campaign.refine;
        let (min_r, max_r) = (r.min_radius, r.max_radius);
        let mut tr = tr;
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
        self.solver.trust = Some(tr);
        self.solver.refine_batches += 1;
    }

    /// Random search: uniform points of the box, each on `scenarios.per_generation` episodes of
    /// the batch's set, until it has spent exactly as many episodes as the tuned method (the last
    /// point on the rest: a prefix of the set, though the whole set is run).
    fn random_ask(&mut self) -> Result<Option<WorkBatch>, OptimizerError> {
        let total = self.tuned_episodes();
        if self.solver.random_episodes >= total {
            self.enter(Stage::Select);
            return Ok(None);
        }
        let n = self.space().dim();
        let batch = self.solver.random_batches;
        let per = self.config.campaign.scenarios.per_generation as u64;
        let left = total - self.solver.random_episodes;
        let size = (self.config.campaign.population(n) as u64).min(left.div_ceil(per));
        let points: Vec<Vec<f64>> = (0..size)
            .map(|i| {
                let mut rng = Stream::new(
                    self.config.campaign.seed,
                    Split::Search,
                    Purpose::RandomSearch,
                    batch,
                    i,
                );
                (0..n).map(|_| rng.unit()).collect()
            })
            .collect();
        let (gains, values) = self.tables_and_values(&points)?;
        let scenarios = self.search_set(batch, per as usize);
        Ok(Some(self.work(
            gains,
            values,
            scenarios,
            Plan::Random { points, left },
        )))
    }

    fn random_tell(
        &mut self,
        work: &WorkBatch,
        points: &[Vec<f64>],
        left: u64,
        outcomes: &[Vec<Outcome>],
    ) {
        let space = self.space();
        let per = work.scenarios.len() as u64;
        let objective = self.config.campaign.objective();
        let mut left = left;
        for (i, (u, o)) in points.iter().zip(outcomes).enumerate() {
            let take = per.min(left);
            left -= take;
            let s = objective.score(&o[..take as usize]);
            self.solver.random_evaluations += 1;
            self.solver.random_episodes += take;
            self.archive.records.push(Record {
                method: Method::Random,
                batch: work.batch,
                index: i as u32,
                evaluation: self.solver.random_evaluations,
                u: u.clone(),
                values: space.values(u),
                score: s,
                step: 0.0,
                role: "sample".into(),
            });
        }
        self.solver.random_batches += 1;
    }

    /// The final candidates: for the tuned method the CMA-ES mean, the refined incumbent and its
    /// best-scored points; for random search its best-scored points; as many for each.
    fn make_candidates(&self) -> Vec<Candidate> {
        let space = self.space();
        let k = self.config.campaign.selection.candidates;
        let base = self.base_gains();
        let table = |u: &[f64]| space.gains(&base, u);
        let model_values = |u: &[f64]| space.model_values(u);
        let mut out: Vec<Candidate> = Vec::new();
        let mut tuned: Vec<(String, Vec<f64>)> =
            vec![("cma mean".into(), self.solver.ipop.cma.mean_phenotype())];
        if let Some(t) = &self.solver.trust {
            tuned.push(("refined incumbent".into(), t.center.clone()));
        }
        let best_of = |pred: &dyn Fn(&Record) -> bool| {
            let mut v: Vec<&Record> = self.archive.records.iter().filter(|r| pred(r)).collect();
            v.sort_by(|a, b| {
                a.score
                    .score
                    .total_cmp(&b.score.score)
                    .then(a.evaluation.cmp(&b.evaluation))
            });
            v
        };
        let tuned_best = best_of(&|r: &Record| r.method.is_tuned());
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
                method: Method::Cma,
                gains: table(&u),
                model_values: model_values(&u),
                validation: None,
            });
        }
        if self.config.campaign.report.random_search {
            let random_best = best_of(&|r: &Record| r.method == Method::Random);
            for (i, r) in random_best.iter().take(k).enumerate() {
                out.push(Candidate {
                    label: format!("random best #{}", i + 1),
                    method: Method::Random,
                    gains: table(&r.u),
                    model_values: model_values(&r.u),
                    validation: None,
                });
            }
        }
        out
    }

    fn select_ask(&mut self) -> Result<WorkBatch, OptimizerError> {
        let candidates = self.make_candidates();
        let scenarios = self.config.campaign.scenarios.distribution().sample(
            self.config.campaign.seed,
            Split::Validation,
            0,
            self.config.campaign.selection.scenarios,
        );
        let mut gains: Vec<Gains> = candidates.iter().map(|c| c.gains).collect();
        gains.push(self.base_gains());
        let values = self.space().has_model().then(|| {
            let mut v: Vec<_> = candidates.iter().map(|c| c.model_values.clone()).collect();
            // Table 1 on the base model.
            v.push(ModelValues::default());
            v
        });
        Ok(self.work(gains, values, scenarios, Plan::Select { candidates }))
    }

    fn select_tell(&mut self, mut candidates: Vec<Candidate>, outcomes: &[Vec<Outcome>]) {
        let objective = self.config.campaign.objective();
        let scores: Vec<Score> = outcomes.iter().map(|o| objective.score(o)).collect();
        for (c, s) in candidates.iter_mut().zip(&scores) {
            c.validation = Some(s.clone());
        }
        self.archive.table1_validation = scores.last().cloned();
        let pick = |m: Method| {
            candidates
                .iter()
                .enumerate()
                .filter(|(_, c)| c.method == m)
                .min_by(|(i, a), (j, b)| {
                    let (sa, sb) = (a.validation.as_ref(), b.validation.as_ref());
                    let (sa, sb) = (
                        sa.map_or(f64::INFINITY, |s| s.score),
                        sb.map_or(f64::INFINITY, |s| s.score),
                    );
                    sa.total_cmp(&sb).then(i.cmp(j))
                })
                .map(|(i, _)| i)
        };
        self.archive.tuned = pick(Method::Cma);
        self.archive.random_best = pick(Method::Random);
        self.archive.candidates = candidates;
        self.enter(Stage::Test);
    }

    fn test_ask(&mut self) -> Option<WorkBatch> {
        let n = self.config.campaign.report.test_episodes;
        if n == 0 {
            self.enter(Stage::Done);
            return None;
        }
        let scenarios = self.config.campaign.scenarios.distribution().sample(
            self.config.campaign.seed,
            Split::Test,
            0,
            n,
        );
        let mut labels: Vec<String> = Vec::new();
        let mut gains: Vec<Gains> = Vec::new();
        let mut values: Vec<ModelValues> = Vec::new();
        for (label, idx) in [
            ("tuned", self.archive.tuned),
            ("random search", self.archive.random_best),
        ] {
            if let Some(i) = idx {
                labels.push(label.into());
                gains.push(self.archive.candidates[i].gains);
                values.push(self.archive.candidates[i].model_values.clone());
            }
        }
        labels.push("table1".into());
        gains.push(self.base_gains());
        values.push(ModelValues::default());
        let values = self.space().has_model().then_some(values);
        Some(self.work(gains, values, scenarios, Plan::Test { labels }))
    }

    fn test_tell(&mut self, work: &WorkBatch, labels: Vec<String>, outcomes: &[Vec<Outcome>]) {
        let objective = self.config.campaign.objective();
        let families = &self.config.campaign.scenarios.families;
        self.archive.tested = labels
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
        self.enter(Stage::Done);
    }

    /// The tuned gain table (after selection).
    pub fn best_gains(&self) -> Option<Gains> {
        self.archive.tuned.map(|i| self.archive.candidates[i].gains)
    }

    /// The tuned model, when model values were searched (after selection).
    pub fn best_model(&self) -> Option<Model> {
        let c = &self.archive.candidates[self.archive.tuned?];
        if c.model_values.is_empty() {
            return None;
        }
        apply_model_values(&self.base_model(), &c.model_values).ok()
    }

    /// The hash of the held-out test set.
    pub fn test_set_hash(&self) -> String {
        scenarios_hash(&self.config.campaign.scenarios.distribution().sample(
            self.config.campaign.seed,
            Split::Test,
            0,
            self.config.campaign.report.test_episodes,
        ))
    }

    /// Runs the campaign to the end, calling `after` after every batch (to checkpoint).
    pub fn run_to_end(
        &mut self,
        runner: &mut Evaluator,
        mut after: impl FnMut(&RunState, Option<&Progress>) -> Result<(), OptimizerError>,
    ) -> Result<(), OptimizerError> {
        while self.solver.stage != Stage::Done {
            let p = self.advance(runner)?;
            after(self, p.as_ref())?;
        }
        Ok(())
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
