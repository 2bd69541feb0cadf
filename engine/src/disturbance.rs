//! The world's per-instance disturbances beyond the terrain: the ground's friction, a payload on
//! the trunk and a push ([`Disturbance`], the plain data the stages read), how they are made,
//! and the checks that refuse bad ones before anything runs.

use crate::compile::compile;
use crate::model::{Model, ModelConsts, ModelError, steps_in};
pub use crate::state::{Disturbance, DisturbanceOf};

/// A push on the trunk: Δv and when.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Push {
    /// m/s: the impulse divided by the whole robot's mass (negative pushes backward).
    pub dv: f32,
    /// s from the start of the episode.
    pub start: f32,
    /// s it lasts.
    pub duration: f32,
}

/// How long a push lasts unless said otherwise (s).
pub const PUSH_DURATION: f32 = 0.1;

/// m/s: the largest |Δv| a push may have. That is six times the gait's speed (about 0.5 m/s),
/// and past every campaign's pushes (2.35 m/s at the frontier's hardest); no table stands
/// 1.5 m/s. A larger value is a typo, not a push.
pub const PUSH_DV_MAX: f32 = 3.0;
/// The friction coefficients μ the contact model can mean: from nearly none (ice is about 0.05)
/// to 2 (no dry contact grips harder).
pub const FRICTION_RANGE: [f32; 2] = [0.01, 2.0];
/// A payload's mass as a fraction of the trunk's: from −0.5 (half the trunk taken off) to 2
/// (twice the trunk added on top of it).
pub const PAYLOAD_TRUNK_FRACTION: [f32; 2] = [-0.5, 2.0];

impl Disturbance {
    /// The model's own ground and robot, no push: the step is bit for bit the undisturbed one.
    pub const NONE: Disturbance = Disturbance {
        friction: 0.0,
        payload: 0.0,
        push_accel: 0.0,
        _pad: 0.0,
        push_first_step: 0,
        push_steps: 0,
        _pad_u: [0; 2],
    };

    /// With the ground's friction `mu`.
    pub fn with_friction(mut self, mu: f32) -> Self {
        self.friction = mu;
        self
    }

    /// With `kg` at the trunk's centre.
    pub fn with_payload(mut self, kg: f32) -> Self {
        self.payload = kg;
        self
    }

    /// With `push`, its window rounded to whole steps of `dt` (at least one): the impulse, the
    /// force times steps times dt, is the whole robot's mass times Δv.
    pub fn with_push(mut self, dt: f32, push: Push) -> Self {
        let steps_of = |t: f32| steps_in(t as f64, dt as f64) as u32;
        let steps = steps_of(push.duration).max(1);
        self.push_first_step = steps_of(push.start);
        self.push_steps = steps;
        self.push_accel = push.dv / (steps as f32 * dt);
        self
    }

    /// The push it carries, in seconds, at time step `dt` (None without one).
    pub fn push(&self, dt: f32) -> Option<Push> {
        (self.push_steps > 0).then(|| {
            let duration = self.push_steps as f32 * dt;
            Push {
                dv: self.push_accel * duration,
                start: self.push_first_step as f32 * dt,
                duration,
            }
        })
    }

    /// The push's force on the model `c` while it lasts, N.
    pub fn push_force(&self, c: &ModelConsts) -> f32 {
        (c.total_mass + self.payload) * self.push_accel
    }
}

impl Push {
    /// Checks that the push is finite and lies inside an episode of `duration` s, naming `field`
    /// (the flag or key it came from) when it does not.
    pub fn check(&self, field: &str, duration: f32) -> Result<(), ModelError> {
        let bad = |m: String| Err(ModelError::new(field, m));
        if !self.dv.is_finite() {
            return bad(format!(
                "push Δv {} m/s is not a number; expected m/s, e.g. 0.5",
                self.dv
            ));
        }
        if self.dv.abs() > PUSH_DV_MAX {
            return bad(format!(
                "push Δv {} m/s is outside [-{PUSH_DV_MAX}, {PUSH_DV_MAX}] m/s (six times the \
                 gait's speed; no table stands 1.5 m/s)",
                self.dv
            ));
        }
        if !(self.duration.is_finite() && self.duration > 0.0) {
            return bad(format!(
                "push duration {} s; expected a positive time in s",
                self.duration
            ));
        }
        if !(self.start.is_finite() && self.start >= 0.0 && self.start + self.duration <= duration)
        {
            return bad(format!(
                "push at {} s for {} s is outside the episode [0, {duration}] s",
                self.start, self.duration
            ));
        }
        Ok(())
    }
}

/// Checks a friction coefficient μ (finite and positive), naming `field`.
pub fn check_friction(field: &str, mu: f32) -> Result<(), ModelError> {
    let [lo, hi] = FRICTION_RANGE;
    if !(mu.is_finite() && mu > 0.0) {
        return Err(ModelError::new(
            field,
            format!("friction μ {mu}; expected a positive coefficient, e.g. 0.8"),
        ));
    }
    if !(lo..=hi).contains(&mu) {
        return Err(ModelError::new(
            field,
            format!("friction μ {mu} is outside [{lo}, {hi}], the coefficients of real ground"),
        ));
    }
    Ok(())
}

/// Checks that `model` carrying `payload` kg at the trunk's centre (negative lightens it) still
/// passes the model's checks, its stability at `sim.dt` among them, naming `field`.
pub fn check_payload(model: &Model, field: &str, payload: f32) -> Result<(), ModelError> {
    if !payload.is_finite() {
        return Err(ModelError::new(
            field,
            format!("payload {payload} kg; expected a mass in kg"),
        ));
    }
    if model.trunk.mass + payload <= 0.0 {
        return Err(ModelError::new(
            field,
            format!(
                "payload {payload} kg leaves the {} kg trunk no mass; expected more than −{} kg",
                model.trunk.mass, model.trunk.mass
            ),
        ));
    }
    let [lo, hi] = PAYLOAD_TRUNK_FRACTION.map(|f| f * model.trunk.mass);
    if !(lo..=hi).contains(&payload) {
        return Err(ModelError::new(
            field,
            format!(
                "payload {payload} kg is outside [{lo}, {hi}] kg ({} to {} times the {} kg trunk)",
                PAYLOAD_TRUNK_FRACTION[0], PAYLOAD_TRUNK_FRACTION[1], model.trunk.mass
            ),
        ));
    }
    let mut loaded = model.clone();
    loaded.trunk.mass += payload;
    compile(&loaded).map(|_| ()).map_err(|e| {
        ModelError::new(
            field,
            format!(
                "the trunk with a payload of {payload} kg fails {}: {}",
                e.field, e.message
            ),
        )
    })
}

/// When a push's time is not given, it is drawn uniformly from this window (s): the walk has
/// settled by then (touchdowns count from 1 s) and the robot is on its way to the goal.
pub const PUSH_DRAWN_FROM: [f32; 2] = [2.0, 3.0];

/// Salt of the push times' stream, so that they are independent of the starts drawn from the
/// same seed.
const PUSH_TIME_SALT: u64 = 0x5055_5348_5f54_494d;

/// The push times of instances `0..n` drawn from `seed` (uniform in [`PUSH_DRAWN_FROM`]): instance
/// i's time is the same whatever n is.
pub fn push_times(seed: u64, n: usize) -> Vec<f32> {
    let mut rng = crate::starts::SplitMix64::new(seed ^ PUSH_TIME_SALT);
    let [lo, hi] = PUSH_DRAWN_FROM;
    (0..n)
        .map(|_| lo + (hi - lo) * rng.next_unit() as f32)
        .collect()
}

/// A push as a user gives it: Δv, and its time or none (then drawn per instance).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PushSpec {
    /// m/s, signed: negative pushes backward.
    pub dv: f32,
    /// s from the start; None: drawn per instance from [`PUSH_DRAWN_FROM`].
    pub at: Option<f32>,
    /// s it lasts.
    pub duration: f32,
}

impl PushSpec {
    /// Parses `DV[@T]` (m/s, then s), e.g. `0.5`, `-0.8@2.5`; the push lasts [`PUSH_DURATION`].
    pub fn parse(text: &str) -> Result<Self, String> {
        let (dv, at) = match text.split_once('@') {
            Some((dv, at)) => (dv, Some(at)),
            None => (text, None),
        };
        let dv: f32 = dv
            .trim()
            .parse()
            .ok()
            .filter(|v: &f32| v.is_finite())
            .ok_or_else(|| {
                format!("{text:?}: expected DV[@T], Δv in m/s and the time in s, e.g. 0.5@2.5")
            })?;
        let at = at
            .map(|t| {
                t.trim()
                    .parse::<f32>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| format!("{text:?}: the time after '@' must be s, e.g. 0.5@2.5"))
            })
            .transpose()?;
        Ok(Self {
            dv,
            at,
            duration: PUSH_DURATION,
        })
    }

    /// Instance `i`'s push, its time from `times` when none is given.
    pub fn at_instance(&self, times: &[f32], i: usize) -> Push {
        Push {
            dv: self.dv,
            start: self.at.unwrap_or_else(|| times[i]),
            duration: self.duration,
        }
    }
}

/// The disturbances a user gives for a batch (`simulate --friction --payload --push`, the
/// envelope's points, the Python `Batch`): None keeps the model's own.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DisturbanceSpec {
    /// μ of the ground.
    pub friction: Option<f32>,
    /// kg at the trunk's centre.
    pub payload: Option<f32>,
    /// The push.
    pub push: Option<PushSpec>,
}

impl DisturbanceSpec {
    /// Whether it disturbs nothing.
    pub fn is_none(&self) -> bool {
        self.friction.is_none() && self.payload.is_none() && self.push.is_none()
    }

    /// Checks it against `model` and an episode of `duration` s before anything runs; `names`
    /// are the flags or keys of friction, payload and push, for the message.
    pub fn check(&self, model: &Model, duration: f32, names: [&str; 3]) -> Result<(), ModelError> {
        if let Some(mu) = self.friction {
            check_friction(names[0], mu)?;
        }
        if let Some(kg) = self.payload {
            check_payload(model, names[1], kg)?;
        }
        if let Some(p) = self.push {
            // A drawn time lies in PUSH_DRAWN_FROM: the latest must fit.
            let start = p.at.unwrap_or(PUSH_DRAWN_FROM[1]);
            let push = Push {
                dv: p.dv,
                start,
                duration: p.duration,
            };
            push.check(names[2], duration).map_err(|e| {
                if p.at.is_none() && p.dv.is_finite() && p.dv.abs() <= PUSH_DV_MAX {
                    ModelError::new(
                        names[2],
                        format!(
                            "a push drawn from [{}, {}] s does not fit an episode of {duration} s; \
                             give a longer duration or the time (DV@T)",
                            PUSH_DRAWN_FROM[0], PUSH_DRAWN_FROM[1]
                        ),
                    )
                } else {
                    e
                }
            })?;
        }
        Ok(())
    }

    /// Each of `n` instances' disturbance at time step `dt`, drawn push times from `seed`.
    pub fn for_instances(&self, dt: f32, seed: u64, n: usize) -> Vec<Disturbance> {
        let times = match self.push {
            Some(p) if p.at.is_none() => push_times(seed, n),
            _ => Vec::new(),
        };
        (0..n)
            .map(|i| {
                let mut d = Disturbance::NONE;
                if let Some(mu) = self.friction {
                    d = d.with_friction(mu);
                }
                if let Some(kg) = self.payload {
                    d = d.with_payload(kg);
                }
                if let Some(p) = self.push {
                    d = d.with_push(dt, p.at_instance(&times, i));
                }
                d
            })
            .collect()
    }
}
