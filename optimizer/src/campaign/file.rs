//! Campaign files (TOML): what to search, on which scenarios, with which budget. Every table
//! refuses unknown fields, every field has a default (the embedded default campaign's value),
//! and every error names its field.

mod sections;

use engine::controller::parse_reflexes;
use serde::{Deserialize, Serialize};

use crate::campaign::curriculum::CurriculumConfig;
use crate::campaign::objective::Objective;
use crate::campaign::scenario::fnv1a_hex;
use crate::error::FieldError;
use crate::search::space::SearchSpace;

#[cfg(test)]
pub(crate) use sections::family;
pub use sections::{
    BudgetConfig, DEFAULT_EPISODES, EnvelopeConfig, NoiseConfig, ObjectiveConfig, RefineConfig,
    ReportConfig, ScenarioConfig, SearchConfig, SelectionConfig, StartPoint, distributions_built,
};

/// Reflex sets parsed by [`Campaign::reflex_bits`] in this process.
static REFLEX_SETS_PARSED: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

/// How many reflex sets [`Campaign::reflex_bits`] has parsed in this process (a test counts
/// them: a run parses its set once, [`crate::campaign::run::RunConfig::reflexes`]).
pub fn reflex_sets_parsed() -> usize {
    REFLEX_SETS_PARSED.load(std::sync::atomic::Ordering::Relaxed)
}

/// The embedded default campaign (what `quadcpg optimize` runs with no file): the first preset.
pub const DEFAULT_CAMPAIGN: &str = crate::campaign::presets::PRESETS[0].text;

/// A campaign.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Campaign {
    /// A name for reports.
    pub name: String,
    /// Master seed: every random stream is derived from it.
    pub seed: u64,
    /// What to search.
    pub search: SearchConfig,
    /// How much.
    pub budget: BudgetConfig,
    /// The noise treatment of the ranking.
    pub noise: NoiseConfig,
    /// Local refinement.
    pub refine: RefineConfig,
    /// What to minimise.
    pub objective: ObjectiveConfig,
    /// On what.
    pub scenarios: ScenarioConfig,
    /// The final choice.
    pub selection: SelectionConfig,
    /// The report.
    pub report: ReportConfig,
    /// The search's curriculum over each family's difficulty (off unless given).
    #[serde(skip_serializing_if = "CurriculumConfig::is_default")]
    pub curriculum: CurriculumConfig,
}

impl Default for Campaign {
    fn default() -> Self {
        Self {
            name: "default".into(),
            seed: 1,
            search: SearchConfig::default(),
            budget: BudgetConfig::default(),
            noise: NoiseConfig::default(),
            refine: RefineConfig::default(),
            objective: ObjectiveConfig::default(),
            scenarios: ScenarioConfig::default(),
            selection: SelectionConfig::default(),
            report: ReportConfig::default(),
            curriculum: CurriculumConfig::default(),
        }
    }
}

fn positive(field: &str, v: f64, what: &str) -> Result<(), FieldError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(FieldError::new(
            field,
            format!("{v}: expected a finite number > 0 ({what})"),
        ))
    }
}

impl Campaign {
    /// The campaign file `path` given as `what`, read and validated; an error names the file
    /// and the field.
    pub fn load(what: &str, path: &std::path::Path) -> Result<Self, engine::inputs::BadInput> {
        let text = engine::inputs::read_file(what, path)?;
        Self::from_toml(&text)
            .map_err(|e| engine::inputs::BadInput(format!("{}: {e}", path.display())))
    }

    /// Campaign TOML text given as `what`, validated; an error names `what` and the field.
    pub fn from_text(what: &str, text: &str) -> Result<Self, engine::inputs::BadInput> {
        Self::from_toml(text).map_err(|e| engine::inputs::BadInput(format!("{what}: {e}")))
    }

    /// Parses and validates campaign TOML.
    pub fn from_toml(text: &str) -> Result<Self, FieldError> {
        let de = toml::Deserializer::parse(text).map_err(|e| {
            let at = e
                .span()
                .map(|s| {
                    let line = text.as_bytes()[..s.start.min(text.len())]
                        .iter()
                        .filter(|&&b| b == b'\n')
                        .count()
                        + 1;
                    format!("line {line}")
                })
                .unwrap_or_else(|| "toml".into());
            FieldError::new(&at, e.message().to_string())
        })?;
        let c: Campaign = serde_path_to_error::deserialize(de).map_err(|e| {
            let path = engine::model::printable(&e.path().to_string());
            let path = if path.is_empty() || path == "." {
                "campaign".to_string()
            } else {
                path
            };
            let mut msg = e.inner().message().to_string();
            if path.starts_with("search.bounds.model") && msg.contains("map") {
                msg.push_str(
                    "; a model value's name has dots, so quote it: \"model.hip_motor.damping\" = [0.2, 0.4]",
                );
            }
            FieldError::new(&path, msg)
        })?;
        let mut c = c;
        c.resolve_budget()?;
        c.validate()?;
        Ok(c)
    }

    /// Turns a budget given in candidate evaluations into episodes (the resolved form).
    fn resolve_budget(&mut self) -> Result<(), FieldError> {
        match (self.budget.episodes, self.budget.evaluations) {
            (Some(_), Some(_)) => Err(FieldError::new(
                "budget.evaluations",
                "given beside budget.episodes; expected one of the two (episodes, or candidate \
                 evaluations of scenarios.per_generation episodes each)",
            )),
            (None, Some(0)) => Err(FieldError::new(
                "budget.evaluations",
                "0: a zero budget; expected at least one generation of evaluations",
            )),
            (None, Some(e)) => {
                self.budget.episodes = Some(e.saturating_mul(self.scenarios.per_generation as u64));
                self.budget.evaluations = None;
                Ok(())
            }
            (None, None) => {
                self.budget.episodes = Some(DEFAULT_EPISODES);
                Ok(())
            }
            (Some(_), None) => Ok(()),
        }
    }

    /// The search budget in episodes.
    pub fn search_episodes(&self) -> u64 {
        self.budget
            .episodes
            .or_else(|| {
                self.budget
                    .evaluations
                    .map(|e| e.saturating_mul(self.scenarios.per_generation as u64))
            })
            .unwrap_or(DEFAULT_EPISODES)
    }

    /// The table every candidate starts from: `[search.base]`, or Table 1.
    pub fn base_gains(&self) -> engine::Gains {
        self.search.base.unwrap_or_default()
    }

    /// The resolved campaign as TOML (every field, defaults filled in).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a campaign always serialises")
    }

    /// Checks every field's value; the error names the field.
    pub fn validate(&self) -> Result<(), FieldError> {
        if self.name.chars().count() > 100 || self.name.chars().any(char::is_control) {
            return Err(FieldError::new(
                "name",
                "expected one line of at most 100 characters",
            ));
        }
        let s = &self.search;
        let role = crate::campaign::run::kind(&s.method).map(|k| k.role);
        if role != Some(crate::campaign::run::Role::Search) {
            return Err(FieldError::new(
                "search.method",
                format!(
                    "{:?}: expected a solver that opens a search ({})",
                    engine::model::printable(&s.method),
                    crate::campaign::run::solver::names_of(crate::campaign::run::Role::Search)
                ),
            ));
        }
        let space = self.space()?;
        if let Some(base) = &s.base {
            base.validate()
                .map_err(|e| FieldError::new(&format!("search.base.{}", e.field), e.message))?;
        }
        positive("search.sigma0", s.sigma0, "fraction of each range")?;
        if s.sigma0 > 1.0 {
            return Err(FieldError::new(
                "search.sigma0",
                format!(
                    "{}: expected at most 1 (a fraction of each range)",
                    s.sigma0
                ),
            ));
        }
        if s.population == 1 || s.population > 4096 {
            return Err(FieldError::new(
                "search.population",
                format!("{}: expected 0 (default) or 2 to 4096", s.population),
            ));
        }
        if s.max_restarts > 20 {
            return Err(FieldError::new(
                "search.max_restarts",
                format!("{}: expected at most 20", s.max_restarts),
            ));
        }
        parse_reflexes(&s.reflexes).map_err(|m| FieldError::new("search.reflexes", m))?;
        let lambda = self.population(space.dim());
        let per = self.scenarios.per_generation as u64;
        let episodes = self.search_episodes();
        let field = if self.budget.evaluations.is_some() && self.budget.episodes.is_none() {
            "budget.evaluations"
        } else {
            "budget.episodes"
        };
        if episodes == 0 {
            return Err(FieldError::new(
                field,
                "0: a zero budget; expected at least one generation of episodes",
            ));
        }
        if episodes > 1_000_000_000 {
            return Err(FieldError::new(
                field,
                format!("{episodes} episodes: expected at most 1000000000"),
            ));
        }
        let cma_budget = self.cma_budget();
        // Saturating: a checkpoint's JSON can hold a per_generation near u64::MAX.
        if cma_budget < (lambda as u64).saturating_mul(per) {
            return Err(FieldError::new(
                field,
                format!(
                    "{episodes} episodes leave {cma_budget} to CMA-ES (after {} for refinement), \
                     less than one generation of {lambda} candidates x {per} scenarios",
                    self.refine_budget()
                ),
            ));
        }
        let nz = &self.noise;
        if nz.max_per_generation < self.scenarios.per_generation || nz.max_per_generation > 100_000
        {
            return Err(FieldError::new(
                "noise.max_per_generation",
                format!(
                    "{}: expected scenarios.per_generation ({per}) to 100000",
                    nz.max_per_generation
                ),
            ));
        }
        if !(nz.low.is_finite()
            && nz.high.is_finite()
            && -1.0 <= nz.low
            && nz.low <= nz.high
            && nz.high <= 1.0)
        {
            return Err(FieldError::new(
                "noise.low",
                format!(
                    "low = {}, high = {}: expected rank correlations with -1 <= low <= high <= 1",
                    nz.low, nz.high
                ),
            ));
        }
        if !(nz.factor.is_finite() && nz.factor > 1.0 && nz.factor <= 10.0) {
            return Err(FieldError::new(
                "noise.factor",
                format!("{}: expected a factor in (1, 10]", nz.factor),
            ));
        }
        let r = &self.refine;
        if r.enabled {
            if r.batch < 2 || r.batch > 4096 {
                return Err(FieldError::new(
                    "refine.batch",
                    format!("{}: expected 2 to 4096 points per iteration", r.batch),
                ));
            }
            if r.evaluations < r.batch as u64 {
                return Err(FieldError::new(
                    "refine.evaluations",
                    format!(
                        "{}: expected at least one batch of refine.batch = {}",
                        r.evaluations, r.batch
                    ),
                ));
            }
            if r.evaluations.saturating_mul(per) >= episodes {
                return Err(FieldError::new(
                    "refine.evaluations",
                    format!(
                        "{} evaluations x {per} scenarios: expected fewer episodes than the \
                         budget's {episodes}",
                        r.evaluations
                    ),
                ));
            }
            positive("refine.radius", r.radius, "unit-box radius")?;
            positive("refine.min_radius", r.min_radius, "unit-box radius")?;
            positive("refine.max_radius", r.max_radius, "unit-box radius")?;
            if !(r.min_radius <= r.radius && r.radius <= r.max_radius) {
                return Err(FieldError::new(
                    "refine.radius",
                    format!(
                        "{}: expected min_radius ({}) <= radius <= max_radius ({})",
                        r.radius, r.min_radius, r.max_radius
                    ),
                ));
            }
        } else {
            // Unused, but kept in the checkpoint, whose JSON cannot hold a NaN or an infinity.
            for (field, v) in [
                ("refine.radius", r.radius),
                ("refine.min_radius", r.min_radius),
                ("refine.max_radius", r.max_radius),
            ] {
                if !v.is_finite() {
                    return Err(FieldError::new(
                        field,
                        format!(
                            "{v}: expected a finite number (unused while refine.enabled = false, \
                             but kept in the checkpoint)"
                        ),
                    ));
                }
            }
        }
        let o = &self.objective;
        if !(o.cvar_alpha.is_finite() && o.cvar_alpha > 0.0 && o.cvar_alpha <= 1.0) {
            return Err(FieldError::new(
                "objective.cvar_alpha",
                format!("{}: expected a fraction in (0, 1]", o.cvar_alpha),
            ));
        }
        positive("objective.cot_cap", o.cot_cap, "J/(N·m)")?;
        let sc = &self.scenarios;
        if sc.per_generation == 0 || sc.per_generation > 100_000 {
            return Err(FieldError::new(
                "scenarios.per_generation",
                format!("{}: expected 1 to 100000 scenarios", sc.per_generation),
            ));
        }
        positive("scenarios.duration_s", sc.duration_s, "s")?;
        if sc.duration_s > 600.0 {
            return Err(FieldError::new(
                "scenarios.duration_s",
                format!("{}: expected at most 600 s", sc.duration_s),
            ));
        }
        sc.distribution().validate("scenarios")?;
        self.curriculum.validate()?;
        let sel = &self.selection;
        if sel.candidates == 0 || sel.candidates > 64 {
            return Err(FieldError::new(
                "selection.candidates",
                format!("{}: expected 1 to 64", sel.candidates),
            ));
        }
        if sel.scenarios == 0 || sel.scenarios > 100_000 {
            return Err(FieldError::new(
                "selection.scenarios",
                format!("{}: expected 1 to 100000", sel.scenarios),
            ));
        }
        if let Some(e) = &self.report.envelope {
            if !(1..=4096).contains(&e.starts) {
                return Err(FieldError::new(
                    "report.envelope.starts",
                    format!("{}: expected 1 to 4096 starts per point", e.starts),
                ));
            }
            if !(2..=64).contains(&e.points) {
                return Err(FieldError::new(
                    "report.envelope.points",
                    format!("{}: expected 2 to 64 points per family", e.points),
                ));
            }
            positive("report.envelope.duration_s", e.duration_s, "s")?;
            if e.duration_s > 600.0 {
                return Err(FieldError::new(
                    "report.envelope.duration_s",
                    format!("{}: expected at most 600 s", e.duration_s),
                ));
            }
        }
        if self.report.test_episodes > 1_000_000 {
            return Err(FieldError::new(
                "report.test_episodes",
                format!("{}: expected at most 1000000", self.report.test_episodes),
            ));
        }
        Ok(())
    }

    /// The search space.
    pub fn space(&self) -> Result<SearchSpace, FieldError> {
        let pairs: Vec<(String, [f64; 2])> = self
            .search
            .bounds
            .iter()
            .map(|(k, v)| (k.clone(), *v))
            .collect();
        // A key with a control character in it (a quoted "a\nb") is named escaped, on one line.
        SearchSpace::new("search.bounds", &pairs).map_err(|e| FieldError {
            field: engine::model::printable(&e.field),
            message: e.message,
        })
    }

    /// CMA-ES's population in dimension `n`.
    pub fn population(&self, n: usize) -> usize {
        if self.search.population > 0 {
            self.search.population
        } else {
            4 + (3.0 * (n.max(1) as f64).ln()).floor() as usize
        }
    }

    /// Episodes given to refinement (its evaluations of `scenarios.per_generation` each).
    pub fn refine_budget(&self) -> u64 {
        if self.refine.enabled {
            self.refine
                .evaluations
                .saturating_mul(self.scenarios.per_generation as u64)
        } else {
            0
        }
    }

    /// Episodes given to CMA-ES.
    pub fn cma_budget(&self) -> u64 {
        self.search_episodes().saturating_sub(self.refine_budget())
    }

    /// The objective.
    pub fn objective(&self) -> Objective {
        Objective {
            loss: self.objective.loss,
            cvar_alpha: self.objective.cvar_alpha,
            horizon_s: self.scenarios.duration_s,
            cot_cap: self.objective.cot_cap,
        }
    }

    /// Reflex bits (a run parses them once: [`crate::campaign::run::RunConfig::reflexes`]).
    pub fn reflex_bits(&self) -> u32 {
        REFLEX_SETS_PARSED.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        parse_reflexes(&self.search.reflexes).unwrap_or(engine::controller::REFLEX_ALL)
    }

    /// The hash that identifies every scenario set of the campaign: its master seed, scenario
    /// distribution, set sizes and duration.
    pub fn scenario_hash(&self) -> String {
        let mut key = serde_json::json!({
            "seed": self.seed,
            "scenarios": self.scenarios,
            "selection_scenarios": self.selection.scenarios,
            "test_episodes": self.report.test_episodes,
        });
        // The curriculum moves the search's sets; a campaign without one hashes as before it.
        if !self.curriculum.is_default() {
            key["curriculum"] = serde_json::json!(self.curriculum);
        }
        fnv1a_hex(key.to_string().as_bytes())
    }

    /// One line describing the objective.
    pub fn objective_line(&self) -> String {
        format!(
            "maximise the success rate (crossed, still standing 2 s later); ties broken by CVaR_{} of the {} loss",
            self.objective.cvar_alpha,
            self.objective.loss.name()
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_budget_in_evaluations_resolves_to_episodes() {
        let c = Campaign::from_toml("[budget]\nevaluations = 30\n[scenarios]\nper_generation = 8\n[[scenarios.families]]\nkind = \"flat\"\n").unwrap();
        assert_eq!(c.budget.episodes, Some(240));
        assert_eq!(c.budget.evaluations, None);
        assert_eq!(c.search_episodes(), 240);
        assert_eq!(Campaign::from_toml(&c.to_toml()).unwrap(), c);
    }

    #[test]
    fn a_base_table_holds_what_the_search_leaves_and_is_where_table1_starts() {
        let text = "[search]\nstart = \"table1\"\n[search.bounds]\n\
                    \"blend.0.gate.stumble\" = [-4.0, 4.0]\n\
                    [search.base]\nk_tsr = 12.0\n[search.base.blend.0]\n\
                    gate = { stumble = 1.0 }\nshift = { u0 = 2.0 }\n";
        let c = Campaign::from_toml(text).unwrap();
        let base = c.base_gains();
        assert_eq!(base.k_tsr, 12.0);
        let space = c.space().unwrap();
        let g = space.gains(&base, &[0.25]);
        assert_eq!(
            g.blend.gate(
                0,
                engine::schedule::GateInput::Signal(engine::senses::SignalId::Stumble)
            ),
            -2.0
        );
        assert_eq!(
            g.blend.shift(0, engine::GainId::u0),
            2.0,
            "the base's shift kept"
        );
        assert_eq!(g.k_tsr, 12.0, "an unsearched gain is the base's");
        assert_eq!(space.unit_of(&base, &engine::Model::default()), [0.625]);
        let back = Campaign::from_toml(&c.to_toml()).unwrap();
        assert_eq!(back.base_gains(), base, "written and read back");
        assert_eq!(
            Campaign::from_toml("").unwrap().base_gains(),
            engine::Gains::default()
        );
        let e = Campaign::from_toml("[search.base.blend.0]\ngate = { bias = 20.0 }\n").unwrap_err();
        assert_eq!(e.field, "search.base.blend.0.gate.bias");
        let e = Campaign::from_toml("[search.base]\nk_tsr = 99.0\n").unwrap_err();
        assert_eq!(e.field, "search.base.k_tsr");
    }

    #[test]
    fn errors_name_the_field() {
        let field = |t: &str| Campaign::from_toml(t).unwrap_err().field;
        assert_eq!(field("[budget]\nevalutions = 3\n"), "budget.evalutions");
        assert_eq!(field("[budget]\nevaluations = 0\n"), "budget.evaluations");
        assert_eq!(field("[budget]\nepisodes = 0\n"), "budget.episodes");
        assert_eq!(
            field("[budget]\nepisodes = 900\nevaluations = 3\n"),
            "budget.evaluations"
        );
        assert_eq!(field("[noise]\nfactor = 1.0\n"), "noise.factor");
        assert_eq!(
            field("[noise]\nmax_per_generation = 2\n"),
            "noise.max_per_generation"
        );
        assert_eq!(
            field("[search.bounds]\nk_tsr = [20.0, 2.0]\n"),
            "search.bounds.k_tsr"
        );
        assert_eq!(
            field("[search.bounds]\nk_tsr = [nan, 2.0]\n"),
            "search.bounds.k_tsr"
        );
        assert_eq!(
            field("[search.bounds]\nk_nope = [0.0, 2.0]\n"),
            "search.bounds.k_nope"
        );
        assert_eq!(field("seed = -1\n"), "seed");
        assert_eq!(
            field("[[scenarios.families]]\nkind = \"lava\"\n"),
            "scenarios.families[0].kind"
        );
        assert_eq!(
            field("[report.envelope]\nstarts = 0\n"),
            "report.envelope.starts"
        );
        assert_eq!(
            field("[report.envelope]\nduration_s = -1.0\n"),
            "report.envelope.duration_s"
        );
        assert_eq!(field("[curriculum]\nlevels = 0\n"), "curriculum.levels");
        assert_eq!(field("[curriculum]\nlevel = 3\n"), "curriculum.level");
        assert_eq!(
            field("[[scenarios.families]]\nkind = \"step\"\ndifficulty = [0.0, 2.5]\n"),
            "scenarios.families[0].difficulty"
        );
        assert_eq!(
            field("[scenarios]\nknee_is_fall = 1\n"),
            "scenarios.knee_is_fall"
        );
    }
}
