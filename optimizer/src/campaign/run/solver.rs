//! Solvers behind one trait, after argmin: each is a type with its own state (serialised by
//! itself into the checkpoint), asked for its next batch and told that batch's outcomes, over a
//! [`Context`] that holds what the stages share. The search stages are chosen from a registry
//! ([`SolverKind`], [`register`]): a new solver is one file implementing [`Solver`] plus one line
//! naming it (in [`BUILTIN`], or a [`register`] call), and a campaign runs it with
//! `search.method = "<name>"`.

use std::any::Any;
use std::sync::{LazyLock, RwLock};

use engine::{Gains, Model};
use serde::Serialize;
use serde::de::DeserializeOwned;

use super::records::{Event, Method, Name, Stage};
use super::work::WorkBatch;
use super::{Archive, RunConfig};
use crate::campaign::file::Campaign;
use crate::campaign::objective::{Objective, Outcome};
use crate::campaign::scenario::{Distribution, Scenario};
use crate::error::OptimizerError;
use crate::search::rng::Split;
use crate::search::space::{ModelValues, SearchSpace};

/// A stage of the campaign: CMA-ES, refinement, random search, a registered solver, the
/// selection, the held-out test. Its state is the type itself, written into the checkpoint under
/// its stage's name.
pub trait Solver:
    Clone + std::fmt::Debug + Serialize + DeserializeOwned + Send + Sync + 'static
{
    /// What its tell needs beside the outcomes (in a pending batch's `plan`, under its name).
    type Plan: Serialize + DeserializeOwned;

    /// Its state when the campaign starts.
    fn start(cx: &Start<'_>) -> Result<Self, OptimizerError>;

    /// Its batch number: the key of its next scenario set (0 for a stage of one batch).
    fn batch(&self) -> u64;

    /// What it has spent so far.
    fn spent(&self) -> Spent {
        Spent::default()
    }

    /// Called once, when the campaign reaches this stage (refinement starts its trust region).
    fn enter(&mut self, _cx: &Context<'_>) {}

    /// Its next batch, or None when it has nothing left to run (the driver then moves on).
    fn ask(&mut self, cx: &mut Context<'_>) -> Result<Option<Asked<Self::Plan>>, OptimizerError>;

    /// Takes the outcomes of the batch it asked for (one row per candidate, in scenario order).
    fn tell(
        &mut self,
        cx: &mut Context<'_>,
        work: &WorkBatch,
        plan: Self::Plan,
        outcomes: &[Vec<Outcome>],
    ) -> Result<Flow, OptimizerError>;

    /// The points it offers the final selection beside its best-scored records, each with its
    /// label (CMA-ES's mean, the refined incumbent).
    fn offers(&self) -> Vec<(String, Vec<f64>)> {
        Vec::new()
    }

    /// Checks a state read from a checkpoint fits a search of `dim` coordinates.
    fn check(&self, _dim: usize) -> Result<(), String> {
        Ok(())
    }

    /// A few words for the progress line after one of its batches (may be empty).
    fn progress(&self) -> String {
        String::new()
    }
}

/// What a solver has spent.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct Spent {
    /// Batches run.
    pub batches: u64,
    /// Candidate evaluations.
    pub evaluations: u64,
    /// Episodes.
    pub episodes: u64,
}

impl std::ops::Add for Spent {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        Self {
            batches: self.batches + o.batches,
            evaluations: self.evaluations + o.evaluations,
            episodes: self.episodes + o.episodes,
        }
    }
}

/// What a solver starts from: the campaign, its search space and model.
pub struct Start<'a> {
    /// The campaign.
    pub campaign: &'a Campaign,
    /// Its search space.
    pub space: &'a SearchSpace,
    /// The base model.
    pub model: &'a Model,
}

/// What a stage asks for: candidates (gain tables, and model values when the campaign searches
/// any) on a scenario set, with its plan.
pub struct Asked<P> {
    /// The candidates' gain tables.
    pub gains: Vec<Gains>,
    /// Their model values (None when no model value is searched).
    pub model_values: Option<Vec<ModelValues>>,
    /// The scenarios each candidate runs.
    pub scenarios: Vec<Scenario>,
    /// What the stage's tell needs.
    pub plan: P,
}

/// Whether a stage goes on after a tell.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Flow {
    /// It has more to run (its next ask says whether it has).
    Continue,
    /// It is finished: the driver moves to the next stage.
    Finished,
}

/// A search stage's part in a campaign.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// Opens the tuned search (`search.method`): CMA-ES, or a registered solver.
    Search,
    /// Follows the tuned search, as part of it: the trust-region refinement.
    Follow,
    /// The baseline the tuned search must beat, at its episodes: random search.
    Baseline,
}

/// A registry entry: a solver's name and role, and how to make its state fresh or read it back.
#[derive(Clone, Copy)]
pub struct SolverKind {
    /// Its stage's name: in history.csv, the checkpoint, `search.method`.
    pub name: &'static str,
    /// What it does in a campaign.
    pub role: Role,
    /// What reports call it ("CMA-ES"; its name unless [`SolverKind::titled`] says otherwise).
    pub title: &'static str,
    start: fn(&Start<'_>) -> Result<Box<dyn AnySolver>, OptimizerError>,
    load: fn(serde_json::Value) -> Result<Box<dyn AnySolver>, serde_json::Error>,
}

impl SolverKind {
    /// The entry for solver `S`, named `name`.
    pub fn of<S: Solver>(name: &'static str, role: Role) -> Self {
        Self {
            name,
            role,
            title: name,
            start: |cx| {
                S::start(cx).map(|s| {
                    Box::new(Named {
                        name: "",
                        solver: s,
                    }) as _
                })
            },
            load: |v| {
                serde_json::from_value::<S>(v).map(|s| {
                    Box::new(Named {
                        name: "",
                        solver: s,
                    }) as _
                })
            },
        }
    }

    /// The same entry, called `title` in reports.
    pub fn titled(self, title: &'static str) -> Self {
        Self { title, ..self }
    }

    /// Whether its records are the tuned method's.
    pub fn tuned(&self) -> bool {
        matches!(self.role, Role::Search | Role::Follow)
    }

    /// A fresh state for a campaign.
    pub(crate) fn start(
        &self,
        campaign: &Campaign,
        space: &SearchSpace,
        model: &Model,
    ) -> Result<Box<dyn AnySolver>, OptimizerError> {
        (self.start)(&Start {
            campaign,
            space,
            model,
        })
        .map(|s| s.named(self.name))
    }

    /// A state read back from its checkpoint JSON.
    pub(crate) fn load(
        &self,
        value: serde_json::Value,
    ) -> Result<Box<dyn AnySolver>, serde_json::Error> {
        (self.load)(value).map(|s| s.named(self.name))
    }
}

/// The solvers every build knows, in the order `quadcpg` lists them.
pub const BUILTIN: &[fn() -> SolverKind] = &[
    || SolverKind::of::<super::CmaSearch>("cma", Role::Search).titled("CMA-ES"),
    || SolverKind::of::<super::Refinement>("refine", Role::Follow).titled("refinement"),
    || SolverKind::of::<super::RandomSearch>("random", Role::Baseline).titled("random search"),
];

/// The stages every campaign ends with, and the end (not solvers of the registry).
pub const FINAL_STAGES: [&str; 3] = ["select", "test", "done"];

static REGISTRY: LazyLock<RwLock<Vec<SolverKind>>> =
    LazyLock::new(|| RwLock::new(BUILTIN.iter().map(|k| k()).collect()));

/// Adds a solver to this process's registry, so that a campaign may name it in
/// `search.method` and a checkpoint of one may be read back. Refused when the name is taken (by
/// a solver, a final stage or `table1`) or is not a lower-case identifier.
pub fn register(kind: SolverKind) -> Result<(), String> {
    if Name::parse(kind.name).is_none() {
        return Err(format!(
            "solver name {:?}: expected a lower-case identifier (letters, digits and _) of at \
             most {} bytes",
            kind.name,
            Name::MAX
        ));
    }
    let mut r = REGISTRY
        .write()
        .expect("the registry's lock is never poisoned");
    if r.iter().any(|k| k.name == kind.name)
        || FINAL_STAGES.contains(&kind.name)
        || kind.name == "table1"
    {
        return Err(format!("solver name {:?} is taken", kind.name));
    }
    r.push(kind);
    Ok(())
}

/// The registry's entry named `name`.
pub fn kind(name: &str) -> Option<SolverKind> {
    REGISTRY
        .read()
        .expect("the registry's lock is never poisoned")
        .iter()
        .find(|k| k.name == name)
        .copied()
}

/// Whether `method`'s points are the tuned method's (a search solver's or its follower's).
pub fn tuned(method: Method) -> bool {
    kind(method.name()).is_some_and(|k| k.tuned())
}

/// Every registered solver, in registration order.
pub fn kinds() -> Vec<SolverKind> {
    REGISTRY
        .read()
        .expect("the registry's lock is never poisoned")
        .clone()
}

/// The registered names of `role`, comma-separated (for error messages).
pub fn names_of(role: Role) -> String {
    joined(kinds().iter().filter(|k| k.role == role))
}

/// Every registered name, comma-separated (for error messages).
pub fn names() -> String {
    joined(kinds().iter())
}

fn joined<'a>(kinds: impl Iterator<Item = &'a SolverKind>) -> String {
    kinds.map(|k| k.name).collect::<Vec<_>>().join(", ")
}

/// A solver's state behind the registry: [`Solver`] with its plan as JSON, so that a campaign
/// can hold and checkpoint solvers it does not know the types of.
pub trait AnySolver: Send + Sync {
    /// Its stage's name.
    fn name(&self) -> &'static str;
    /// [`Solver::batch`].
    fn batch(&self) -> u64;
    /// [`Solver::spent`].
    fn spent(&self) -> Spent;
    /// [`Solver::enter`].
    fn enter(&mut self, cx: &Context<'_>);
    /// [`Solver::ask`], the plan as JSON.
    fn ask(
        &mut self,
        cx: &mut Context<'_>,
    ) -> Result<Option<Asked<serde_json::Value>>, OptimizerError>;
    /// [`Solver::tell`], the plan as JSON.
    fn tell(
        &mut self,
        cx: &mut Context<'_>,
        work: &WorkBatch,
        plan: serde_json::Value,
        outcomes: &[Vec<Outcome>],
    ) -> Result<Flow, OptimizerError>;
    /// [`Solver::offers`].
    fn offers(&self) -> Vec<(String, Vec<f64>)>;
    /// [`Solver::check`].
    fn check(&self, dim: usize) -> Result<(), String>;
    /// [`Solver::progress`].
    fn progress(&self) -> String;
    /// Its state as the checkpoint writes it.
    fn save(&self) -> serde_json::Value;
    /// A copy.
    fn clone_box(&self) -> Box<dyn AnySolver>;
    /// The state itself (for a report that reads a known solver's fields).
    fn as_any(&self) -> &dyn Any;
    /// The same state under `name`.
    fn named(self: Box<Self>, name: &'static str) -> Box<dyn AnySolver>;
}

/// A solver's state with its stage's name.
#[derive(Clone)]
struct Named<S> {
    name: &'static str,
    solver: S,
}

/// `solver` behind [`AnySolver`], named `name`.
pub(crate) fn boxed<S: Solver>(name: &'static str, solver: S) -> Box<dyn AnySolver> {
    Box::new(Named { name, solver })
}

fn plan_error(name: &str, e: serde_json::Error) -> OptimizerError {
    OptimizerError::Input(format!("the pending batch's {name} plan: {e}"))
}

impl<S: Solver> AnySolver for Named<S> {
    fn name(&self) -> &'static str {
        self.name
    }
    fn batch(&self) -> u64 {
        self.solver.batch()
    }
    fn spent(&self) -> Spent {
        self.solver.spent()
    }
    fn enter(&mut self, cx: &Context<'_>) {
        self.solver.enter(cx);
    }
    fn ask(
        &mut self,
        cx: &mut Context<'_>,
    ) -> Result<Option<Asked<serde_json::Value>>, OptimizerError> {
        let Some(a) = self.solver.ask(cx)? else {
            return Ok(None);
        };
        let plan = serde_json::to_value(&a.plan)
            .map_err(|e| OptimizerError::Internal(format!("{} plan: {e}", self.name)))?;
        Ok(Some(Asked {
            gains: a.gains,
            model_values: a.model_values,
            scenarios: a.scenarios,
            plan,
        }))
    }
    fn tell(
        &mut self,
        cx: &mut Context<'_>,
        work: &WorkBatch,
        plan: serde_json::Value,
        outcomes: &[Vec<Outcome>],
    ) -> Result<Flow, OptimizerError> {
        let plan = serde_json::from_value(plan).map_err(|e| plan_error(self.name, e))?;
        self.solver.tell(cx, work, plan, outcomes)
    }
    fn offers(&self) -> Vec<(String, Vec<f64>)> {
        self.solver.offers()
    }
    fn check(&self, dim: usize) -> Result<(), String> {
        self.solver.check(dim)
    }
    fn progress(&self) -> String {
        self.solver.progress()
    }
    fn save(&self) -> serde_json::Value {
        serde_json::to_value(&self.solver).expect("a solver's state always serialises")
    }
    fn clone_box(&self) -> Box<dyn AnySolver> {
        Box::new(self.clone())
    }
    fn as_any(&self) -> &dyn Any {
        &self.solver
    }
    fn named(mut self: Box<Self>, name: &'static str) -> Box<dyn AnySolver> {
        self.name = name;
        self
    }
}

/// What the tuned search (the stages before the current one) has reached and spent, as the
/// stages after it read it: refinement starts from it and continues its numbering, random
/// search matches its episodes, the selection takes its candidates from it.
#[derive(Clone, Debug, Default)]
pub struct SearchSoFar {
    /// What the tuned stages before the current one spent.
    pub before: Spent,
    /// Episodes every tuned stage has spent.
    pub tuned_episodes: u64,
    /// The point the last tuned stage before this one stands at (CMA-ES's mean).
    pub centre: Option<Vec<f64>>,
    /// The points the tuned stages offer the selection, with their labels.
    pub offers: Vec<(String, Vec<f64>)>,
}

/// What the stages share: the campaign, its search space, the gain table candidates start from,
/// the archive they record into, and the tuned search's progress.
pub struct Context<'a> {
    /// The campaign.
    pub campaign: &'a Campaign,
    /// Its search space.
    pub space: &'a SearchSpace,
    /// Its scenario distribution.
    pub distribution: &'a Distribution,
    /// The gain table every candidate starts from.
    pub base_gains: Gains,
    /// What the campaign has recorded.
    pub archive: &'a mut Archive,
    /// The stage asking or told.
    pub stage: Stage,
    /// The tuned search's progress.
    pub search: SearchSoFar,
}

impl<'a> Context<'a> {
    pub(crate) fn new(
        config: &'a RunConfig,
        archive: &'a mut Archive,
        stage: Stage,
        search: SearchSoFar,
    ) -> Self {
        Self {
            campaign: &config.campaign,
            space: config.space(),
            distribution: config.distribution(),
            base_gains: config.base_gains(),
            archive,
            stage,
            search,
        }
    }

    /// The campaign's objective.
    pub fn objective(&self) -> Objective {
        self.campaign.objective()
    }

    /// The method this stage's records carry (its stage's name).
    pub fn method(&self) -> Method {
        Method::of_stage(self.stage)
    }

    /// Gain tables and, when model values are searched, each unit-box point's model values.
    pub fn points(&self, us: &[Vec<f64>]) -> (Vec<Gains>, Option<Vec<ModelValues>>) {
        let gains = us
            .iter()
            .map(|u| self.space.gains(&self.base_gains, u))
            .collect();
        let values = self
            .space
            .has_model()
            .then(|| us.iter().map(|u| self.space.model_values(u)).collect());
        (gains, values)
    }

    /// Search-set `batch` of the campaign's distribution, `n` scenarios.
    pub fn search_set(&self, batch: u64, n: usize) -> Vec<Scenario> {
        self.distribution
            .sample(self.campaign.seed, Split::Search, batch, n)
    }

    /// A set of `split` (the validation or the test set), `n` scenarios.
    pub fn set_of(&self, split: Split, n: usize) -> Vec<Scenario> {
        self.distribution.sample(self.campaign.seed, split, 0, n)
    }

    /// Notes an event of this stage.
    pub fn event(&mut self, batch: u64, message: String) {
        self.archive.events.push(Event {
            stage: self.stage,
            batch,
            message,
        });
    }
}
