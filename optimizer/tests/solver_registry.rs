//! A new solver is one file plus one registry line: a (1+1)-ES, written here against the public
//! [`Solver`] trait alone, registered with one call, runs a whole campaign named by
//! `search.method`, resumes from any checkpoint to the uninterrupted end, and feeds the
//! selection and the held-out test like CMA-ES.

mod common;

use common::{TINY, provenance};
use engine::{CpuBackend, Model};
use optimizer::Evaluator;
use optimizer::campaign::Campaign;
use optimizer::checkpoint::{from_text, to_text};
use optimizer::objective::{Outcome, Score};
use optimizer::report::{best_toml, budget_line, history_csv, progress_line};
use optimizer::run::{
    Asked, Context, Flow, Method, Record, Role, RunState, Solver, SolverKind, Spent, Stage, Start,
    WorkBatch, register,
};
use optimizer::search::rng::{Purpose, Split, Stream};
use serde::{Deserialize, Serialize};

/// The (1+1)-ES with the one-fifth success rule: each batch runs the parent and one child on a
/// common scenario set; the child replaces the parent when it scores better, and σ grows on a
/// success and shrinks on a failure (stationary at a success rate of 1/5).
#[derive(Clone, Debug, Serialize, Deserialize)]
struct OnePlusOne {
    parent: Vec<f64>,
    sigma: f64,
    batches: u64,
    evaluations: u64,
    episodes: u64,
    successes: u64,
}

/// A batch's plan: the parent and its child.
#[derive(Serialize, Deserialize)]
struct Pair {
    points: [Vec<f64>; 2],
}

impl Solver for OnePlusOne {
    type Plan = Pair;

    fn start(cx: &Start<'_>) -> Result<Self, optimizer::OptimizerError> {
        Ok(Self {
            parent: vec![0.5; cx.space.dim()],
            sigma: cx.campaign.search.sigma0,
            batches: 0,
            evaluations: 0,
            episodes: 0,
            successes: 0,
        })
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

    fn ask(
        &mut self,
        cx: &mut Context<'_>,
    ) -> Result<Option<Asked<Pair>>, optimizer::OptimizerError> {
        let per = cx.campaign.scenarios.per_generation;
        if self.episodes + 2 * per as u64 > cx.campaign.cma_budget() {
            return Ok(None);
        }
        let mut rng = Stream::new(
            cx.campaign.seed,
            Split::Search,
            Purpose::Cma,
            self.batches,
            0,
        );
        let child: Vec<f64> = self
            .parent
            .iter()
            .map(|x| (x + self.sigma * rng.normal()).clamp(0.0, 1.0))
            .collect();
        let points = [self.parent.clone(), child];
        let (gains, model_values) = cx.points(&points);
        Ok(Some(Asked {
            gains,
            model_values,
            scenarios: cx.search_set(self.batches, per),
            plan: Pair { points },
        }))
    }

    fn tell(
        &mut self,
        cx: &mut Context<'_>,
        work: &WorkBatch,
        plan: Pair,
        outcomes: &[Vec<Outcome>],
    ) -> Result<Flow, optimizer::OptimizerError> {
        let objective = cx.objective();
        let scores: Vec<Score> = outcomes.iter().map(|o| objective.score(o)).collect();
        for (i, (u, s)) in plan.points.iter().zip(&scores).enumerate() {
            self.evaluations += 1;
            self.episodes += work.scenarios.len() as u64;
            cx.archive.records.push(Record {
                method: cx.method(),
                batch: work.batch,
                index: i as u32,
                evaluation: self.evaluations,
                u: u.clone(),
                values: cx.space.values(u),
                score: s.clone(),
                step: self.sigma,
                role: if i == 0 { "parent" } else { "child" }.into(),
            });
        }
        if scores[1].score < scores[0].score {
            self.parent = plan.points[1].clone();
            self.successes += 1;
            self.sigma *= (1.0f64 / 3.0).exp();
        } else {
            self.sigma *= (-1.0f64 / 12.0).exp();
        }
        self.batches += 1;
        Ok(Flow::Continue)
    }

    fn offers(&self) -> Vec<(String, Vec<f64>)> {
        vec![("(1+1) parent".into(), self.parent.clone())]
    }

    fn check(&self, dim: usize) -> Result<(), String> {
        if self.parent.len() == dim {
            Ok(())
        } else {
            Err(format!("a parent of {} coordinates", self.parent.len()))
        }
    }

    fn progress(&self) -> String {
        format!(" (σ {:.3}, {} successes)", self.sigma, self.successes)
    }
}

/// The registry line.
fn registered() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        register(SolverKind::of::<OnePlusOne>("one_plus_one", Role::Search)).unwrap();
    });
}

fn campaign() -> Campaign {
    registered();
    let text = TINY.replace("[search]\n", "[search]\nmethod = \"one_plus_one\"\n");
    Campaign::from_toml(&text).unwrap()
}

fn run(mut state: RunState, stop_after: Option<usize>) -> RunState {
    let model = Model::default();
    let mut backend = CpuBackend::with_threads(2).unwrap();
    let mut runner = Evaluator::new(&mut backend, &model);
    let mut batches = 0;
    state
        .drive(&mut runner, |_, _| {
            batches += 1;
            Ok(stop_after != Some(batches))
        })
        .unwrap();
    state
}

#[test]
fn a_registered_one_plus_one_es_runs_a_whole_campaign_and_resumes_exactly() {
    let c = campaign();
    let fresh = || RunState::new(c.clone(), None, provenance(&c)).unwrap();
    let whole = run(fresh(), None);
    assert_eq!(whole.solver.stage, Stage::DONE);
    // Its stages: the (1+1)-ES, refinement after it, random search at its episodes.
    let es = whole.solver.solvers.get::<OnePlusOne>().expect("its state");
    let spent = whole.solver.spent(Stage::named("one_plus_one").unwrap());
    assert_eq!(spent.episodes, es.episodes);
    assert!(es.batches >= 2, "{es:?}");
    assert_eq!(whole.solver.spent(Stage::CMA), Spent::default());
    assert!(
        whole
            .solver
            .solvers
            .get::<optimizer::run::CmaSearch>()
            .is_none()
    );
    // Its records carry its name; refinement continues its evaluation count and starts from its
    // best point; random search spent exactly the tuned method's episodes.
    let mine: Vec<&Record> = whole
        .archive
        .records
        .iter()
        .filter(|r| r.method.name() == "one_plus_one")
        .collect();
    assert_eq!(mine.len() as u64, es.evaluations);
    assert!(mine.iter().all(|r| optimizer::run::solver::tuned(r.method)));
    let refine: Vec<&Record> = whole
        .archive
        .records
        .iter()
        .filter(|r| r.method == Method::REFINE)
        .collect();
    assert!(!refine.is_empty());
    assert_eq!(refine[0].evaluation, es.evaluations + 1);
    assert_eq!(
        whole.solver.spent(Stage::RANDOM).episodes,
        whole.tuned_episodes()
    );
    assert_eq!(
        whole.tuned_episodes(),
        es.episodes + whole.solver.spent(Stage::REFINE).episodes
    );
    // The selection took its offer and its best points, and the tuned choice is one of them.
    let labels: Vec<&str> = whole
        .archive
        .candidates
        .iter()
        .map(|c| c.label.as_str())
        .collect();
    assert!(labels.contains(&"(1+1) parent"), "{labels:?}");
    let tuned = &whole.archive.candidates[whole.archive.tuned.unwrap()];
    assert_eq!(tuned.method.name(), "one_plus_one");
    assert!(whole.archive.tested.iter().any(|t| t.label == "tuned"));
    assert!(history_csv(&whole).contains("one_plus_one"));
    // The budget line names it, with what it spent.
    let line = budget_line(&whole);
    assert!(
        line.contains(&format!(
            "(one_plus_one {} episodes in {} candidate evaluations, refinement",
            es.episodes, es.evaluations
        )),
        "{line}"
    );
    // The checkpoint keeps its state under its name, and every stop resumes to the same end.
    let text = to_text(&whole);
    let json: serde_json::Value = serde_json::from_str(&text).unwrap();
    let own = &json["state"]["solvers"]["one_plus_one"];
    assert_eq!(own["parent"].as_array().map(Vec::len), Some(3), "{own}");
    assert_eq!(own["batches"], es.batches);
    for k in [1, 3] {
        let part = run(fresh(), Some(k));
        let resumed = run(from_text(&to_text(&part)).unwrap(), None);
        assert_eq!(resumed, whole, "stopped after batch {k}");
        assert_eq!(best_toml(&resumed), best_toml(&whole));
    }
}

#[test]
fn its_progress_line_says_what_the_solver_adds() {
    let c = campaign();
    let mut state = RunState::new(c.clone(), None, provenance(&c)).unwrap();
    let model = Model::default();
    let mut backend = CpuBackend::with_threads(2).unwrap();
    let mut runner = Evaluator::new(&mut backend, &model);
    let p = state.advance(&mut runner).unwrap().unwrap();
    let line = progress_line(&state, &p);
    assert!(
        line.starts_with("one_plus_one batch 0: episodes 4/") && line.contains("(σ "),
        "{line}"
    );
}

#[test]
fn a_method_no_solver_registers_is_refused_naming_the_field() {
    registered();
    let e = Campaign::from_toml("[search]\nmethod = \"nelder_mead\"\n").unwrap_err();
    let e = e.to_string();
    assert!(
        e.contains("search.method") && e.contains("nelder_mead") && e.contains("cma, one_plus_one"),
        "{e}"
    );
    // Refinement follows a search and random search is the baseline: neither opens one.
    let e = Campaign::from_toml("[search]\nmethod = \"refine\"\n").unwrap_err();
    assert!(e.to_string().contains("search.method"), "{e}");
}

#[test]
fn a_taken_or_malformed_name_is_refused_by_the_registry() {
    registered();
    for name in ["cma", "one_plus_one", "select", "table1", "Bad Name", ""] {
        let e = register(SolverKind::of::<OnePlusOne>(name, Role::Search)).unwrap_err();
        assert!(e.contains("solver name"), "{name}: {e}");
    }
}

#[test]
fn a_checkpoint_of_a_solver_this_process_does_not_know_is_refused_in_one_line() {
    let c = campaign();
    let state = RunState::new(c.clone(), None, provenance(&c)).unwrap();
    let text = to_text(&state).replace("one_plus_one", "two_plus_two");
    let e = from_text(&text).unwrap_err();
    assert!(
        e.contains("two_plus_two") && !e.contains('\n') && e.contains("expected"),
        "{e}"
    );
}
