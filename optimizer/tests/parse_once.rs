//! A campaign builds its search space from the bounds once, not once per batch (issue 39), and
//! likewise its scenario distribution and its reflex set: each is a value that travels with the
//! run. Alone in its test binary, because the
//! count it reads is the process's.

use engine::{CpuBackend, Model};
use optimizer::Evaluator;
use optimizer::campaign::Campaign;
use optimizer::checkpoint::{from_text, to_text};
mod common;
use optimizer::campaign::{distributions_built, reflex_sets_parsed};
use optimizer::run::RunState;
use optimizer::search::space::spaces_built;

use common::TINY;

#[test]
fn a_campaign_builds_its_search_space_distribution_and_reflex_set_once_not_once_per_batch() {
    let c = Campaign::from_toml(TINY).unwrap();
    let p = common::provenance(&c);
    let mut state = RunState::new(c, None, p).unwrap();
    let model = Model::default();
    let mut backend = CpuBackend::with_threads(1).unwrap();
    let mut runner = Evaluator::new(&mut backend, &model);
    let before = spaces_built();
    let (dist_before, reflex_before) = (distributions_built(), reflex_sets_parsed());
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
    assert!(state.solver.stage == optimizer::run::Stage::DONE);
    let built = spaces_built() - before;
    let dists = distributions_built() - dist_before;
    let reflexes = reflex_sets_parsed() - reflex_before;
    eprintln!(
        "{batches} batches, {built} search spaces built, {dists} distributions, {reflexes} \
         reflex sets parsed"
    );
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
    // The distribution: the first run's, then the read-back's validation and the one it keeps;
    // the reflex set: one per run state. Built per use instead, as before, these 14 batches
    // build 34 distributions and parse the reflexes 14 times.
    assert!(
        dists <= 3,
        "{dists} distributions built over {batches} batches"
    );
    assert!(
        reflexes <= 2,
        "{reflexes} reflex sets parsed over {batches} batches"
    );
}
