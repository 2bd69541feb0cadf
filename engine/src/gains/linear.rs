//! The linear gain schedule's Δ, part of a gain table: per gain, one Δ per sensed signal, so
//! that `gain = clamp(table + Σ signal·Δ, bounds)` (the stage that applies them:
//! [`crate::schedule`]).

use super::{GainId, NGAINS};
use crate::model::ModelError;
use crate::real::Real;
use crate::senses::SignalId;
use crate::state::NSIGNALS;
use serde::{Deserialize, Serialize};

/// A table's schedule: Δ per gain (in table order) per signal (in [`SignalId`] order). (A
/// struct, not an alias of the array: rustc 1.95 ICEs on `..base` updates of a struct with a
/// field typed by such an alias.)
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScheduleOf<R>(pub [[R; NSIGNALS]; NGAINS]);

/// One instance's schedule.
pub type Schedule = ScheduleOf<f32>;

impl<R: Real> Default for ScheduleOf<R> {
    fn default() -> Self {
        Self([[R::splat(0.0); NSIGNALS]; NGAINS])
    }
}

// SAFETY: `repr(C)` over an array of `f32` or `Lanes<N>` (`[f32; N]`): no padding, any bits.
unsafe impl bytemuck::Zeroable for ScheduleOf<f32> {}
unsafe impl bytemuck::Pod for ScheduleOf<f32> {}
unsafe impl<const N: usize> bytemuck::Zeroable for ScheduleOf<crate::real::Lanes<N>> {}
unsafe impl<const N: usize> bytemuck::Pod for ScheduleOf<crate::real::Lanes<N>> {}

impl Schedule {
    /// Δ of `gain` on `signal`.
    pub fn get(&self, gain: GainId, signal: SignalId) -> f32 {
        self.0[gain as usize][signal as usize]
    }
    /// Sets Δ of `gain` on `signal`.
    pub fn set(&mut self, gain: GainId, signal: SignalId, d: f32) {
        self.0[gain as usize][signal as usize] = d;
    }
    /// The Δ that are not zero (−0 is zero; NaN is not), as (gain, signal, Δ) in table and
    /// signal order: the one scan that every "has it a schedule?" reads.
    pub fn deltas(&self) -> impl Iterator<Item = (GainId, SignalId, f32)> + '_ {
        GainId::ALL
            .iter()
            .flat_map(move |&g| SignalId::ALL.map(|s| (g, s, self.get(g, s))))
            .filter(|&(_, _, d)| d != 0.0)
    }
    /// The gains some Δ moves, once each, in table order.
    pub fn moved_gains(&self) -> Vec<GainId> {
        let mut out: Vec<GainId> = Vec::new();
        for (g, _, _) in self.deltas() {
            if out.last() != Some(&g) {
                out.push(g);
            }
        }
        out
    }
}

/// The gains that cannot be scheduled: switches between two readings of the paper.
pub const UNSCHEDULABLE: [GainId; 2] = [GainId::stumble_literal, GainId::knee_touchdown];

/// The empty schedule: the fixed table.
pub const ZERO: Schedule = ScheduleOf([[0.0; NSIGNALS]; NGAINS]);

/// True when no Δ is non-zero (−0 counts as zero).
pub fn is_zero(s: &Schedule) -> bool {
    s.deltas().next().is_none()
}

/// The largest |Δ| of gain `gain` on signal `signal`: the gain's range at the signal's scale.
pub fn delta_limit(gain: GainId, signal: SignalId) -> f32 {
    let (lo, hi) = gain.bounds();
    (hi - lo) / signal.signal().scale
}

/// Checks every Δ: finite, within [`delta_limit`], and not on an [`UNSCHEDULABLE`] gain. The
/// field is named `schedule.<gain>.<signal>`.
pub fn validate(s: &Schedule) -> Result<(), ModelError> {
    for (gain, signal, d) in s.deltas() {
        let field = format!("schedule.{gain}.{signal}");
        if !d.is_finite() {
            return Err(ModelError {
                field,
                message: format!("{d} must be a finite number"),
            });
        }
        if UNSCHEDULABLE.contains(&gain) {
            return Err(ModelError {
                field,
                message: format!(
                    "{gain} is a switch between two rules, not a gain that can follow a \
                     signal; schedulable: every gain but {}",
                    UNSCHEDULABLE.map(|g| g.name()).join(" and ")
                ),
            });
        }
        let limit = delta_limit(gain, signal);
        if d.abs() > limit {
            return Err(ModelError {
                field,
                message: format!(
                    "{d} is outside [-{limit}, {limit}] (the gain's whole range at \
                     {signal} = {} {})",
                    signal.signal().scale,
                    signal.signal().unit
                ),
            });
        }
    }
    Ok(())
}

/// Per gain, which of its words are non-zero in some lane of a table: bit `s` its Δ on signal
/// `s`, bit [`BLEND_TERM`] some gate's shift of it. The schedule stage adds only those: a word
/// that is ±0 in every lane adds ±0, which leaves the sum as it is (see [`linear`]).
pub type ScheduleTerms = [u32; NGAINS];

/// The bit of [`ScheduleTerms`] that says a gain has a blend shift.
pub const BLEND_TERM: u32 = 1 << NSIGNALS;

/// One gain scheduled: `clamp(base + Σ_s Δ_s · signal_s, lo, hi)` (the products summed in
/// signal order; `terms` names the non-zero ones, [`ScheduleTerms`]).
#[inline(always)]
pub fn scheduled<R: Real>(
    base: R,
    delta: &[R; NSIGNALS],
    sensed: &[R; NSIGNALS],
    terms: u32,
    lo: f32,
    hi: f32,
) -> R {
    linear(base, delta, sensed, terms).clamp(R::splat(lo), R::splat(hi))
}

/// `base + 0 + Σ_s Δ_s · signal_s`, the products summed in signal order, the terms `terms` does
/// not name left out. The `+ 0` makes a −0 base +0, so that no partial sum is −0 (in round to
/// nearest, `x + y` is −0 only when both are): a left-out product (±0, the signals being finite)
/// would have changed nothing, so a lane's gains do not depend on its chunk's other lanes.
#[inline(always)]
pub(super) fn linear<R: Real>(
    base: R,
    delta: &[R; NSIGNALS],
    sensed: &[R; NSIGNALS],
    terms: u32,
) -> R {
    let mut v = base + R::splat(0.0);
    for s in 0..NSIGNALS {
        if terms >> s & 1 != 0 {
            v += delta[s] * sensed[s];
        }
    }
    v
}

/// Serde for a [`Schedule`] as a table of gains, each a table of signals, listing the non-zero
/// Δ only (in table and signal order).
pub mod table {
    use super::*;
    use serde::{Deserializer, Serializer};
    use std::collections::BTreeMap;

    /// Writes the non-zero Δ.
    pub fn serialize<S: Serializer>(s: &Schedule, ser: S) -> Result<S::Ok, S::Error> {
        let mut out: Vec<(&str, Vec<(&str, f32)>)> = Vec::new();
        for &gain in GainId::ALL {
            let row: Vec<(&str, f32)> = SignalId::ALL
                .iter()
                .map(|&sig| (sig.name(), s.get(gain, sig)))
                .filter(|(_, d)| *d != 0.0)
                .collect();
            if !row.is_empty() {
                out.push((gain.name(), row));
            }
        }
        use serde::ser::SerializeMap;
        let mut map = ser.serialize_map(Some(out.len()))?;
        for (gain, row) in out {
            map.serialize_entry(gain, &Row(row))?;
        }
        map.end()
    }

    struct Row<'a>(Vec<(&'a str, f32)>);
    impl Serialize for Row<'_> {
        fn serialize<S: Serializer>(&self, ser: S) -> Result<S::Ok, S::Error> {
            use serde::ser::SerializeMap;
            let mut map = ser.serialize_map(Some(self.0.len()))?;
            for (k, v) in &self.0 {
                map.serialize_entry(k, v)?;
            }
            map.end()
        }
    }

    /// Reads a table of gains of signals; an unknown gain or signal is an error naming it.
    pub fn deserialize<'de, D: Deserializer<'de>>(de: D) -> Result<Schedule, D::Error> {
        let given = BTreeMap::<String, BTreeMap<String, f64>>::deserialize(de)?;
        let mut s = ZERO;
        for (gain, row) in given {
            let Some(g) = GainId::parse(&gain) else {
                return Err(serde::de::Error::custom(format!(
                    "schedule.{gain}: no gain is named {gain:?}; expected one of {}",
                    GainId::names()
                )));
            };
            for (signal, d) in row {
                let Some(sig) = SignalId::parse(&signal) else {
                    return Err(serde::de::Error::custom(format!(
                        "schedule.{gain}.{signal}: no signal is named {signal:?}; expected one of {}",
                        SignalId::names()
                    )));
                };
                s.set(g, sig, d as f32);
            }
        }
        Ok(s)
    }
}
