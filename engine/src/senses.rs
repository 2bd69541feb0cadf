//! The sensed signals: what the robot's own sensors tell of the ground it is on, filtered into a
//! few slow numbers that a gain schedule ([`crate::schedule`]) can follow. They are the paper's
//! sensors read differently: the rate gyro and its integral (the vestibule, §4.2), the flexor
//! response's stumbles (§4.4) and the force sensors' loads (the supporting phase, §4.3).
//!
//! Each signal is a first-order low-pass (`y ← y + (x − y)·dt/τ`) of one measurement, kept in the
//! neural state ([`crate::state::NeuralOf::sensed`]), in [`SignalId`] order:
//!
//! | signal | measurement | τ |
//! | --- | --- | --- |
//! | `pitch` | trunk pitch, rad, nose up > 0 (a climb pitches up, a descent down) | 0.5 s |
//! | `pitch_rate` | trunk pitch rate, rad/s (the gyro) | 0.05 s |
//! | `stumble` | flexor-response onsets: each raises it by 1, and it decays | 1 s |
//! | `load_shift` | (fore legs' − hind legs' vertical ground force) / the robot's weight | 0.5 s |
//! | `preview_rise` | the ground's height 0.2 m ahead of the leading fore foot, less under it, m | held |
//! | `preview_rough` | the three heights' (0, 0.1, 0.2 m ahead) spread, less \|rise\|, m | held |
//! | `preview_face` | the rise, no larger than the heights' second difference \|h₂ − 2h₁ + h₀\|, m | held |
//!
//! The three `preview_*` signals are the terrain preview: the planar form of a height scan, the
//! paper's "vision" (§5: past medium irregularity, adaptation needs the ground ahead). They are
//! sampled every [`PREVIEW_EVERY`] steps (a camera's 100 Hz at the model's 0.5 ms step) and held
//! in between, not filtered. A step up reads as rise without roughness, a slope as a rise of
//! 0.2 m · tan θ without roughness, bumps as roughness; the fewest points that tell the three
//! apart are three. A 6 cm step and a 17° slope rise alike; `preview_face` tells them apart (a
//! face's rise lies in one interval, a slope's in both: its second difference is 0), so that a
//! schedule can swing the legs high at a step's face without doing so on every climb.
//!
//! The pitch's τ is most of a gait cycle (0.69 s), so that the trot's own pitching is averaged
//! out; the stumble memory's outlasts the time the hind legs take to reach an obstacle the fore
//! legs hit (a body length at 0.45 m/s, about 0.8 s). The stage runs after the controller, so
//! that a stumble is known the step its flexor response fires; the controller reads the signals
//! of the step before (one step of sensor latency, 0.5 ms).

use crate::contact::{ContactForcesOf, TerrainLanes};
use crate::kinematics::KinematicsOf;
use crate::model::{ModelConsts, NLEGS};
use crate::real::{LaneMask, LaneU32, LaneVec2, Real};
use crate::state::NeuralOf;

pub use crate::state::NSIGNALS;

/// A sensed signal, by a typed id (its index in [`crate::state::NeuralOf::sensed`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum SignalId {
    /// Trunk pitch, low-passed, rad (nose up > 0).
    Pitch = 0,
    /// Trunk pitch rate, low-passed, rad/s.
    PitchRate = 1,
    /// Stumble memory: flexor-response onsets, each +1, decaying.
    Stumble = 2,
    /// Load shift: fore minus hind vertical ground force over the weight, low-passed.
    LoadShift = 3,
    /// Terrain preview: the ground's rise ahead of the leading fore foot, m.
    PreviewRise = 4,
    /// Terrain preview: the ground's roughness ahead (the heights' spread beyond the rise), m.
    PreviewRough = 5,
    /// Terrain preview: the part of the rise that sits in one of its two 0.1 m intervals (a
    /// face, as a step has and a slope has not), m.
    PreviewFace = 6,
}

/// What a signal is: its name (as files and traces write it), unit, time constant and scale.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Signal {
    /// The id.
    pub id: SignalId,
    /// Its name in a `[schedule]` table and a trace's columns.
    pub name: &'static str,
    /// Its unit.
    pub unit: &'static str,
    /// s, the low-pass filter's (or the memory's decay's) time constant.
    pub tau: f32,
    /// A large value of the signal: a schedule's Δ may move a gain by at most its whole range
    /// (its bounds' width) at this value ([`crate::schedule`]).
    pub scale: f32,
}

/// Every signal, in [`SignalId`] order.
pub const SIGNALS: [Signal; NSIGNALS] = [
    Signal {
        id: SignalId::Pitch,
        name: "pitch",
        unit: "rad",
        tau: 0.5,
        scale: 0.35,
    },
    Signal {
        id: SignalId::PitchRate,
        name: "pitch_rate",
        unit: "rad/s",
        tau: 0.05,
        scale: 2.0,
    },
    Signal {
        id: SignalId::Stumble,
        name: "stumble",
        unit: "stumbles",
        tau: 1.0,
        scale: 2.0,
    },
    Signal {
        id: SignalId::LoadShift,
        name: "load_shift",
        unit: "weights",
        tau: 0.5,
        scale: 1.0,
    },
    Signal {
        id: SignalId::PreviewRise,
        name: "preview_rise",
        unit: "m",
        tau: PREVIEW_HOLD_S,
        scale: 0.06,
    },
    Signal {
        id: SignalId::PreviewRough,
        name: "preview_rough",
        unit: "m",
        tau: PREVIEW_HOLD_S,
        scale: 0.05,
    },
    Signal {
        id: SignalId::PreviewFace,
        name: "preview_face",
        unit: "m",
        tau: PREVIEW_HOLD_S,
        scale: 0.06,
    },
];

/// Steps between two terrain previews; each is held until the next.
pub const PREVIEW_EVERY: u32 = 20;
/// s a preview is held at the model's default step (its `tau` in [`SIGNALS`]: not a filter's).
pub const PREVIEW_HOLD_S: f32 = 0.01;
/// m ahead of the leading fore foot at which the preview reads the ground.
pub const PREVIEW_AHEAD: [f32; 3] = [0.0, 0.1, 0.2];

/// Whether a signal is a terrain preview's (sampled and held) rather than a low-pass filter's.
pub const fn is_preview(s: SignalId) -> bool {
    matches!(
        s,
        SignalId::PreviewRise | SignalId::PreviewRough | SignalId::PreviewFace
    )
}

impl SignalId {
    /// Every signal, in order.
    pub const ALL: [SignalId; NSIGNALS] = [
        SignalId::Pitch,
        SignalId::PitchRate,
        SignalId::Stumble,
        SignalId::LoadShift,
        SignalId::PreviewRise,
        SignalId::PreviewRough,
        SignalId::PreviewFace,
    ];

    /// What it is.
    pub const fn signal(self) -> &'static Signal {
        &SIGNALS[self as usize]
    }

    /// Its name.
    pub const fn name(self) -> &'static str {
        self.signal().name
    }

    /// The signal of this name, if there is one.
    pub fn parse(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|s| s.name() == name)
    }

    /// Every signal's name, comma-separated (for error messages).
    pub fn names() -> String {
        Self::ALL.map(|s| s.name()).join(", ")
    }
}

impl std::fmt::Display for SignalId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Legs whose loads count as the fore legs' in `load_shift` (LF, RF); the others are the hind.
pub const FORE_LEGS: [usize; 2] = [0, 1];

/// One low-pass step: `y + (x − y)·dt/τ`.
#[inline(always)]
pub fn low_pass<R: Real>(y: R, x: R, dt_over_tau: f32) -> R {
    y + (x - y) * R::splat(dt_over_tau)
}

/// The terrain preview of the lanes in `due`: (rise, roughness, face) of the ground at
/// [`PREVIEW_AHEAD`] of the leading fore foot's x, each lane on its own terrain (`terrains::
/// height_on`); 0 in the other lanes.
#[inline(always)]
pub fn preview<R: Real>(
    terrain: &TerrainLanes<R>,
    kin: &KinematicsOf<R>,
    due: R::Mask,
) -> (R, R, R) {
    let x0 = kin.legs[FORE_LEGS[0]]
        .foot
        .x()
        .max(kin.legs[FORE_LEGS[1]].foot.x());
    let h = |ahead: f32| {
        R::from_fn(|l| {
            if !due.lane(l) {
                return 0.0;
            }
            let first = terrain.vertex_first.lane(l) as usize;
            let end = terrain.vertex_end.lane(l) as usize;
            terrains::height_on(&terrain.vertices[first..end], x0.lane(l) + ahead)
        })
    };
    let [h0, h1, h2] = PREVIEW_AHEAD.map(h);
    let rise = h2 - h0;
    let spread = h0.max(h1).max(h2) - h0.min(h1).min(h2);
    let bend = (h2 - h1 - h1 + h0).abs();
    let face = rise.abs().min(bend);
    (
        rise,
        spread - rise.abs(),
        R::select(rise.lt(R::splat(0.0)), -face, face),
    )
}

/// The senses stage: every signal of `neural.sensed` advanced by one step into `next.sensed`,
/// from this step's kinematics and contact forces, the flexor responses that started this
/// step (a leg whose `flexor_timer` was off in `neural` and runs in `next`, the controller's),
/// and, in the lanes whose `steps` (taken before this one) is a multiple of [`PREVIEW_EVERY`],
/// the terrain ahead.
#[inline(always)]
pub fn senses<R: Real>(
    c: &ModelConsts,
    terrain: &TerrainLanes<R>,
    steps: R::U32,
    kin: &KinematicsOf<R>,
    contact: &ContactForcesOf<R>,
    neural: &NeuralOf<R>,
    next: &mut NeuralOf<R>,
) {
    let k = R::splat;
    let rate = |s: SignalId| c.dt / s.signal().tau;
    let s = &neural.sensed;
    let mut fore = k(0.0);
    let mut hind = k(0.0);
    let mut onsets = k(0.0);
    for i in 0..NLEGS {
        let load = contact.leg_force(i).y();
        if FORE_LEGS.contains(&i) {
            fore += load;
        } else {
            hind += load;
        }
        let began = neural.flexor_timer[i].lt(k(0.0)) & next.flexor_timer[i].ge(k(0.0));
        onsets += R::select(began, k(1.0), k(0.0));
    }
    // (A model without gravity has no loads to compare: its shift stays 0.)
    let weight = (c.total_mass * c.gravity).max(1e-3);
    let shift = (fore - hind) * k(1.0 / weight);
    let p = SignalId::Pitch as usize;
    let pr = SignalId::PitchRate as usize;
    let st = SignalId::Stumble as usize;
    let ls = SignalId::LoadShift as usize;
    next.sensed[p] = low_pass(s[p], kin.pitch, rate(SignalId::Pitch));
    next.sensed[pr] = low_pass(s[pr], kin.pitch_rate, rate(SignalId::PitchRate));
    next.sensed[st] = s[st] - s[st] * k(rate(SignalId::Stumble)) + onsets;
    next.sensed[ls] = low_pass(s[ls], shift, rate(SignalId::LoadShift));
    let rise = SignalId::PreviewRise as usize;
    let rough = SignalId::PreviewRough as usize;
    let face = SignalId::PreviewFace as usize;
    let due = R::Mask::from_fn(|l| steps.lane(l) % PREVIEW_EVERY == 0);
    if due.any() {
        let (r, g, f) = preview(terrain, kin, due);
        next.sensed[rise] = R::select(due, r, s[rise]);
        next.sensed[rough] = R::select(due, g, s[rough]);
        next.sensed[face] = R::select(due, f, s[face]);
    } else {
        next.sensed[rise] = s[rise];
        next.sensed[rough] = s[rough];
        next.sensed[face] = s[face];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_signal_is_named_once_and_in_id_order() {
        for (k, s) in SIGNALS.iter().enumerate() {
            assert_eq!(s.id as usize, k);
            assert_eq!(SignalId::parse(s.name), Some(s.id));
            assert!(s.tau > 0.0 && s.scale > 0.0);
        }
        assert_eq!(SignalId::parse("pich"), None);
    }
}
