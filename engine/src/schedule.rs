//! The gain schedule: a gain table whose gains follow the sensed signals ([`crate::senses`]).
//! Each step the controller runs on
//!
//! `gain = clamp(table's gain + Σ_s Δ[gain][s] · signal_s, the gain's bounds)`
//!
//! so that one table can walk like the step specialist after a stumble and like the slope
//! walker when pitched down. A table's Δ sit beside its gains ([`crate::Gains::schedule`]) and
//! travel with them everywhere a table goes (files, batches, lanes, the GPU). A zero schedule
//! is the fixed table, bit for bit: a lane none of whose Δ is non-zero runs its table's own
//! gains, untouched.
//!
//! In a file it is a `[schedule]` table of gains, each a table of signals:
//!
//! ```toml
//! knee_swing_offset = 0.3
//! [schedule]
//! knee_swing_offset = { stumble = 0.25 }
//! u0 = { pitch = -6.0, load_shift = 2.0 }
//! ```
//!
//! Bounds: a Δ is finite and moves its gain by at most the gain's whole range at the signal's
//! [`crate::senses::Signal::scale`]; the two switches (`stumble_literal`, `knee_touchdown`) are
//! not continuous and cannot be scheduled.

use crate::gains::GainLanes;
use crate::real::{LaneMask, LaneU32, Real};
use crate::state::NSIGNALS;

pub use crate::gains::{
    Schedule, ScheduleOf, UNSCHEDULABLE, ZERO, delta_limit, is_zero, scheduled, table, validate,
};

/// The lanes whose schedule has a non-zero Δ (the sign bit aside).
#[inline(always)]
pub fn active<R: Real>(s: &ScheduleOf<R>) -> R::Mask {
    let mut bits = R::U32::splat(0);
    for d in s.0.iter().flatten() {
        bits = bits | d.to_bits();
    }
    (bits & R::U32::splat(0x7fff_ffff)).nonzero()
}

/// The gains the controller runs on this step: `g` itself when no lane has a schedule, else
/// `scratch` with every gain scheduled by `sensed` in the lanes that have one and the table's
/// own in the others (`scratch`'s schedule is left as it was: the controller does not read it).
#[inline(always)]
pub fn schedule_gains<'a, R: Real>(
    g: &'a GainLanes<R>,
    sensed: &[R; NSIGNALS],
    scratch: &'a mut GainLanes<R>,
) -> &'a GainLanes<R> {
    let on = active::<R>(&g.schedule);
    if !on.any() {
        return g;
    }
    g.scheduled_into(sensed, on, scratch);
    scratch
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Gains;
    use crate::gains::GainId;
    use crate::real::Lanes;
    use crate::senses::SignalId;

    #[test]
    fn a_zero_schedule_gives_the_table_itself() {
        let g = Gains::default().lanes();
        let mut scratch = GainLanes::<f32>::default();
        let out = schedule_gains(&g, &[0.3, -2.0, 1.0, 0.5], &mut scratch);
        assert!(std::ptr::eq(out, &g));
    }

    #[test]
    fn a_schedule_moves_each_gain_by_its_deltas_and_stops_at_its_bounds() {
        let mut t = Gains::default();
        t.schedule.set(GainId::u0, SignalId::Pitch, -10.0);
        t.schedule.set(GainId::u0, SignalId::Stumble, 2.0);
        t.schedule
            .set(GainId::knee_swing_offset, SignalId::Stumble, 100.0);
        let g = t.lanes();
        let mut scratch = GainLanes::<f32>::default();
        let out = *schedule_gains(&g, &[0.1, 0.0, 1.5, 0.0], &mut scratch);
        assert_eq!(out.u0, 8.5 + (-10.0 * 0.1 + 0.0 * 0.0) + 2.0 * 1.5);
        assert_eq!(
            out.knee_swing_offset, 2.0,
            "clamped to the gain's upper bound"
        );
        assert_eq!(out.k_tsr, t.k_tsr, "an unscheduled gain is the table's");
    }

    #[test]
    fn only_the_lanes_with_a_schedule_are_scheduled() {
        let mut t = Gains::default();
        t.schedule.set(GainId::k_tr, SignalId::LoadShift, 3.0);
        let plain = Gains::default();
        let mut g = GainLanes::<Lanes<4>>::default();
        for (lane, table) in [plain, t, plain, t].iter().enumerate() {
            let words: &[f32] = bytemuck::cast_slice(std::slice::from_ref(table));
            let dst: &mut [f32] = bytemuck::cast_slice_mut(std::slice::from_mut(&mut g));
            for (w, x) in words.iter().enumerate() {
                dst[w * 4 + lane] = *x;
            }
        }
        let sensed = [
            Lanes([0.0; 4]),
            Lanes([0.0; 4]),
            Lanes([0.0; 4]),
            Lanes([0.5; 4]),
        ];
        let mut scratch = GainLanes::<Lanes<4>>::default();
        let out = schedule_gains(&g, &sensed, &mut scratch);
        assert_eq!(out.k_tr.0, [5.8, 5.8 + 1.5, 5.8, 5.8 + 1.5]);
        assert_eq!(out.u0.0, [8.5; 4]);
    }

    #[test]
    fn bad_deltas_name_their_field() {
        let mut s = ZERO;
        s.set(GainId::u0, SignalId::Pitch, f32::NAN);
        let e = validate(&s).unwrap_err();
        assert_eq!(e.field, "schedule.u0.pitch");
        s.set(GainId::u0, SignalId::Pitch, 1e6);
        assert!(validate(&s).unwrap_err().message.contains("outside"));
        s.set(GainId::u0, SignalId::Pitch, 0.0);
        s.set(GainId::knee_touchdown, SignalId::Stumble, 0.1);
        assert!(validate(&s).unwrap_err().message.contains("switch"));
    }
}
