//! A worker that receives its campaign's work batches as JSON (a Ray actor) parses the model's
//! TOML once, not once per batch (issue 39). Alone in its test binary, because the count it
//! reads is the process's.

use engine::CpuBackend;
use optimizer::campaign::Campaign;
use optimizer::run::{RunState, Stage, WorkBatch, models_parsed};
mod common;
use common::TINY;

#[test]
fn a_worker_parses_the_campaigns_model_once_not_once_per_batch() {
    let c = Campaign::from_toml(TINY).unwrap();
    let p = common::provenance(&c);
    let mut state = RunState::new(c, None, p).unwrap();
    let mut backend = CpuBackend::with_threads(1).unwrap();
    let before = models_parsed();
    let mut batches = 0;
    while let Some(work) = state.ask().unwrap() {
        // Across the process boundary and back, as the driver ships it to an actor.
        let text = serde_json::to_string(&work).unwrap();
        let shipped: WorkBatch = serde_json::from_str(&text).unwrap();
        assert_eq!(shipped, work, "the batch arrives as it left");
        let outcomes = shipped.run(&mut backend, 0..shipped.len()).unwrap();
        state.tell(outcomes).unwrap();
        batches += 1;
    }
    assert!(state.solver.stage == Stage::DONE);
    let parsed = models_parsed() - before;
    eprintln!("{batches} work batches shipped, {parsed} model texts parsed");
    assert!(
        batches >= 10,
        "enough batches to tell once from per batch: {batches}"
    );
    assert_eq!(
        parsed, 1,
        "{parsed} parses of one model over {batches} batches"
    );
}
