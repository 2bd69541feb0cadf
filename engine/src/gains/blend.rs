//! The blend: up to [`NGATES`] other tables weighed in by smooth-step gates on the sensed
//! signals, part of a gain table (the stage that applies it: [`crate::schedule`]).

use super::linear::{BLEND_TERM, UNSCHEDULABLE, linear};
use super::{GainId, NGAINS};
use crate::model::ModelError;
use crate::real::Real;
use crate::senses::SignalId;
use crate::state::NSIGNALS;
use serde::{Deserialize, Serialize};

/// How many tables a blend can weigh in beside the table's own: one gate each.
pub const NGATES: usize = 3;

/// A gate's inputs: its bias, then one weight per signal (in [`SignalId`] order).
pub const GATE_INPUTS: usize = NSIGNALS + 1;

/// The largest |bias| of a gate, and |weight| × the signal's scale: a gate may cross from shut
/// to open ten times over across a signal's scale, no faster.
pub const GATE_LIMIT: f32 = 10.0;

/// A table's blend: per gate, its inputs' weights and each gain's shift at the gate's full weight
/// (the other table's gain less this table's; in table order).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BlendOf<R> {
    /// Per gate: `x = bias + Σ_s weight_s · signal_s` (bias first).
    pub gate: [[R; GATE_INPUTS]; NGATES],
    /// Per gate: each gain's shift at the gate's full weight.
    pub shift: [[R; NGAINS]; NGATES],
}

/// One instance's blend.
pub type Blend = BlendOf<f32>;

impl<R: Real> Default for BlendOf<R> {
    fn default() -> Self {
        Self {
            gate: [[R::splat(0.0); GATE_INPUTS]; NGATES],
            shift: [[R::splat(0.0); NGAINS]; NGATES],
        }
    }
}

// SAFETY: `repr(C)` over arrays of `f32` or `Lanes<N>` (`[f32; N]`): no padding, any bits.
unsafe impl bytemuck::Zeroable for BlendOf<f32> {}
unsafe impl bytemuck::Pod for BlendOf<f32> {}
unsafe impl<const N: usize> bytemuck::Zeroable for BlendOf<crate::real::Lanes<N>> {}
unsafe impl<const N: usize> bytemuck::Pod for BlendOf<crate::real::Lanes<N>> {}

/// The empty blend: no other table.
pub const NO_BLEND: Blend = BlendOf {
    gate: [[0.0; GATE_INPUTS]; NGATES],
    shift: [[0.0; NGAINS]; NGATES],
};

/// One of a gate's inputs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum GateInput {
    /// The constant term.
    Bias,
    /// The weight on a signal.
    Signal(SignalId),
}

impl GateInput {
    /// Its index in a gate's row.
    pub const fn index(self) -> usize {
        match self {
            Self::Bias => 0,
            Self::Signal(s) => 1 + s as usize,
        }
    }
    /// Its name in a file (`bias` or the signal's).
    pub const fn name(self) -> &'static str {
        match self {
            Self::Bias => "bias",
            Self::Signal(s) => s.name(),
        }
    }
    /// The input of this name.
    pub fn parse(name: &str) -> Option<Self> {
        if name == "bias" {
            return Some(Self::Bias);
        }
        SignalId::parse(name).map(Self::Signal)
    }
    /// Every input, in row order.
    pub fn all() -> impl Iterator<Item = Self> {
        std::iter::once(Self::Bias).chain(SignalId::ALL.map(Self::Signal))
    }
    /// Its largest |value| ([`GATE_LIMIT`], over the signal's scale for a weight).
    pub fn limit(self) -> f32 {
        match self {
            Self::Bias => GATE_LIMIT,
            Self::Signal(s) => GATE_LIMIT / s.signal().scale,
        }
    }
}

impl std::fmt::Display for GateInput {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl Blend {
    /// Gate `k`'s `input`.
    pub fn gate(&self, k: usize, input: GateInput) -> f32 {
        self.gate[k][input.index()]
    }
    /// Sets gate `k`'s `input`.
    pub fn set_gate(&mut self, k: usize, input: GateInput, v: f32) {
        self.gate[k][input.index()] = v;
    }
    /// Gate `k`'s shift of `gain`.
    pub fn shift(&self, k: usize, gain: GainId) -> f32 {
        self.shift[k][gain as usize]
    }
    /// Sets gate `k`'s shift of `gain`.
    pub fn set_shift(&mut self, k: usize, gain: GainId, v: f32) {
        self.shift[k][gain as usize] = v;
    }
    /// Whether some shift is not zero (−0 is zero): without one the blend moves nothing.
    pub fn is_active(&self) -> bool {
        self.shift.iter().flatten().any(|&d| d != 0.0)
    }
}

/// True when every word of the blend is zero (−0 counts as zero): there is nothing to write.
pub fn blend_is_zero(b: &Blend) -> bool {
    b.gate
        .iter()
        .flatten()
        .chain(b.shift.iter().flatten())
        .all(|&d| d == 0.0)
}

/// Checks every gate input (finite, within [`GateInput::limit`]) and shift (finite, within the
/// gain's range, none on an [`UNSCHEDULABLE`] gain). The field is `blend.<k>.gate.<input>` or
/// `blend.<k>.shift.<gain>`.
pub fn validate_blend(b: &Blend) -> Result<(), ModelError> {
    for k in 0..NGATES {
        for input in GateInput::all() {
            let v = b.gate(k, input);
            let field = format!("blend.{k}.gate.{input}");
            if !v.is_finite() {
                return Err(ModelError {
                    field,
                    message: format!("{v} must be a finite number"),
                });
            }
            let limit = input.limit();
            if v.abs() > limit {
                return Err(ModelError {
                    field,
                    message: format!("{v} is outside [-{limit}, {limit}]"),
                });
            }
        }
        for &gain in GainId::ALL {
            let v = b.shift(k, gain);
            let field = format!("blend.{k}.shift.{gain}");
            if !v.is_finite() {
                return Err(ModelError {
                    field,
                    message: format!("{v} must be a finite number"),
                });
            }
            if v != 0.0 && UNSCHEDULABLE.contains(&gain) {
                return Err(ModelError {
                    field,
                    message: format!(
                        "{gain} is a switch between two rules, not a gain that can be blended; \
                         blendable: every gain but {}",
                        UNSCHEDULABLE.map(|g| g.name()).join(" and ")
                    ),
                });
            }
            let (lo, hi) = gain.bounds();
            if v.abs() > hi - lo {
                return Err(ModelError {
                    field,
                    message: format!(
                        "{v} is outside [-{w}, {w}] (the gain's whole range)",
                        w = hi - lo
                    ),
                });
            }
        }
    }
    Ok(())
}

/// A gate's weight: `t²(3 − 2t)` with `t = clamp(bias + Σ_s weight_s · signal_s, 0, 1)`, a
/// smooth step that is exactly 0 shut and 1 open (the products summed in signal order).
#[inline(always)]
pub fn gate_weights<R: Real>(b: &BlendOf<R>, sensed: &[R; NSIGNALS]) -> [R; NGATES] {
    std::array::from_fn(|k| {
        let row = &b.gate[k];
        let mut x = row[0];
        for s in 0..NSIGNALS {
            x += row[1 + s] * sensed[s];
        }
        let t = x.clamp(R::splat(0.0), R::splat(1.0));
        t * t * (R::splat(3.0) - t - t)
    })
}

/// One gain scheduled and blended: [`scheduled`]'s sum, plus `Σ_k weight_k · shift_k` in the
/// lanes of `blended` (the gates in order; left out where `terms` has no [`BLEND_TERM`]), then
/// clamped to `[lo, hi]`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn blended<R: Real>(
    base: R,
    delta: &[R; NSIGNALS],
    sensed: &[R; NSIGNALS],
    terms: u32,
    weights: &[R; NGATES],
    b: &BlendOf<R>,
    gain: usize,
    blended: R::Mask,
    lo: f32,
    hi: f32,
) -> R {
    let v = linear(base, delta, sensed, terms);
    if terms & BLEND_TERM == 0 {
        return v.clamp(R::splat(lo), R::splat(hi));
    }
    let mut shift = weights[0] * b.shift[0][gain];
    for (w, row) in weights.iter().zip(&b.shift).skip(1) {
        shift += *w * row[gain];
    }
    R::select(blended, v + shift, v).clamp(R::splat(lo), R::splat(hi))
}

/// Serde for a [`Blend`] as a table of gates by index (`[blend.0]`), each with a `gate` table
/// of its inputs and a `shift` table of gains, listing the non-zero words only.
pub mod blend_table {
    use super::*;
    use serde::{Deserializer, Serializer};
    use std::collections::BTreeMap;

    #[derive(Serialize, Deserialize, Default)]
    #[serde(deny_unknown_fields)]
    struct Entry {
        #[serde(default)]
        gate: BTreeMap<String, f64>,
        #[serde(default)]
        shift: BTreeMap<String, f64>,
    }

    /// Writes each gate with a non-zero word, its non-zero inputs and shifts (in row order).
    pub fn serialize<S: Serializer>(b: &Blend, ser: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut gates = Vec::new();
        for k in 0..NGATES {
            let gate: Vec<(&str, f32)> = GateInput::all()
                .map(|i| (i.name(), b.gate(k, i)))
                .filter(|(_, v)| *v != 0.0)
                .collect();
            let shift: Vec<(&str, f32)> = GainId::ALL
                .iter()
                .map(|&g| (g.name(), b.shift(k, g)))
                .filter(|(_, v)| *v != 0.0)
                .collect();
            if !gate.is_empty() || !shift.is_empty() {
                gates.push((k.to_string(), Gate { gate, shift }));
            }
        }
        let mut map = ser.serialize_map(Some(gates.len()))?;
        for (k, g) in &gates {
            map.serialize_entry(k, g)?;
        }
        map.end()
    }

    struct Gate<'a> {
        gate: Vec<(&'a str, f32)>,
        shift: Vec<(&'a str, f32)>,
    }
    impl Serialize for Gate<'_> {
        fn serialize<S: Serializer>(&self, ser: S) -> Result<S::Ok, S::Error> {
            use serde::ser::SerializeMap;
            let mut map = ser.serialize_map(None)?;
            if !self.gate.is_empty() {
                map.serialize_entry("gate", &Pairs(&self.gate))?;
            }
            if !self.shift.is_empty() {
                map.serialize_entry("shift", &Pairs(&self.shift))?;
            }
            map.end()
        }
    }
    struct Pairs<'a>(&'a [(&'a str, f32)]);
    impl Serialize for Pairs<'_> {
        fn serialize<S: Serializer>(&self, ser: S) -> Result<S::Ok, S::Error> {
            use serde::ser::SerializeMap;
            let mut map = ser.serialize_map(Some(self.0.len()))?;
            for (k, v) in self.0 {
                map.serialize_entry(k, v)?;
            }
            map.end()
        }
    }

    /// Reads gates by index; an index past [`NGATES`], an unknown input or gain is an error
    /// naming it.
    pub fn deserialize<'de, D: Deserializer<'de>>(de: D) -> Result<Blend, D::Error> {
        let given = BTreeMap::<String, Entry>::deserialize(de)?;
        let mut b = NO_BLEND;
        let bad = |m: String| serde::de::Error::custom(m);
        for (key, e) in given {
            let k = key
                .parse::<usize>()
                .ok()
                .filter(|&k| k < NGATES && key == k.to_string())
                .ok_or_else(|| {
                    bad(format!(
                        "blend.{key}: a gate is named by its index, 0 to {}",
                        NGATES - 1
                    ))
                })?;
            for (name, v) in e.gate {
                let i = GateInput::parse(&name).ok_or_else(|| {
                    bad(format!(
                        "blend.{k}.gate.{name}: no gate input is named {name:?}; expected bias \
                         or one of {}",
                        SignalId::names()
                    ))
                })?;
                b.set_gate(k, i, v as f32);
            }
            for (name, v) in e.shift {
                let g = GainId::parse(&name).ok_or_else(|| {
                    bad(format!(
                        "blend.{k}.shift.{name}: no gain is named {name:?}; expected one of {}",
                        GainId::names()
                    ))
                })?;
                b.set_shift(k, g, v as f32);
            }
        }
        Ok(b)
    }
}
