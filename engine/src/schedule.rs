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

use crate::Gains;
use crate::gains::GainLanes;
use crate::real::{LaneMask, LaneU32, Real};
use crate::state::{FLAG_BLENDED, FLAG_SCHEDULED, NSIGNALS};

pub use crate::gains::{
    BLEND_TERM, Blend, BlendOf, GATE_INPUTS, GATE_LIMIT, GateInput, NGATES, NO_BLEND, Schedule,
    ScheduleOf, ScheduleTerms, UNSCHEDULABLE, ZERO, blend_is_zero, blended, delta_limit,
    gate_weights, is_zero, scheduled, table, validate, validate_blend,
};
pub use crate::param::blend_words;

/// `flags` with [`FLAG_BLENDED`] set where `gains`' blend has a non-zero shift, and
/// [`FLAG_SCHEDULED`] where its schedule has a non-zero Δ or it blends; each cleared where it
/// has none: what the stepper loads beside an instance's gains.
pub fn flags_for(flags: u32, gains: &Gains) -> u32 {
    let blends = gains.blend.is_active();
    let moves = blends || !is_zero(&gains.schedule);
    let set = |f: u32, bit: u32, on: bool| if on { f | bit } else { f & !bit };
    set(set(flags, FLAG_SCHEDULED, moves), FLAG_BLENDED, blends)
}

/// Which words of a table (one instance's, or a chunk's lanes') are non-zero in some lane: the
/// terms the schedule stage adds ([`ScheduleTerms`]; −0 counts as zero, NaN as non-zero).
pub fn schedule_terms<R: Real>(g: &GainLanes<R>) -> ScheduleTerms {
    let nonzero = |x: R| !x.eq(R::splat(0.0)).all();
    std::array::from_fn(|gain| {
        let mut bits = 0;
        for (s, &d) in g.schedule.0[gain].iter().enumerate() {
            bits |= u32::from(nonzero(d)) << s;
        }
        if g.blend.shift.iter().any(|row| nonzero(row[gain])) {
            bits |= BLEND_TERM;
        }
        bits
    })
}

/// The gains the controller runs on this step: `g` itself when no lane has a schedule or a
/// blend, else `scratch` with every gain scheduled by `sensed` in the lanes that have one (their
/// `flags` carry [`FLAG_SCHEDULED`]; blended too where they carry [`FLAG_BLENDED`]) and the
/// table's own in the others (`scratch`'s schedule and blend are left as they were: the
/// controller does not read them).
#[inline(always)]
pub fn schedule_gains<'a, R: Real>(
    g: &'a GainLanes<R>,
    flags: R::U32,
    terms: &ScheduleTerms,
    sensed: &[R; NSIGNALS],
    scratch: &'a mut GainLanes<R>,
) -> &'a GainLanes<R> {
    let on = (flags & R::U32::splat(FLAG_SCHEDULED)).nonzero();
    if !on.any() {
        return g;
    }
    let blended = (flags & R::U32::splat(FLAG_BLENDED)).nonzero();
    g.scheduled_into(sensed, terms, on, blended, scratch);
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
        let flags = flags_for(FLAG_SCHEDULED | FLAG_BLENDED, &Gains::default());
        assert_eq!(
            flags, 0,
            "the flag is derived from the gains, not kept from the caller"
        );
        let out = schedule_gains(
            &g,
            flags,
            &schedule_terms(&g),
            &[0.3, -2.0, 1.0, 0.5, 0.04, 0.01, 0.03],
            &mut scratch,
        );
        assert!(std::ptr::eq(out, &g));
    }

    #[test]
    fn the_flag_is_set_by_any_nonzero_delta_and_only_by_one() {
        let mut t = Gains::default();
        assert_eq!(flags_for(5, &t), 5);
        t.schedule.set(GainId::k_tr, SignalId::LoadShift, -0.0);
        assert_eq!(flags_for(5, &t), 5, "−0 is zero");
        t.schedule.set(GainId::k_tr, SignalId::LoadShift, 1e-30);
        assert_eq!(flags_for(5, &t), 5 | FLAG_SCHEDULED);
        t.schedule.set(GainId::k_tr, SignalId::LoadShift, 0.0);
        t.schedule
            .set(GainId::ALL[NGAINS - 1], SignalId::ALL[NSIGNALS - 1], 0.5);
        assert_eq!(flags_for(0, &t), FLAG_SCHEDULED, "the last word counts too");
        let mut b = Gains::default();
        b.blend.set_gate(1, GateInput::Bias, 1.0);
        assert_eq!(flags_for(5, &b), 5, "a gate without a shift blends nothing");
        b.blend.set_shift(NGATES - 1, GainId::ALL[NGAINS - 1], -0.0);
        assert_eq!(flags_for(5, &b), 5, "−0 is zero");
        b.blend.set_shift(NGATES - 1, GainId::ALL[NGAINS - 1], 0.5);
        assert_eq!(flags_for(0, &b), FLAG_SCHEDULED | FLAG_BLENDED);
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
        let flags = flags_for(0, &t);
        let out = *schedule_gains(
            &g,
            flags,
            &schedule_terms(&g),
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
        let out = schedule_gains(&g, flags, &schedule_terms(&g), &sensed, &mut scratch);
        assert_eq!(out.k_tr.0, [5.8, 5.8 + 1.5, 5.8, 5.8 + 1.5]);
        assert_eq!(out.u0.0, [8.5; 4]);
    }

    #[test]
    fn a_lanes_gains_do_not_depend_on_the_terms_its_chunk_adds_for_other_lanes() {
        // Lane 0 schedules u0 only, its w_ij a −0 with no Δ; lane 1 schedules w_ij too (and a
        // blend shift), so the chunk adds w_ij's terms for both lanes. Lane 0's gains are what it
        // gets alone, where its own terms alone are added: bit for bit, the −0 included.
        let mut alone = Gains {
            w_ij: -0.0,
            ..Gains::default()
        };
        alone.schedule.set(GainId::u0, SignalId::Pitch, 2.0);
        let mut other = alone;
        other.schedule.set(GainId::w_ij, SignalId::LoadShift, 1.0);
        other.blend.set_gate(0, GateInput::Bias, 1.0);
        other.blend.set_shift(0, GainId::w_ij, 0.5);
        let mut sensed_one = [0.0; NSIGNALS];
        sensed_one[SignalId::Pitch as usize] = 0.1;
        sensed_one[SignalId::LoadShift as usize] = 0.5;
        let g1 = alone.lanes();
        let mut scratch = GainLanes::<f32>::default();
        let one = *schedule_gains(
            &g1,
            flags_for(0, &alone),
            &schedule_terms(&g1),
            &sensed_one,
            &mut scratch,
        );
        let mut g = GainLanes::<Lanes<2>>::default();
        for (lane, table) in [alone, other].iter().enumerate() {
            let words: &[f32] = bytemuck::cast_slice(std::slice::from_ref(table));
            let dst: &mut [f32] = bytemuck::cast_slice_mut(std::slice::from_mut(&mut g));
            for (w, x) in words.iter().enumerate() {
                dst[w * 2 + lane] = *x;
            }
        }
        let terms = schedule_terms(&g);
        assert_eq!(
            terms[GainId::w_ij as usize],
            1 << SignalId::LoadShift as usize | BLEND_TERM
        );
        let sensed = sensed_one.map(|v| Lanes([v; 2]));
        let flags = crate::real::U32Lanes([flags_for(0, &alone), flags_for(0, &other)]);
        let mut scratch = GainLanes::<Lanes<2>>::default();
        let both = schedule_gains(&g, flags, &terms, &sensed, &mut scratch);
        let words = |x: &[f32]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        let one_words: &[f32] = bytemuck::cast_slice(std::slice::from_ref(&one));
        let both_words: &[f32] = bytemuck::cast_slice(std::slice::from_ref(both));
        let lane0: Vec<f32> = both_words.iter().step_by(2).copied().collect();
        assert_eq!(words(&lane0[..NGAINS]), words(&one_words[..NGAINS]));
        assert_eq!(
            one.w_ij.to_bits(),
            0.0f32.to_bits(),
            "a −0 base is read as +0"
        );
        assert_eq!(
            both.w_ij.0[1], 1.0,
            "lane 1: its Δ (1 × 0.5) and its open gate's shift (0.5)"
        );
    }

    #[test]
    fn a_blend_weighs_each_table_in_by_its_gate_and_stops_at_the_bounds() {
        // Gate 0 on the stumbles: shut at 0, open past 0.5 stumbles, a smooth step between.
        let mut t = Gains::default();
        t.blend
            .set_gate(0, GateInput::Signal(SignalId::Stumble), 2.0);
        t.blend.set_shift(0, GainId::knee_swing_offset, 0.3);
        t.blend.set_shift(0, GainId::u0, -2.0);
        // Gate 1 always open, pushing k_fr past its upper bound.
        t.blend.set_gate(1, GateInput::Bias, 5.0);
        t.blend.set_shift(1, GainId::k_fr, 499.0);
        let flags = flags_for(0, &t);
        assert_eq!(flags, FLAG_SCHEDULED | FLAG_BLENDED);
        let g = t.lanes();
        let run = |stumble: f32| {
            let mut sensed = [0.0; NSIGNALS];
            sensed[SignalId::Stumble as usize] = stumble;
            let mut scratch = GainLanes::<f32>::default();
            *schedule_gains(&g, flags, &schedule_terms(&g), &sensed, &mut scratch)
        };
        let shut = run(0.0);
        assert_eq!(
            shut.knee_swing_offset, t.knee_swing_offset,
            "shut: the table"
        );
        assert_eq!(shut.u0, t.u0);
        assert_eq!(
            shut.k_fr, 500.0,
            "the open gate's shift, clamped to the bound"
        );
        let open = run(3.0);
        assert_eq!(
            open.knee_swing_offset,
            t.knee_swing_offset + 0.3,
            "open: the other table"
        );
        assert_eq!(open.u0, t.u0 - 2.0);
        let half = run(0.25);
        assert_eq!(
            half.u0,
            t.u0 + 0.5 * -2.0,
            "t = 0.5: the smooth step is 0.5"
        );
        let quarter = run(0.125);
        let w = 0.25f32 * 0.25 * (3.0 - 0.5);
        assert_eq!(quarter.u0, t.u0 + w * -2.0);
        assert_eq!(
            quarter.k_tsr, t.k_tsr,
            "a gain no gate shifts is the table's"
        );
    }

    #[test]
    fn a_blend_and_a_schedule_add() {
        let mut t = Gains::default();
        t.schedule.set(GainId::u0, SignalId::Pitch, -10.0);
        t.blend.set_gate(0, GateInput::Bias, 1.0);
        t.blend.set_shift(0, GainId::u0, 3.0);
        let g = t.lanes();
        let mut sensed = [0.0; NSIGNALS];
        sensed[SignalId::Pitch as usize] = 0.1;
        let mut scratch = GainLanes::<f32>::default();
        let out = schedule_gains(
            &g,
            flags_for(0, &t),
            &schedule_terms(&g),
            &sensed,
            &mut scratch,
        );
        assert_eq!(out.u0, 8.5 + -10.0 * 0.1 + 3.0);
    }

    #[test]
    fn only_the_lanes_with_a_blend_are_blended() {
        // Lanes 0 and 2 a schedule alone, lane 1 a blend, lane 3 both: the schedule-only lanes
        // come out as scheduling alone gives them, bit for bit.
        let mut sched = Gains::default();
        sched.schedule.set(GainId::k_tr, SignalId::LoadShift, 3.0);
        let mut blend = Gains::default();
        blend.blend.set_gate(0, GateInput::Bias, 1.0);
        blend.blend.set_shift(0, GainId::k_tr, 1.0);
        let mut both = sched;
        both.blend = blend.blend;
        let tables = [sched, blend, sched, both];
        let mut g = GainLanes::<Lanes<4>>::default();
        for (lane, table) in tables.iter().enumerate() {
            let words: &[f32] = bytemuck::cast_slice(std::slice::from_ref(table));
            let dst: &mut [f32] = bytemuck::cast_slice_mut(std::slice::from_mut(&mut g));
            for (w, x) in words.iter().enumerate() {
                dst[w * 4 + lane] = *x;
            }
        }
        let mut sensed = [Lanes([0.0; 4]); NSIGNALS];
        sensed[SignalId::LoadShift as usize] = Lanes([0.5; 4]);
        let flags = crate::real::U32Lanes(tables.map(|t| flags_for(0, &t)));
        let mut scratch = GainLanes::<Lanes<4>>::default();
        let out = schedule_gains(&g, flags, &schedule_terms(&g), &sensed, &mut scratch);
        assert_eq!(
            out.k_tr.0,
            [5.8 + 1.5, 5.8 + 1.0, 5.8 + 1.5, 5.8 + 1.5 + 1.0]
        );
    }

    #[test]
    fn a_blend_reads_and_writes_by_gate_and_names_its_bad_fields() {
        let text = "u0 = 9.0\n[blend.1]\ngate = { bias = -0.5, stumble = 2.0 }\n\
                    shift = { knee_swing_offset = 0.2, u0 = 3.0 }\n";
        let g = Gains::parse(text, false).unwrap();
        assert_eq!(g.blend.gate(1, GateInput::Bias), -0.5);
        assert_eq!(g.blend.gate(1, GateInput::Signal(SignalId::Stumble)), 2.0);
        assert_eq!(g.blend.shift(1, GainId::u0), 3.0);
        assert_eq!(g.blend.gate(0, GateInput::Bias), 0.0);
        let back = Gains::parse(&toml::to_string(&g).unwrap(), false).unwrap();
        assert_eq!(back, g, "written and read back");
        let json = Gains::parse(&serde_json::to_string(&g).unwrap(), true).unwrap();
        assert_eq!(json, g);
        assert!(
            !toml::to_string(&Gains::default())
                .unwrap()
                .contains("blend"),
            "no blend, no [blend]"
        );
        for (bad, field) in [
            ("[blend.3]\ngate = { bias = 1.0 }\n", "blend.3"),
            ("[blend.01]\ngate = { bias = 1.0 }\n", "blend.01"),
            ("[blend.0]\ngate = { pich = 1.0 }\n", "blend.0.gate.pich"),
            ("[blend.0]\nshift = { u1 = 1.0 }\n", "blend.0.shift.u1"),
            ("[blend.0]\nshifts = { u0 = 1.0 }\n", "shifts"),
            ("[blend.0]\ngate = { bias = 11.0 }\n", "blend.0.gate.bias"),
            (
                "[blend.0]\ngate = { stumble = 6.0 }\n",
                "blend.0.gate.stumble",
            ),
            ("[blend.2]\nshift = { u0 = 50.0 }\n", "blend.2.shift.u0"),
            (
                "[blend.0]\nshift = { knee_touchdown = 1.0 }\n",
                "blend.0.shift.knee_touchdown",
            ),
            ("[blend.0]\nshift = { u0 = nan }\n", "blend.0.shift.u0"),
        ] {
            let e = Gains::parse(bad, false).unwrap_err();
            assert!(
                e.field.contains(field) || e.message.contains(field),
                "{bad:?}: {e:?} names no {field}"
            );
        }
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
