//! What the optimiser's test binaries share.

use optimizer::campaign::Campaign;
use optimizer::provenance::Provenance;

/// A fixed provenance for campaign `c` (no git, fixed timestamps), so that runs compare.
pub fn provenance(c: &Campaign) -> Provenance {
    Provenance {
        version: "test".into(),
        git_revision: "unknown".into(),
        git_dirty: None,
        backend: "cpu".into(),
        adapter: "test".into(),
        master_seed: c.seed,
        scenario_hash: c.scenario_hash(),
        budget: "tiny".into(),
        objective: c.objective_line(),
        started_at: "2000-01-01T00:00:00Z".into(),
        finished_at: None,
        resumes: vec![],
    }
}

/// A tiny campaign: two gains and one schedule Δ, every stage (refinement, random search), a
/// few batches.
#[allow(dead_code)]
pub const TINY: &str = r#"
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
