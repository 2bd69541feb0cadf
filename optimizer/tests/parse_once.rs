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

use common::TINY;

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
