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
