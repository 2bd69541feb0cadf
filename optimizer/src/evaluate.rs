//! Running candidates on scenario sets through a [`Backend`]: every (candidate, scenario) pair is
//! one episode, and a whole population meets its scenario set in one batch.

use engine::state::FLAG_STOP_WHEN_DECIDED;
use engine::terrains::{Profile, TerrainSet};
use engine::{
    Backend, ControllerKind, Episode, EpisodeSetup, Gains, InstanceParams, Model, ModelConsts,
};

use crate::error::OptimizerError;
use crate::objective::Outcome;
use crate::scenario::Scenario;

/// Most episodes handed to the backend at once (bounds memory on big held-out sets).
pub const MAX_BATCH: usize = 1 << 16;

/// A backend with the model it runs.
pub struct Runner<'a> {
    /// The device.
    pub backend: &'a mut dyn Backend,
    /// The model's constants.
    pub consts: ModelConsts,
    /// Time step, s.
    pub dt: f64,
    /// Episodes run so far.
    pub episodes: u64,
    /// The model (what candidates without a model of their own, and domain randomisation,
    /// start from).
    pub model: Model,
}

impl<'a> Runner<'a> {
    /// A runner of `model` on `backend`.
    pub fn new(backend: &'a mut dyn Backend, model: &Model) -> Self {
        Self {
            backend,
            consts: ModelConsts::from_model(model),
            dt: f64::from(model.sim.dt),
            episodes: 0,
            model: model.clone(),
        }
    }

    /// Steps of a `duration_s` episode (at least one).
    pub fn steps(&self, duration_s: f64) -> u32 {
        engine::step::steps_in(duration_s, self.dt).clamp(1.0, f64::from(u32::MAX)) as u32
    }

    /// The outcomes of every candidate on every scenario, each candidate with its own model
    /// when `models` is given, and each scenario with its domain-randomised variant of that model
    /// (one batch per distinct model): `result[c][s]`.
    pub fn outcomes_with_models(
        &mut self,
        candidates: &[Gains],
        models: Option<&[Model]>,
        scenarios: &[Scenario],
        duration_s: f64,
        reflexes: u32,
    ) -> Result<Vec<Vec<Outcome>>, OptimizerError> {
        let randomised = scenarios.iter().any(|s| !s.model_scale.is_empty());
        if models.is_none() && !randomised {
            return self.outcomes(candidates, scenarios, duration_s, reflexes);
        }
        // Scenarios grouped by their model variant (in first-seen order).
        type Variant<'s> = &'s [(String, f64)];
        let mut groups: Vec<(Variant, Vec<usize>)> = Vec::new();
        for (j, s) in scenarios.iter().enumerate() {
            match groups
                .iter_mut()
                .find(|(k, _)| *k == s.model_scale.as_slice())
            {
                Some((_, v)) => v.push(j),
                None => groups.push((s.model_scale.as_slice(), vec![j])),
            }
        }
        let base_model = self.model.clone();
        // Candidates that share a model run together: each alone with its own model, or all on
        // the runner's.
        let batches: Vec<(&Model, Vec<usize>)> = match models {
            Some(m) => m.iter().enumerate().map(|(i, m)| (m, vec![i])).collect(),
            None => vec![(&base_model, (0..candidates.len()).collect())],
        };
        let mut out = vec![vec![None; scenarios.len()]; candidates.len()];
        for (model, idx) in batches {
            let gains: Vec<Gains> = idx.iter().map(|&c| candidates[c]).collect();
            for (_, js) in &groups {
                let subset: Vec<Scenario> = js.iter().map(|&j| scenarios[j].clone()).collect();
                let variant = subset[0].model_of(model).map_err(OptimizerError::Input)?;
                let consts = ModelConsts::from_model(&variant);
                let rows = self.outcomes_on(&consts, &gains, &subset, duration_s, reflexes)?;
                for (&ci, row) in idx.iter().zip(rows) {
                    for (&j, o) in js.iter().zip(row) {
                        out[ci][j] = Some(o);
                    }
                }
            }
        }
        Ok(out
            .into_iter()
            .map(|row| {
                row.into_iter()
                    .map(|o| o.expect("every pair ran"))
                    .collect()
            })
            .collect())
    }

    /// The outcomes of every candidate on every scenario: `result[c][s]`.
    pub fn outcomes(
        &mut self,
        candidates: &[Gains],
        scenarios: &[Scenario],
        duration_s: f64,
        reflexes: u32,
    ) -> Result<Vec<Vec<Outcome>>, OptimizerError> {
        let consts = self.consts;
        self.outcomes_on(&consts, candidates, scenarios, duration_s, reflexes)
    }

    /// [`Self::outcomes`] on the model of `consts`.
    fn outcomes_on(
        &mut self,
        consts: &ModelConsts,
        candidates: &[Gains],
        scenarios: &[Scenario],
        duration_s: f64,
        reflexes: u32,
    ) -> Result<Vec<Vec<Outcome>>, OptimizerError> {
        let profiles: Vec<Profile> = scenarios.iter().map(Scenario::profile).collect();
        let set = TerrainSet::pack(&profiles);
        let steps = self.steps(duration_s);
        let mut setups = Vec::with_capacity(candidates.len() * scenarios.len());
        for g in candidates {
            for (j, s) in scenarios.iter().enumerate() {
                let params = InstanceParams {
                    terrain: j as u32,
                    controller: ControllerKind::Cpg as u32,
                    // An episode stops once decided: it fell, or it stood `sim.success_hold` s
                    // past the goal line.
                    flags: FLAG_STOP_WHEN_DECIDED,
                    reflexes,
                };
                setups.push(EpisodeSetup::standing(
                    consts,
                    &set,
                    params,
                    *g,
                    s.start_x_m as f32,
                    s.phase as f32,
                ));
            }
        }
        let mut flat = Vec::with_capacity(setups.len());
        for chunk in setups.chunks(MAX_BATCH) {
            let results = self.backend.run(consts, &set, chunk, steps)?;
            if results.len() != chunk.len() {
                return Err(OptimizerError::Internal(format!(
                    "the {} backend returned {} results for {} episodes",
                    self.backend.name(),
                    results.len(),
                    chunk.len()
                )));
            }
            for (k, r) in results.iter().enumerate() {
                let j = (flat.len() + k) % scenarios.len().max(1);
                let e = Episode::from_metrics(consts, &r.state, &r.metrics);
                let goal = f64::from(profiles[j].goal_x) - scenarios[j].start_x_m;
                let progress = f64::from(e.distance_m) / goal.max(1e-6);
                let progress = if progress.is_finite() {
                    progress.clamp(0.0, 1.0)
                } else {
                    0.0
                };
                flat.push(Outcome {
                    success: e.success,
                    crossed: e.crossed,
                    fell: e.fell,
                    t_cross_s: e.t_cross_s.map(f64::from),
                    progress: if e.success { 1.0 } else { progress },
                    speed_mps: f64::from(e.speed_mps),
                    cost_of_transport: e.cost_of_transport.map(f64::from),
                });
            }
        }
        self.episodes += flat.len() as u64;
        let per = scenarios.len().max(1);
        Ok(flat.chunks(per).map(<[Outcome]>::to_vec).collect())
    }
}
