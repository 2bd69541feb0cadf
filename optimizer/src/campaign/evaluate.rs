//! Running candidates on scenario sets through a [`Backend`]: every (candidate, scenario) pair is
//! one episode, and a whole population meets its scenario set in one batch.

use engine::state::FLAG_STOP_WHEN_DECIDED;
use engine::terrains::{Profile, TerrainSet};
use engine::{
    Backend, BatchRun, ControllerKind, EpisodeResult, EpisodeSetup, Gains, InstanceParams, Model,
    ModelConsts,
};

use crate::campaign::objective::Outcome;
use crate::campaign::scenario::Scenario;
use crate::error::OptimizerError;

/// Most episodes handed to the backend at once (bounds memory on big held-out sets).
pub const MAX_BATCH: usize = 1 << 16;

/// Evaluates candidates on scenario sets: a backend with the model it runs, and the counts of
/// what it ran.
pub struct Evaluator<'a> {
    /// The device.
    pub backend: &'a mut dyn Backend,
    /// The model's constants.
    pub consts: ModelConsts,
    /// Time step, s.
    pub dt: f64,
    /// Episodes run so far.
    pub episodes: u64,
    /// Episodes not run because their model (a candidate's searched values with a scenario's
    /// randomisation) does not validate; each is scored as [`Outcome::infeasible`].
    pub infeasible: u64,
    /// Episodes not run because their candidate's CPG does not oscillate; each is scored as
    /// [`Outcome::silent`].
    pub silent: u64,
    /// The model (what candidates without a model of their own, and domain randomisation,
    /// start from).
    pub model: Model,
    /// Instance flags set on every episode beside `FLAG_STOP_WHEN_DECIDED` (the campaign's
    /// `FLAG_KNEE_FALLS`, say).
    pub flags: u32,
    /// Steps taken by the episodes run so far (each stops when it falls or is decided).
    pub instance_steps: u64,
    /// s spent in the backend stepping them (the rest of a campaign's time is set-up, the
    /// solver, the checks and the files).
    pub stepping_s: f64,
}

impl<'a> Evaluator<'a> {
    /// An evaluator of `model` on `backend`.
    pub fn new(backend: &'a mut dyn Backend, model: &Model) -> Self {
        Self {
            backend,
            consts: ModelConsts::from_model(model),
            dt: f64::from(model.sim.dt),
            episodes: 0,
            infeasible: 0,
            silent: 0,
            model: model.clone(),
            flags: 0,
            instance_steps: 0,
            stepping_s: 0.0,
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
        let pairs: Vec<(usize, usize)> = (0..candidates.len())
            .flat_map(|c| (0..scenarios.len()).map(move |s| (c, s)))
            .collect();
        let flat =
            self.outcomes_of_pairs(candidates, models, scenarios, &pairs, duration_s, reflexes)?;
        let per = scenarios.len().max(1);
        Ok(flat.chunks(per).map(<[Outcome]>::to_vec).collect())
    }

    /// The outcomes of every candidate on every scenario: `result[c][s]`.
    pub fn outcomes(
        &mut self,
        candidates: &[Gains],
        scenarios: &[Scenario],
        duration_s: f64,
        reflexes: u32,
    ) -> Result<Vec<Vec<Outcome>>, OptimizerError> {
        self.outcomes_with_models(candidates, None, scenarios, duration_s, reflexes)
    }

    /// The outcomes of `(candidate, scenario)` pairs, in order: candidate `c` with `models[c]`
    /// (the evaluator's model when `models` is None), on scenario `s` with its domain-randomised
    /// variant of that model. Pairs that share a model run as one batch. An outcome depends on
    /// its pair only, not on which other pairs run beside it.
    pub fn outcomes_of_pairs(
        &mut self,
        candidates: &[Gains],
        models: Option<&[Model]>,
        scenarios: &[Scenario],
        pairs: &[(usize, usize)],
        duration_s: f64,
        reflexes: u32,
    ) -> Result<Vec<Outcome>, OptimizerError> {
        if let Some(&(c, s)) = pairs
            .iter()
            .find(|&&(c, s)| c >= candidates.len() || s >= scenarios.len())
        {
            return Err(OptimizerError::Input(format!(
                "pair ({c}, {s}) but {} candidates and {} scenarios",
                candidates.len(),
                scenarios.len()
            )));
        }
        if let Some(m) = models
            && m.len() != candidates.len()
        {
            return Err(OptimizerError::Input(format!(
                "{} models for {} candidates",
                m.len(),
                candidates.len()
            )));
        }
        let mut out: Vec<Option<Outcome>> = vec![None; pairs.len()];
        // A candidate whose CPG does not oscillate is not simulated (judged once per candidate).
        let mut oscillates: Vec<Option<bool>> = vec![None; candidates.len()];
        // Groups of pairs that share a model: the candidate's (or the evaluator's) and the
        // scenario's randomisation, in first-seen order.
        type Key<'s> = (Option<usize>, &'s [(engine::ModelValueId, f64)]);
        let mut groups: Vec<(Key, Vec<usize>)> = Vec::new();
        for (k, &(c, s)) in pairs.iter().enumerate() {
            if !*oscillates[c]
                .get_or_insert_with(|| engine::controller::cpg_oscillates(&candidates[c]))
            {
                out[k] = Some(Outcome::silent());
                self.silent += 1;
                continue;
            }
            let key = (models.map(|_| c), scenarios[s].model_scale.as_slice());
            match groups.iter_mut().find(|(g, _)| *g == key) {
                Some((_, v)) => v.push(k),
                None => groups.push((key, vec![k])),
            }
        }
        let mut prepared: Vec<Group> = Vec::with_capacity(groups.len());
        for ((cand, scale), ks) in groups {
            let consts = if cand.is_none() && scale.is_empty() {
                self.consts
            } else {
                let model = match (cand, models) {
                    (Some(c), Some(m)) => &m[c],
                    _ => &self.model,
                };
                let variant = scenarios[pairs[ks[0]].1].model_of(model);
                // A candidate's searched values and a scenario's randomisation, each inside its
                // bounds, can together make a model that the integrator cannot step (a contact
                // or end stop unstable at dt, for example). Such a design is not walkable, not
                // bad input: its episodes are failures that never moved, and the run goes on.
                if variant.validate().is_err() {
                    self.infeasible += ks.len() as u64;
                    for &k in &ks {
                        out[k] = Some(Outcome::infeasible());
                    }
                    continue;
                }
                ModelConsts::from_model(&variant)
            };
            let group: Vec<(usize, usize)> = ks.iter().map(|&k| pairs[k]).collect();
            prepared.push(Group::new(
                consts,
                candidates,
                scenarios,
                &group,
                ks,
                reflexes,
                FLAG_STOP_WHEN_DECIDED | self.flags,
            ));
        }
        // Every group's episodes in one call (the CPU backend runs the groups side by side), cut
        // into pieces of at most MAX_BATCH episodes.
        let pieces: Vec<(usize, std::ops::Range<usize>)> = prepared
            .iter()
            .enumerate()
            .flat_map(|(g, p)| {
                (0..p.setups.len())
                    .step_by(MAX_BATCH)
                    .map(move |a| (g, a..(a + MAX_BATCH).min(p.setups.len())))
            })
            .collect();
        let runs: Vec<BatchRun> = pieces
            .iter()
            .map(|(g, r)| BatchRun {
                model: &prepared[*g].consts,
                terrains: &prepared[*g].set,
                setups: &prepared[*g].setups[r.clone()],
                metrics: None,
            })
            .collect();
        let steps = self.steps(duration_s);
        let t0 = std::time::Instant::now();
        let results = self.backend.run_batches(&runs, steps)?;
        self.stepping_s += t0.elapsed().as_secs_f64();
        self.instance_steps += results
            .iter()
            .flatten()
            .map(|r| u64::from(r.state.steps))
            .sum::<u64>();
        if results.len() != runs.len() {
            return Err(OptimizerError::Internal(format!(
                "the {} backend returned {} batches for {}",
                self.backend.name(),
                results.len(),
                runs.len()
            )));
        }
        for ((g, range), rows) in pieces.iter().zip(results) {
            if rows.len() != range.len() {
                return Err(OptimizerError::Internal(format!(
                    "the {} backend returned {} results for {} episodes",
                    self.backend.name(),
                    rows.len(),
                    range.len()
                )));
            }
            let p = &prepared[*g];
            for (i, r) in range.clone().zip(rows) {
                out[p.ks[i]] = Some(p.outcome(i, &r, scenarios));
            }
            self.episodes += range.len() as u64;
        }
        Ok(out
            .into_iter()
            .map(|o| o.expect("every pair ran"))
            .collect())
    }
}

/// The pairs of one model, ready to run: that model's constants, the terrains of the scenarios
/// they use (an episode sees its own profile only), and one set-up per pair.
struct Group {
    consts: ModelConsts,
    /// The pairs' indices in the caller's list.
    ks: Vec<usize>,
    /// The used scenarios' indices, sorted; episode i runs terrain `terrain[i]` of `set`.
    used: Vec<usize>,
    terrain: Vec<usize>,
    profiles: Vec<Profile>,
    set: TerrainSet,
    setups: Vec<EpisodeSetup>,
}

impl Group {
    fn new(
        consts: ModelConsts,
        candidates: &[Gains],
        scenarios: &[Scenario],
        pairs: &[(usize, usize)],
        ks: Vec<usize>,
        reflexes: u32,
        flags: u32,
    ) -> Self {
        let mut used: Vec<usize> = pairs.iter().map(|&(_, s)| s).collect();
        used.sort_unstable();
        used.dedup();
        let profiles: Vec<Profile> = used.iter().map(|&s| scenarios[s].profile()).collect();
        let set = TerrainSet::pack(&profiles);
        let mut terrain = Vec::with_capacity(pairs.len());
        let mut setups = Vec::with_capacity(pairs.len());
        for &(c, s) in pairs {
            let t = used.binary_search(&s).expect("a used scenario");
            terrain.push(t);
            let params = InstanceParams {
                terrain: t as u32,
                controller: ControllerKind::Cpg as u32,
                // An episode stops once decided: it fell, or it stood `sim.success_hold` s
                // past the goal line.
                flags,
                reflexes,
            };
            let sc = &scenarios[s];
            let setup = EpisodeSetup::standing(
                &consts,
                &set,
                params,
                candidates[c],
                sc.start_x_m as f32,
                sc.phase as f32,
            );
            setups.push(setup.disturbed(sc.disturbance(&consts)));
        }
        Self {
            consts,
            ks,
            used,
            terrain,
            profiles,
            set,
            setups,
        }
    }

    /// The outcome of episode `i` of this group, from its result.
    fn outcome(&self, i: usize, r: &EpisodeResult, scenarios: &[Scenario]) -> Outcome {
        let t = self.terrain[i];
        let s = self.used[t];
        let e = r.episode(&self.consts);
        // Progress against this episode's own scenario's goal line.
        let goal = f64::from(self.profiles[t].goal_x) - scenarios[s].start_x_m;
        let progress = f64::from(e.distance_m) / goal.max(1e-6);
        let progress = if progress.is_finite() {
            progress.clamp(0.0, 1.0)
        } else {
            0.0
        };
        Outcome {
            success: e.success,
            crossed: e.crossed,
            fell: e.fell,
            t_cross_s: e.t_cross_s.map(f64::from),
            progress: if e.success { 1.0 } else { progress },
            speed_mps: f64::from(e.speed_mps),
            cost_of_transport: e.cost_of_transport.map(f64::from),
            infeasible: false,
            silent: false,
        }
    }
}
