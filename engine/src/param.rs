//! A parameter of the robot: a gain of the table or a number of the model. It is what a campaign
//! searches (named `k_tsr`, `model.hip_motor.damping`) and what a sensitivity sweep scales.

use serde::{Deserialize, Serialize};

use crate::gains::{Blend, GainId, Gains, GateInput, NGATES};
use crate::model::Model;
use crate::model_values::ModelValueId;
use crate::senses::SignalId;

/// The prefix of a model value's name in a campaign.
pub const MODEL_PREFIX: &str = "model.";

/// The prefix of a schedule's Δ in a campaign (`schedule.<gain>.<signal>`).
pub const SCHEDULE_PREFIX: &str = "schedule.";

/// The prefix of a blend's word in a campaign (`blend.<k>.gate.<input>`, `blend.<k>.shift.<gain>`).
pub const BLEND_PREFIX: &str = "blend.";

/// A word of a table's blend ([`crate::gains::Blend`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BlendWord {
    /// An input of gate `k`'s sum.
    Gate(usize, GateInput),
    /// Gate `k`'s shift of a gain.
    Shift(usize, GainId),
}

impl BlendWord {
    /// The word of `<k>.gate.<input>` or `<k>.shift.<gain>`.
    pub fn parse(rest: &str) -> Option<Self> {
        let (k, rest) = rest.split_once('.')?;
        let k: usize = k.parse().ok().filter(|&k| k < NGATES)?;
        let (kind, name) = rest.split_once('.')?;
        match kind {
            "gate" => GateInput::parse(name).map(|i| Self::Gate(k, i)),
            "shift" => GainId::parse(name).map(|g| Self::Shift(k, g)),
            _ => None,
        }
    }
    /// Its value in `g`.
    pub fn get(&self, g: &Gains) -> f32 {
        match *self {
            Self::Gate(k, i) => g.blend.gate(k, i),
            Self::Shift(k, id) => g.blend.shift(k, id),
        }
    }
    /// Sets it in `g`.
    pub fn set(&self, g: &mut Gains, v: f32) {
        match *self {
            Self::Gate(k, i) => g.blend.set_gate(k, i, v),
            Self::Shift(k, id) => g.blend.set_shift(k, id, v),
        }
    }
    /// The largest |value| it may take.
    pub fn limit(&self) -> f32 {
        match *self {
            Self::Gate(_, i) => i.limit(),
            Self::Shift(_, id) => {
                let (lo, hi) = id.bounds();
                hi - lo
            }
        }
    }
}

impl std::fmt::Display for BlendWord {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Gate(k, i) => write!(f, "{BLEND_PREFIX}{k}.gate.{i}"),
            Self::Shift(k, g) => write!(f, "{BLEND_PREFIX}{k}.shift.{g}"),
        }
    }
}

/// The blend's non-zero words (named `blend.<k>.gate.<input>`, `blend.<k>.shift.<gain>`), gate
/// by gate, inputs before shifts.
pub fn blend_words(b: &Blend) -> impl Iterator<Item = BlendWord> + '_ {
    (0..NGATES).flat_map(move |k| {
        let gates = GateInput::all()
            .filter(move |&i| b.gate(k, i) != 0.0)
            .map(move |i| BlendWord::Gate(k, i));
        let shifts = GainId::ALL
            .iter()
            .filter(move |&&g| b.shift(k, g) != 0.0)
            .map(move |&g| BlendWord::Shift(k, g));
        gates.chain(shifts)
    })
}

/// A gain of the table, a Δ of its schedule, a word of its blend, or a number of the model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ParamId {
    /// A gain.
    Gain(GainId),
    /// The schedule's Δ of a gain on a sensed signal (`schedule.<gain>.<signal>`).
    Schedule(GainId, SignalId),
    /// A word of the blend (`blend.<k>.gate.<input>`, `blend.<k>.shift.<gain>`).
    Blend(BlendWord),
    /// A model value (`model.<path>` in a campaign).
    Model(ModelValueId),
}

impl ParamId {
    /// The parameter of a campaign's name: a gain's name, or `model.<path>`.
    pub fn parse(name: &str) -> Option<Self> {
        if let Some(path) = name.strip_prefix(MODEL_PREFIX) {
            return ModelValueId::parse(path).map(Self::Model);
        }
        if let Some(pair) = name.strip_prefix(SCHEDULE_PREFIX) {
            let (gain, signal) = pair.split_once('.')?;
            return Some(Self::Schedule(
                GainId::parse(gain)?,
                SignalId::parse(signal)?,
            ));
        }
        if let Some(rest) = name.strip_prefix(BLEND_PREFIX) {
            return BlendWord::parse(rest).map(Self::Blend);
        }
        GainId::parse(name).map(Self::Gain)
    }

    /// Its name in a campaign (`k_tsr`, `schedule.u0.pitch`, `model.hip_motor.damping`).
    pub fn name(&self) -> String {
        match self {
            Self::Gain(g) => g.name().to_string(),
            Self::Schedule(g, s) => format!("{SCHEDULE_PREFIX}{g}.{s}"),
            Self::Blend(w) => w.to_string(),
            Self::Model(m) => format!("{MODEL_PREFIX}{}", m.path()),
        }
    }

    /// The model value, if it is one.
    pub fn model(&self) -> Option<ModelValueId> {
        match self {
            Self::Model(m) => Some(*m),
            Self::Gain(_) | Self::Schedule(..) | Self::Blend(_) => None,
        }
    }

    /// Its value in a model and gain table.
    pub fn get(&self, m: &Model, g: &Gains) -> f32 {
        match *self {
            Self::Model(id) => id.get(m),
            Self::Gain(id) => g.get(id),
            Self::Schedule(id, s) => g.schedule.get(id, s),
            Self::Blend(w) => w.get(g),
        }
    }

    /// Sets it (a leg mass moves the trunk's by the opposite amount).
    pub fn set(&self, m: &mut Model, g: &mut Gains, v: f32) {
        match *self {
            Self::Model(id) => id.set(m, v),
            Self::Gain(id) => g.set(id, v),
            Self::Schedule(id, s) => g.schedule.set(id, s, v),
            Self::Blend(w) => w.set(g, v),
        }
    }
}

impl std::fmt::Display for ParamId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.name())
    }
}

impl Serialize for ParamId {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.name())
    }
}

impl<'de> Deserialize<'de> for ParamId {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let name = String::deserialize(d)?;
        Self::parse(&name).ok_or_else(|| {
            let prefixed = name.starts_with(MODEL_PREFIX)
                || name.starts_with(SCHEDULE_PREFIX)
                || name.starts_with(BLEND_PREFIX);
            serde::de::Error::custom(if prefixed {
                format!(
                    "{name:?} is neither a gain, {SCHEDULE_PREFIX}<gain>.<signal>, \
                     {BLEND_PREFIX}<0 to {}>.gate.<bias or signal>, \
                     {BLEND_PREFIX}<k>.shift.<gain> nor {MODEL_PREFIX}<a number of the model>",
                    NGATES - 1
                )
            } else {
                format!(
                    "no gain is named {name:?}; expected one of {}, \
                     {SCHEDULE_PREFIX}<gain>.<signal> or {MODEL_PREFIX}<a number of the model>",
                    GainId::names()
                )
            })
        })
    }
}
