//! A campaign builds its search space from the bounds once, not once per batch (issue 39): the
//! space is parsed into a value that travels with the run. Alone in its test binary, because the
//! count it reads is the process's.

use engine::{CpuBackend, Model};
use optimizer::Evaluator;
use optimizer::campaign::Campaign;
use optimizer::checkpoint::{from_text, to_text};
mod common;
use optimizer::run::RunState;
use optimizer::search::space::spaces_built;

const TINY: &str = r#"
name = "tiny"
seed = 5

[search]
population = 4

[search.bounds]
k_tsr = [4.0, 12.0]
k_er = [0.0, 10.0]
"schedule.u0.pitch" = [-8.0, 8.0]

[budget]
evaluations = 24

[refine]
enabled = true
evaluations = 3
batch = 3

[scenarios]
per_generation = 2
duration_s = 0.5

[[scenarios.families]]
kind = "step"
difficulty = [0.1, 0.3]

[selection]
candidates = 2
scenarios = 2

[report]
test_episodes = 2
random_search = true
"#;

#[test]
fn a_campaign_builds_its_search_space_once_not_once_per_batch() {
    let c = Campaign::from_toml(TINY).unwrap();
    let p = common::provenance(&c);
    let mut state = RunState::new(c, None, p).unwrap();
    let model = Model::default();
    let mut backend = CpuBackend::with_threads(1).unwrap();
    let mut runner = Evaluator::new(&mut backend, &model);
    let before = spaces_built();
    let mut batches = 0;
    state
        .drive(&mut runner, |_, _| {
            batches += 1;
            Ok(batches < 4)
        })
        .unwrap();
    // Half way, through a checkpoint and back, as a resume does.
    let mut state = from_text(&to_text(&state)).unwrap();
    state
        .drive(&mut runner, |_, _| {
            batches += 1;
            Ok(true)
        })
        .unwrap();
    assert!(state.solver.stage == optimizer::run::Stage::Done);
    let built = spaces_built() - before;
    eprintln!("{batches} batches, {built} search spaces built");
    assert!(
        batches >= 10,
        "enough batches to tell once from per batch: {batches}"
    );
    // The checkpoint read back validates its campaign (one build) and builds the space it
    // keeps (one more); the batches build none.
    assert!(
        built <= 2,
        "{built} search spaces built over {batches} batches"
    );
}
