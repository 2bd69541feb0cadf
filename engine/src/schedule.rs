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
use crate::state::{FLAG_SCHEDULED, NSIGNALS};

pub use crate::gains::{
    Schedule, ScheduleOf, UNSCHEDULABLE, ZERO, delta_limit, is_zero, scheduled, table, validate,
};

/// `flags` with [`FLAG_SCHEDULED`] set where `schedule` has a non-zero Δ and cleared where it
/// has none: what the stepper loads beside an instance's gains.
pub fn flags_for(flags: u32, schedule: &Schedule) -> u32 {
    if is_zero(schedule) {
        flags & !FLAG_SCHEDULED
    } else {
        flags | FLAG_SCHEDULED
    }
}

/// The gains the controller runs on this step: `g` itself when no lane has a schedule, else
/// `scratch` with every gain scheduled by `sensed` in the lanes that have one (their `flags`
/// carry [`FLAG_SCHEDULED`]) and the table's own in the others (`scratch`'s schedule is left as
/// it was: the controller does not read it).
#[inline(always)]
pub fn schedule_gains<'a, R: Real>(
    g: &'a GainLanes<R>,
    flags: R::U32,
    sensed: &[R; NSIGNALS],
    scratch: &'a mut GainLanes<R>,
) -> &'a GainLanes<R> {
    let on = (flags & R::U32::splat(FLAG_SCHEDULED)).nonzero();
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
    use crate::gains::{GainId, NGAINS};
    use crate::real::Lanes;
    use crate::senses::SignalId;

    #[test]
    fn a_zero_schedule_gives_the_table_itself() {
        let g = Gains::default().lanes();
        let mut scratch = GainLanes::<f32>::default();
        let flags = flags_for(FLAG_SCHEDULED, &Gains::default().schedule);
        assert_eq!(
            flags, 0,
            "the flag is derived from the gains, not kept from the caller"
        );
        let out = schedule_gains(
            &g,
            flags,
            &[0.3, -2.0, 1.0, 0.5, 0.04, 0.01, 0.03],
            &mut scratch,
        );
        assert!(std::ptr::eq(out, &g));
    }

    #[test]
    fn the_flag_is_set_by_any_nonzero_delta_and_only_by_one() {
        let mut s = ZERO;
        assert_eq!(flags_for(5, &s), 5);
        s.set(GainId::k_tr, SignalId::LoadShift, -0.0);
        assert_eq!(flags_for(5, &s), 5, "−0 is zero");
        s.set(GainId::k_tr, SignalId::LoadShift, 1e-30);
        assert_eq!(flags_for(5, &s), 5 | FLAG_SCHEDULED);
        s.set(GainId::k_tr, SignalId::LoadShift, 0.0);
        s.set(GainId::ALL[NGAINS - 1], SignalId::ALL[NSIGNALS - 1], 0.5);
        assert_eq!(flags_for(0, &s), FLAG_SCHEDULED, "the last word counts too");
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
        let flags = flags_for(0, &t.schedule);
        let out = *schedule_gains(
            &g,
            flags,
            &[0.1, 0.0, 1.5, 0.0, 0.0, 0.0, 0.0],
            &mut scratch,
        );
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
        let mut sensed = [Lanes([0.0; 4]); NSIGNALS];
        sensed[SignalId::LoadShift as usize] = Lanes([0.5; 4]);
        let mut scratch = GainLanes::<Lanes<4>>::default();
        let on = FLAG_SCHEDULED;
        let flags = crate::real::U32Lanes([0, on, 0, on]);
        let out = schedule_gains(&g, flags, &sensed, &mut scratch);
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
