//! The objective: robustness first — the success rate over a scenario set (an episode succeeds
//! when it crosses the goal line and is still standing `sim.success_hold` s later) — tie-broken by the
//! CVaR (the mean of the worst `α` fraction) of a per-episode loss, time to cross or cost of
//! transport. Both losses are always computed and reported; the campaign chooses which one
//! breaks ties.
//!
//! An episode that does not cross gets a loss above every crossing episode's, growing with the
//! distance it had left: time `T (2 − progress)` for a horizon `T`, cost of transport
//! `cap (2 − progress)`, where progress is the fraction of the way to the goal line (in
//! [0, 1]). The scalar that the optimisers minimise is
//! `score = (1 − success rate) + CVaR_norm / (S + 1)` with the CVaR normalised into [0, 1] and
//! S scenarios: since success rates differ by multiples of 1/S, a higher success rate always
//! wins, and the CVaR decides between equal rates.

use serde::{Deserialize, Serialize};

/// Which loss breaks ties.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LossKind {
    /// Time to cross, s.
    Time,
    /// Cost of transport, J/(N·m).
    Cot,
}

impl LossKind {
    /// The name as campaign files write it.
    pub fn name(self) -> &'static str {
        match self {
            Self::Time => "time",
            Self::Cot => "cot",
        }
    }
}

/// One episode's outcome, as the objective needs it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Outcome {
    /// Succeeded: reached the goal line without falling and was still standing `sim.success_hold`
    /// s later (the engine's `STATUS_STOOD`).
    pub success: bool,
    /// Reached the goal line without falling (it may have fallen afterwards).
    pub crossed: bool,
    /// Fell.
    pub fell: bool,
    /// s, time the goal line was reached.
    pub t_cross_s: Option<f64>,
    /// Fraction of the way to the goal line covered, [0, 1].
    pub progress: f64,
    /// m/s.
    pub speed_mps: f64,
    /// J/(N·m), if the robot moved forward.
    pub cost_of_transport: Option<f64>,
    /// The episode did not run: its model (a candidate's searched values with its scenario's
    /// randomisation) does not validate; see [`Outcome::infeasible`].
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub infeasible: bool,
    /// The episode did not run: its candidate's CPG does not oscillate
    /// ([`engine::controller::cpg_oscillates`]); see [`Outcome::silent`].
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub silent: bool,
}

impl Outcome {
    /// The outcome of an episode whose model the integrator cannot step (it does not validate):
    /// not a success, not crossed, no way covered, no speed. It is not a fall either: the robot
    /// never stood.
    pub fn infeasible() -> Self {
        Self {
            success: false,
            crossed: false,
            fell: false,
            t_cross_s: None,
            progress: 0.0,
            speed_mps: 0.0,
            cost_of_transport: None,
            infeasible: true,
            silent: false,
        }
    }

    /// The outcome of an episode whose candidate's CPG does not oscillate: scored as a failure
    /// that never moved, without simulating it (a hip without a rhythm does not walk).
    pub fn silent() -> Self {
        Self {
            infeasible: false,
            silent: true,
            ..Self::infeasible()
        }
    }
}

/// The objective's settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Objective {
    /// The tie-breaking loss.
    pub loss: LossKind,
    /// CVaR level: the worst `ceil(α S)` episodes are averaged.
    pub cvar_alpha: f64,
    /// s, the episode horizon (the time loss of an episode that never moved).
    pub horizon_s: f64,
    /// J/(N·m): costs of transport are capped here (and a failed episode's loss starts here).
    pub cot_cap: f64,
}

/// A candidate's score on one scenario set.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Score {
    /// Episodes.
    pub episodes: u64,
    /// Episodes that succeeded (crossed and still standing `sim.success_hold` s later).
    pub successes: u64,
    /// successes / episodes.
    pub success_rate: f64,
    /// Fraction that fell.
    pub fell_rate: f64,
    /// Mean speed, m/s.
    pub mean_speed_mps: f64,
    /// CVaR of the time loss, s.
    pub cvar_time_s: f64,
    /// CVaR of the cost-of-transport loss, J/(N·m).
    pub cvar_cot: f64,
    /// The minimised scalar (see the module doc); lower is better.
    pub score: f64,
}

/// The mean of the worst (largest) `ceil(alpha n)` values (at least one).
pub fn cvar(values: &[f64], alpha: f64) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    let mut v = values.to_vec();
    v.sort_by(|a, b| b.total_cmp(a));
    let k = ((alpha * v.len() as f64).ceil() as usize).clamp(1, v.len());
    v[..k].iter().sum::<f64>() / k as f64
}

impl Objective {
    /// The time loss of one episode, s.
    pub fn time_loss(&self, o: &Outcome) -> f64 {
        match (o.success, o.t_cross_s) {
            (true, Some(t)) => t.clamp(0.0, self.horizon_s),
            _ => self.horizon_s * (2.0 - o.progress.clamp(0.0, 1.0)),
        }
    }

    /// The cost-of-transport loss of one episode, J/(N·m).
    pub fn cot_loss(&self, o: &Outcome) -> f64 {
        match (o.success, o.cost_of_transport) {
            (true, Some(c)) if c.is_finite() => c.clamp(0.0, self.cot_cap),
            (true, _) => self.cot_cap,
            _ => self.cot_cap * (2.0 - o.progress.clamp(0.0, 1.0)),
        }
    }

    /// The score of a set of outcomes.
    pub fn score(&self, outcomes: &[Outcome]) -> Score {
        let n = outcomes.len();
        let nf = n.max(1) as f64;
        let successes = outcomes.iter().filter(|o| o.success).count();
        let times: Vec<f64> = outcomes.iter().map(|o| self.time_loss(o)).collect();
        let cots: Vec<f64> = outcomes.iter().map(|o| self.cot_loss(o)).collect();
        let cvar_time_s = cvar(&times, self.cvar_alpha);
        let cvar_cot = cvar(&cots, self.cvar_alpha);
        let norm = match self.loss {
            LossKind::Time => cvar_time_s / (2.0 * self.horizon_s),
            LossKind::Cot => cvar_cot / (2.0 * self.cot_cap),
        };
        let success_rate = successes as f64 / nf;
        let speed = |o: &Outcome| {
            if o.speed_mps.is_finite() {
                o.speed_mps
            } else {
                0.0
            }
        };
        Score {
            episodes: n as u64,
            successes: successes as u64,
            success_rate,
            fell_rate: outcomes.iter().filter(|o| o.fell).count() as f64 / nf,
            mean_speed_mps: outcomes.iter().map(speed).sum::<f64>() / nf,
            cvar_time_s,
            cvar_cot,
            score: (1.0 - success_rate) + norm.clamp(0.0, 1.0) / (nf + 1.0),
        }
    }
}

/// The score of `outcomes` (one per scenario of `scenarios`) per terrain family of
/// `families`, in the distribution's order: `(family name, score)`.
pub fn family_scores(
    objective: &Objective,
    families: &[crate::campaign::scenario::Family],
    scenarios: &[crate::campaign::scenario::Scenario],
    outcomes: &[Outcome],
) -> Vec<(&'static str, Score)> {
    families
        .iter()
        .enumerate()
        .map(|(k, f)| {
            let of: Vec<Outcome> = outcomes
                .iter()
                .zip(scenarios)
                .filter(|(_, s)| s.family == k)
                .map(|(o, _)| *o)
                .collect();
            (f.kind.name(), objective.score(&of))
        })
        .collect()
}

pub use crate::stats::wilson95;

#[cfg(test)]
mod tests {
    use super::*;

    fn obj() -> Objective {
        Objective {
            loss: LossKind::Time,
            cvar_alpha: 0.25,
            horizon_s: 10.0,
            cot_cap: 5.0,
        }
    }

    fn crossed(t: f64) -> Outcome {
        Outcome {
            success: true,
            crossed: true,
            fell: false,
            t_cross_s: Some(t),
            progress: 1.0,
            speed_mps: 0.4,
            cost_of_transport: Some(1.0),
            infeasible: false,
            silent: false,
        }
    }

    fn failed(progress: f64) -> Outcome {
        Outcome {
            success: false,
            crossed: false,
            fell: true,
            t_cross_s: None,
            progress,
            speed_mps: 0.1,
            cost_of_transport: None,
            infeasible: false,
            silent: false,
        }
    }

    #[test]
    fn a_higher_crossed_rate_always_wins() {
        let o = obj();
        // Three crossings, very slow, against two crossings, very fast.
        let slow = o.score(&[crossed(9.9), crossed(9.9), crossed(9.9), failed(0.0)]);
        let fast = o.score(&[crossed(1.0), crossed(1.0), failed(0.99), failed(0.99)]);
        assert!(slow.score < fast.score, "{} vs {}", slow.score, fast.score);
        // Equal rates: the CVaR decides.
        let a = o.score(&[crossed(3.0), crossed(4.0), failed(0.9), failed(0.9)]);
        let b = o.score(&[crossed(3.0), crossed(4.0), failed(0.2), failed(0.2)]);
        assert!(a.score < b.score);
        assert_eq!(a.success_rate, 0.5);
        assert_eq!(a.cvar_time_s, 11.0);
    }

    #[test]
    fn cvar_averages_the_worst_fraction() {
        assert_eq!(cvar(&[1.0, 2.0, 3.0, 4.0], 0.5), 3.5);
        assert_eq!(cvar(&[1.0, 2.0, 3.0, 4.0], 0.01), 4.0);
        assert_eq!(cvar(&[1.0, 2.0, 3.0, 4.0], 1.0), 2.5);
    }
}
