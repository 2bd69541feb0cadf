//! A campaign as an explicit state machine: [`RunState`] holds everything (campaign, the
//! stages' states, every evaluation, the counters that key the random streams), and
//! [`RunState::advance`] runs one batch of the current stage and updates it. A checkpoint is the
//! state as JSON, so a campaign resumed from any checkpoint ends exactly as an uninterrupted one
//! on the same backend.
//!
//! Each stage is a [`solver::Solver`] with its own state, ask and tell, in its own module:
//! [`cma`] (CMA-ES with IPOP restarts, its noise treatment and curriculum) → [`refinement`]
//! (trust region, if enabled) → [`random`] (random search at the same episode count) →
//! [`selection`] (the final candidates on a validation set) → [`held_out`] (the tuned gains,
//! random search's best and Table 1 on fresh seeds) → done. This module sequences them
//! ([`RunState::ask`], [`RunState::tell`]) and holds the one driver loop ([`RunState::drive`]).

use engine::{Gains, Model};
use serde::{Deserialize, Serialize};

use crate::campaign::evaluate::Evaluator;
use crate::campaign::file::Campaign;
use crate::campaign::objective::Outcome;
use crate::campaign::provenance::Provenance;
use crate::campaign::scenario::{Distribution, scenarios_hash};
use crate::error::OptimizerError;
use crate::search::rng::Split;
use crate::search::space::{SearchSpace, apply_model_values, set_model_value};

pub mod cma;
pub mod held_out;
pub mod random;
pub mod records;
pub mod refinement;
pub mod selection;
pub mod solver;
pub mod stored;
pub mod work;

pub use cma::{CmaSearch, rank_correlation};
pub use random::RandomSearch;
pub use records::{Archive, Candidate, Event, GenerationNote, Method, Record, Stage, Tested};
pub use refinement::Refinement;
pub use stored::{GainTable, StoredModel, gain_table, gains_of, models_parsed, stored_model};
pub use work::{
    CmaPlan, Plan, RandomPlan, RefinePlan, SelectPlan, TestPlan, TrustRegion, WorkBatch,
};

use held_out::HeldOut;
use selection::Selection;
pub use solver::{
    AnySolver, Asked, Context, Flow, Role, SearchSoFar, Solver, SolverKind, Spent, Start, kind,
    kinds, register,
};

/// The checkpoint's format name.
pub const CHECKPOINT_FORMAT: &str = "quadcpg-campaign-checkpoint";
/// The checkpoint's format version.
pub const CHECKPOINT_VERSION: u32 = 3;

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
    /// The model, stored as TOML (`model_toml`). Every campaign since the passive ankle stores
    /// its model, the built-in one too, so that a later build's different default cannot change
    /// a resumed campaign's robot. A checkpoint that names none (null) is a build's before the
    /// ankle on its built-in model, [`Model::before_ankle`] ([`stored_model`]).
    #[serde(rename = "model_toml", default = "StoredModel::unstated")]
    pub model: StoredModel,
    /// Provenance.
    pub provenance: Provenance,
    /// The gain table every candidate starts from (Table 1 and the unstated gains: the knee PD,
    /// the torque gain, the switches): a gain the campaign does not search keeps its value here,
    /// and the report's "Table 1" is this table. Stored since the passive ankle's release, so
    /// that a later build's different default gains cannot change a resumed campaign's
    /// controller. None: a checkpoint written before; its base was that build's
    /// `Gains::default()`, which is this build's too (no default gain has changed since). A
    /// build that changes a default gain must return the old table for None
    /// ([`RunConfig::base_gains`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub base_gains: Option<GainTable>,
    /// The campaign's search space, built from its bounds on first use and kept (never
    /// serialised: it follows from `campaign`, which nothing changes once the run starts).
    #[serde(skip)]
    pub(crate) space: Derived<SearchSpace>,
    /// The campaign's scenario distribution and reflex set, likewise built on first use and kept.
    #[serde(skip)]
    pub(crate) distribution: Derived<Distribution>,
    #[serde(skip)]
    pub(crate) reflexes: Derived<u32>,
}

/// A value derived from the rest of its struct: computed on first use, kept, never serialised,
/// and equal to any other (it follows from the fields that are compared).
#[derive(Clone, Debug)]
pub struct Derived<T>(std::sync::OnceLock<T>);

impl<T> Default for Derived<T> {
    fn default() -> Self {
        Self(std::sync::OnceLock::new())
    }
}

impl<T> Derived<T> {
    /// Already computed: `value`.
    pub fn with(value: T) -> Self {
        Self(std::sync::OnceLock::from(value))
    }
}

impl<T> PartialEq for Derived<T> {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl RunConfig {
    /// The scenario distribution, built once.
    pub fn distribution(&self) -> &Distribution {
        self.distribution
            .0
            .get_or_init(|| self.campaign.scenarios.distribution())
    }

    /// The reflexes the campaign's episodes run with (`REFLEX_*` bits), parsed once.
    pub fn reflexes(&self) -> u32 {
        *self.reflexes.0.get_or_init(|| self.campaign.reflex_bits())
    }

    /// The search space (valid: checked when the state was made or loaded), built once.
    pub fn space(&self) -> &SearchSpace {
        self.space.0.get_or_init(|| {
            self.campaign
                .space()
                .expect("the campaign was validated when the state was built")
        })
    }

    /// The gain table the campaign's candidates start from (see [`RunConfig::base_gains`]).
    pub fn base_gains(&self) -> Gains {
        self.base_gains
            .as_ref()
            .map_or_else(Gains::default, gains_of)
    }
}

/// Where a campaign's search stands: the stage, and each search stage's own state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SolverState {
    /// Where the campaign stands.
    pub stage: Stage,
    /// The state of each solver the campaign runs (its search, refinement, random search), in
    /// the checkpoint as `{"<stage>": <its state>, ...}`.
    pub solvers: Solvers,
}

/// The solvers' states, each behind [`AnySolver`], kept in name order (so that a state read back
/// writes the same bytes). Serialised as a map from stage name to the solver's own JSON.
pub struct Solvers(Vec<Box<dyn AnySolver>>);

impl Solvers {
    fn new(mut v: Vec<Box<dyn AnySolver>>) -> Self {
        v.sort_by_key(|s| s.name());
        Self(v)
    }

    /// The state of the solver of `stage`.
    pub fn by_stage(&self, stage: Stage) -> Option<&dyn AnySolver> {
        self.0
            .iter()
            .find(|s| s.name() == stage.name())
            .map(|s| &**s)
    }

    fn by_stage_mut(&mut self, stage: Stage) -> Option<&mut Box<dyn AnySolver>> {
        self.0.iter_mut().find(|s| s.name() == stage.name())
    }

    /// The state of solver type `S`, if the campaign runs one.
    pub fn get<S: Solver>(&self) -> Option<&S> {
        self.0.iter().find_map(|s| s.as_any().downcast_ref::<S>())
    }

    /// Every solver's state, in name order.
    pub fn iter(&self) -> impl Iterator<Item = &dyn AnySolver> {
        self.0.iter().map(|s| &**s)
    }
}

impl Clone for Solvers {
    fn clone(&self) -> Self {
        Self(self.0.iter().map(|s| s.clone_box()).collect())
    }
}

impl PartialEq for Solvers {
    fn eq(&self, o: &Self) -> bool {
        self.0.len() == o.0.len()
            && self
                .0
                .iter()
                .zip(&o.0)
                .all(|(a, b)| a.name() == b.name() && a.save() == b.save())
    }
}

impl std::fmt::Debug for Solvers {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_map()
            .entries(self.0.iter().map(|s| (s.name(), s.save())))
            .finish()
    }
}

impl Serialize for Solvers {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut m = s.serialize_map(Some(self.0.len()))?;
        for v in &self.0 {
            m.serialize_entry(v.name(), &v.save())?;
        }
        m.end()
    }
}

impl<'de> Deserialize<'de> for Solvers {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        let m = serde_json::Map::<String, serde_json::Value>::deserialize(d)?;
        let mut v = Vec::new();
        for (name, state) in m {
            let kind = solver::kind(&name).ok_or_else(|| {
                D::Error::custom(format!(
                    "{}: no solver of that name; expected one of {}",
                    engine::model::printable(&name),
                    solver::names()
                ))
            })?;
            v.push(
                kind.load(state)
                    .map_err(|e| D::Error::custom(format!("{name}: {e}")))?,
            );
        }
        Ok(Self::new(v))
    }
}

impl SolverState {
    /// What the solver of `stage` has spent (nothing, when the campaign runs none).
    pub fn spent(&self, stage: Stage) -> Spent {
        self.solvers
            .by_stage(stage)
            .map_or_else(Spent::default, |s| s.spent())
    }

    /// What the tuned method (the search and its follower) has spent.
    pub fn tuned(&self) -> Spent {
        self.solvers
            .iter()
            .filter(|s| solver::kind(s.name()).is_some_and(|k| k.tuned()))
            .map(|s| s.spent())
            .fold(Spent::default(), |a, b| a + b)
    }

    /// Episodes the tuned method has spent.
    pub fn tuned_episodes(&self) -> u64 {
        self.tuned().episodes
    }

    /// Evaluations of the tuned method.
    pub fn tuned_evaluations(&self) -> u64 {
        self.tuned().evaluations
    }
}

/// The stage of `campaign`'s search: the solver `search.method` names (validated with the
/// campaign).
pub fn search_stage(campaign: &Campaign) -> Stage {
    Stage::named(&campaign.search.method).unwrap_or(Stage::CMA)
}

/// The stages of `campaign`, in order: its search (`search.method`), refinement when enabled,
/// random search when the report runs it, the selection and the held-out test.
pub fn stages(campaign: &Campaign) -> Vec<Stage> {
    let mut v = vec![search_stage(campaign)];
    if campaign.refine.enabled {
        v.push(Stage::REFINE);
    }
    if campaign.report.random_search {
        v.push(Stage::RANDOM);
    }
    v.extend([Stage::SELECT, Stage::TEST]);
    v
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

impl RunState {
    /// A fresh campaign on `model` (None: the built-in one).
    pub fn new(
        campaign: Campaign,
        model: Option<Model>,
        provenance: Provenance,
    ) -> Result<Self, OptimizerError> {
        campaign
            .validate()
            .map_err(|e| OptimizerError::Input(e.to_string()))?;
        let space = campaign
            .space()
            .map_err(|e| OptimizerError::Input(e.to_string()))?;
        let base = model.unwrap_or_default();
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
        // Ground the leg cannot reach means nothing: the check `simulate` makes.
        for (i, f) in campaign.scenarios.families.iter().enumerate() {
            let what = format!(
                "scenarios.families[{i}] ({}) at difficulty {}",
                f.kind.name(),
                f.difficulty[1]
            );
            for ground in f.hardest_grounds() {
                engine::inputs::terrain_fits_leg(&what, &ground, &base)
                    .map_err(|e| OptimizerError::Input(e.0))?;
            }
        }
        let order = stages(&campaign);
        let mut solvers = Vec::new();
        for stage in &order {
            if let Some(kind) = kind(stage.name()) {
                solvers.push(kind.start(&campaign, &space, &base)?);
            }
        }
        let base_gains = gain_table(&campaign.base_gains());
        Ok(Self {
            solver: SolverState {
                stage: order[0],
                solvers: Solvers::new(solvers),
            },
            config: RunConfig {
                campaign,
                model: StoredModel::new(base),
                provenance,
                base_gains: Some(base_gains),
                space: Derived::with(space),
                distribution: Derived::default(),
                reflexes: Derived::default(),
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
    /// [`RunConfig::model`] for a checkpoint that names none).
    pub fn base_model(&self) -> &Model {
        self.config.model.model()
    }

    /// The gain table the campaign's candidates start from (see [`RunConfig::base_gains`]).
    pub fn base_gains(&self) -> Gains {
        self.config.base_gains()
    }

    /// What the report calls the base table: "Table 1" when it is the paper's table (with the
    /// model's unstated gains), else "the base table" (a campaign's `[search.base]`).
    pub fn base_label(&self) -> &'static str {
        if self.base_gains() == Gains::default() {
            "Table 1"
        } else {
            "the base table"
        }
    }

    /// The search space (valid: checked when the state was made or loaded), built once.
    pub fn space(&self) -> &SearchSpace {
        self.config.space()
    }

    /// Checks a state read from a checkpoint hangs together (its stored model was parsed as it
    /// was read).
    pub fn check(&self) -> Result<(), String> {
        self.config.campaign.validate().map_err(|e| e.to_string())?;
        let n = self.space().dim();
        let order = stages(&self.config.campaign);
        if self.solver.stage != Stage::DONE && !order.contains(&self.solver.stage) {
            return Err(format!(
                "the campaign stands at stage {:?}, which it does not run",
                self.solver.stage.name()
            ));
        }
        // Every name the state holds is a stage this campaign runs, or a solver this process
        // has registered (a record's method, an event's stage, a pending batch's).
        let known_method = |m: Method| m == Method::TABLE1 || kind(m.name()).is_some();
        let known_stage = |s: Stage| s.is_final() || kind(s.name()).is_some();
        let unknown = |what: &str, name: &str| {
            format!(
                "{what} {:?}: no solver of that name in this process; expected one of {}",
                name,
                solver::names()
            )
        };
        if let Some(r) = self
            .archive
            .records
            .iter()
            .find(|r| !known_method(r.method))
        {
            return Err(unknown("a record's method", r.method.name()));
        }
        if let Some(c) = self
            .archive
            .candidates
            .iter()
            .find(|c| !known_method(c.method))
        {
            return Err(unknown("a candidate's method", c.method.name()));
        }
        if let Some(e) = self.archive.events.iter().find(|e| !known_stage(e.stage)) {
            return Err(unknown("an event's stage", e.stage.name()));
        }
        if let Some(w) = &self.pending
            && (w.stage != self.solver.stage || w.plan.stage != w.stage)
        {
            return Err(format!(
                "the pending batch is stage {:?}'s with a plan of {:?}, but the campaign stands \
                 at {:?}",
                w.stage.name(),
                w.plan.stage.name(),
                self.solver.stage.name()
            ));
        }
        for stage in order.iter().filter(|s| kind(s.name()).is_some()) {
            if self.solver.solvers.by_stage(*stage).is_none() {
                return Err(format!(
                    "the state has no {:?} solver, which the campaign runs",
                    stage.name()
                ));
            }
        }
        for s in self.solver.solvers.iter() {
            s.check(n)
                .map_err(|e| format!("the {} solver's state: {e}", s.name()))?;
        }
        if let Some(r) = self.archive.records.iter().find(|r| r.u.len() != n) {
            return Err(format!(
                "record {} of batch {} has {} coordinates; expected {n}",
                r.index,
                r.batch,
                r.u.len()
            ));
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
        self.solver.tuned_evaluations()
    }

    /// Episodes the tuned method (CMA-ES plus refinement) has spent.
    pub fn tuned_episodes(&self) -> u64 {
        self.solver.tuned_episodes()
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
                .filter(|r| solver::tuned(r.method) == tuned && r.method != Method::TABLE1)
                .min_by(|a, b| a.score.score.total_cmp(&b.score.score))
        };
        (best(true), best(false))
    }

    /// The stage after the current one ([`stages`]; done after the held-out test).
    fn next_stage(&self) -> Stage {
        let order = stages(&self.config.campaign);
        order
            .iter()
            .position(|s| *s == self.solver.stage)
            .and_then(|i| order.get(i + 1))
            .copied()
            .unwrap_or(Stage::DONE)
    }

    /// What the tuned stages before `stage` have reached and spent, and what every tuned stage
    /// offers the selection.
    fn search_so_far(&self, stage: Stage) -> SearchSoFar {
        let order = stages(&self.config.campaign);
        let at = order
            .iter()
            .position(|s| *s == stage)
            .unwrap_or(order.len());
        let mut so_far = SearchSoFar {
            tuned_episodes: self.solver.tuned_episodes(),
            ..SearchSoFar::default()
        };
        for (i, st) in order.iter().enumerate() {
            let Some(s) = self.solver.solvers.by_stage(*st) else {
                continue;
            };
            if !kind(st.name()).is_some_and(|k| k.tuned()) {
                continue;
            }
            let offers = s.offers();
            if i < at {
                so_far.before = so_far.before + s.spent();
                if let Some((_, u)) = offers.last() {
                    so_far.centre = Some(u.clone());
                }
            }
            so_far.offers.extend(offers);
        }
        so_far
    }

    /// What the stages share, for one ask or tell.
    fn context(&mut self) -> (Context<'_>, &mut SolverState) {
        let stage = self.solver.stage;
        let search = self.search_so_far(stage);
        (
            Context::new(&self.config, &mut self.archive, stage, search),
            &mut self.solver,
        )
    }

    /// Moves the campaign to the next stage: the one place a stage changes. The stage entered
    /// is told so ([`Solver::enter`]: refinement starts its trust region).
    fn finish_stage(&mut self) {
        let next = self.next_stage();
        self.solver.stage = next;
        let (cx, solver) = self.context();
        if let Some(s) = solver.solvers.by_stage_mut(next) {
            s.enter(&cx);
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

    /// The campaign's one driver loop: batch after batch on `runner` ([`Self::advance`]) until
    /// it is done, each followed by `each`, which stops the run early by returning false.
    /// Returns the batches run.
    pub fn drive(
        &mut self,
        runner: &mut Evaluator,
        mut each: impl FnMut(&RunState, &Progress) -> Result<bool, OptimizerError>,
    ) -> Result<u64, OptimizerError> {
        let mut batches = 0;
        while let Some(p) = self.advance(runner)? {
            batches += 1;
            if !each(self, &p)? {
                break;
            }
        }
        Ok(batches)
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
            let stage = self.solver.stage;
            if stage == Stage::DONE {
                return Ok(None);
            }
            let (mut cx, solver) = self.context();
            let asked = on_stage(solver, stage, |s| {
                Ok(s.ask(&mut cx)?.map(|a| (s.batch(), a)))
            })?;
            match asked {
                Some((batch, a)) => {
                    let w = self.work(batch, a);
                    self.pending = Some(w.clone());
                    return Ok(Some(w));
                }
                None => self.finish_stage(),
            }
        }
    }

    /// A batch of the current stage: `gains[c]` (with `model_values[c]` when model values are
    /// searched) on every scenario.
    fn work(&self, batch: u64, a: Asked<serde_json::Value>) -> WorkBatch {
        let c = &self.config.campaign;
        WorkBatch {
            stage: self.solver.stage,
            batch,
            gains: a.gains,
            model_values: a.model_values,
            model: self.config.model.clone(),
            scenarios: a.scenarios,
            duration_s: c.scenarios.duration_s,
            reflexes: self.config.reflexes(),
            knee_is_fall: c.scenarios.knee_is_fall,
            plan: Plan {
                stage: self.solver.stage,
                body: a.plan,
            },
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
        let (mut cx, solver) = self.context();
        for (count, what) in [
            (
                outcomes.iter().filter(|o| o.infeasible).count(),
                "ran on models that do not validate (a searched value with a scenario's \
                 randomisation unstable at sim.dt)",
            ),
            (
                outcomes.iter().filter(|o| o.silent).count(),
                "were not run: their candidate's CPG does not oscillate (quadcpg cpg)",
            ),
        ] {
            if count > 0 {
                let n = outcomes.len();
                cx.event(
                    work.batch,
                    format!("{count} of {n} episodes {what}: scored as failures"),
                );
            }
        }
        let plan = work.plan.clone();
        let flow = on_stage(solver, plan.stage, |s| {
            s.tell(&mut cx, &work, plan.body, &rows)
        })?;
        if flow == Flow::Finished {
            self.finish_stage();
        }
        self.pending = None;
        Ok(Progress {
            stage: work.stage,
            batch: work.batch,
            episodes: outcomes.len() as u64,
        })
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
        apply_model_values(self.base_model(), &c.model_values).ok()
    }

    /// The hash of the held-out test set.
    pub fn test_set_hash(&self) -> String {
        let c = &self.config.campaign;
        scenarios_hash(&self.config.distribution().sample(
            c.seed,
            Split::Test,
            0,
            c.report.test_episodes,
        ))
    }
}

/// Runs `f` on the solver of `stage`: a registered solver's state, or the selection or the
/// held-out test (which keep none).
fn on_stage<T>(
    solver: &mut SolverState,
    stage: Stage,
    f: impl FnOnce(&mut dyn AnySolver) -> Result<T, OptimizerError>,
) -> Result<T, OptimizerError> {
    if stage == Stage::SELECT {
        return f(&mut *solver::boxed("select", Selection));
    }
    if stage == Stage::TEST {
        return f(&mut *solver::boxed("test", HeldOut));
    }
    match solver.solvers.by_stage_mut(stage) {
        Some(s) => f(&mut **s),
        None => Err(OptimizerError::Internal(format!(
            "stage {} has no solver state",
            stage.name()
        ))),
    }
}
