//! The lane-batched CPU step against the scalar reference: bitwise the same final state, neural
//! state and metrics for every instance, on every instruction set this CPU runs, whatever the other
//! lanes hold and however many threads run them.
//!
//! The batch mixes everything a lane can be doing, so that each masked branch of the step is
//! taken in some lanes and not in others of the same chunk: random terrains of every difficulty
//! (slopes, steps, bumps; falls, crossings, stops), the three controllers, a fixed base, reflex
//! subsets, the stop-when-decided flag, and instances that start already frozen.

use engine::controller::{REFLEX_ALL, REFLEX_TSR, REFLEX_VSR};
use engine::state::{
    FLAG_FIX_BASE, FLAG_STOP_WHEN_DECIDED, STATUS_CROSSED, STATUS_FELL, STATUS_FROZEN,
    STATUS_STOPPED,
};
use engine::{
    Batch, ControllerKind, EpisodeSetup, Gains, InstanceParams, LaneWidth, Model, ModelConsts,
    step_batch, step_batch_lanes,
};
use terrains::TerrainSet;

fn mixed_batch(n: usize) -> (ModelConsts, TerrainSet, Vec<EpisodeSetup>) {
    let c = ModelConsts::from_model(&Model::default());
    let profiles: Vec<_> = (0..24)
        .map(|i| terrains::random_profile(500 + i as u64, (i % 8) as f32 / 7.0))
        .collect();
    let set = TerrainSet::pack(&profiles);
    let setups = (0..n)
        .map(|i| {
            let controller = match i % 11 {
                3 => ControllerKind::Stand,
                7 => ControllerKind::None,
                _ => ControllerKind::Cpg,
            };
            let mut flags = 0;
            if i % 13 == 5 {
                flags |= FLAG_FIX_BASE;
            }
            if i % 2 == 0 {
                flags |= FLAG_STOP_WHEN_DECIDED;
            }
            let reflexes = match i % 5 {
                1 => REFLEX_TSR,
                2 => REFLEX_TSR | REFLEX_VSR,
                _ => REFLEX_ALL,
            };
            let params = InstanceParams {
                terrain: (i % profiles.len()) as u32,
                controller: controller as u32,
                flags,
                reflexes,
            };
            let mut gains = Gains {
                k_tr: 4.0 + 0.1 * (i % 7) as f32,
                knee_touchdown: (i % 3 == 0) as u32 as f32,
                ..Gains::default()
            };
            // A gain schedule on some, so that a chunk mixes scheduled lanes with fixed ones.
            if i % 6 == 4 {
                use engine::GainId;
                use engine::senses::SignalId;
                gains.schedule.set(GainId::u0, SignalId::Pitch, -8.0);
                gains
                    .schedule
                    .set(GainId::knee_swing_offset, SignalId::Stumble, 0.2);
                gains.schedule.set(GainId::k_tr, SignalId::LoadShift, 1.5);
                gains
                    .schedule
                    .set(GainId::torque_gain, SignalId::PitchRate, 0.3);
            }
            // A blend on others (and on half of the scheduled ones too): gates on the pitch and
            // the stumbles, one left between shut and open, weighing in shifts of the swing, the
            // drive and the extensor.
            if i % 6 == 1 || i % 12 == 4 {
                use engine::GainId;
                use engine::schedule::GateInput;
                use engine::senses::SignalId;
                let b = &mut gains.blend;
                b.set_gate(0, GateInput::Bias, 0.2);
                b.set_gate(0, GateInput::Signal(SignalId::Stumble), 0.6);
                b.set_shift(0, GainId::knee_swing_offset, 0.15);
                b.set_shift(0, GainId::u0, 2.0);
                b.set_gate(2, GateInput::Signal(SignalId::Pitch), -8.0);
                b.set_shift(2, GainId::p_e, 0.03);
            }
            // Half start 0.8 m before the goal line, so that crossings and stops happen too.
            let x = if i % 4 < 2 {
                set.goal_x(params.terrain as usize) - 0.8
            } else {
                0.0
            };
            let mut s = EpisodeSetup::standing(&c, &set, params, gains, x, (i % 8) as f32 / 8.0);
            if i % 17 == 9 {
                s.state.status = STATUS_FELL;
            }
            // The world's disturbances, mixed in one batch: friction, payload and pushes of
            // either sign at times that fall inside the runs.
            if i % 3 == 1 {
                s.disturbance = s.disturbance.with_friction(0.3 + 0.1 * (i % 6) as f32);
            }
            if i % 5 == 3 {
                s.disturbance = s.disturbance.with_payload(0.4 * (i % 4) as f32 - 0.2);
            }
            if i % 4 == 2 {
                let push = engine::Push {
                    dv: if i % 8 == 2 { 0.7 } else { -0.5 },
                    start: 0.01 * (i % 9) as f32,
                    duration: 0.05,
                };
                s.disturbance = s.disturbance.with_push(c.dt, push);
            }
            s
        })
        .collect();
    (c, set, setups)
}

fn assert_bitwise_equal(a: &Batch, b: &Batch, what: &str) {
    for i in 0..a.len() {
        let (sa, sb) = (&a.states[i], &b.states[i]);
        assert_eq!(
            bytemuck::bytes_of(sa),
            bytemuck::bytes_of(sb),
            "{what}: instance {i} state differs: {sa:?} vs {sb:?}"
        );
        assert_eq!(
            bytemuck::bytes_of(&a.neural[i]),
            bytemuck::bytes_of(&b.neural[i]),
            "{what}: instance {i} neural state differs"
        );
        assert_eq!(
            bytemuck::bytes_of(&a.metrics[i]),
            bytemuck::bytes_of(&b.metrics[i]),
            "{what}: instance {i} metrics differ"
        );
    }
}

#[test]
fn lanes_match_scalar_bit_for_bit() {
    let (c, set, setups) = mixed_batch(150);
    let steps = 10_000;
    let mut scalar = Batch::from_setups(&setups);
    step_batch(&c, &set, &mut scalar, steps);
    // The batch must exercise what the lanes mask: falls, crossings, early stops, the lot.
    let count = |bit: u32| scalar.states.iter().filter(|s| s.status & bit != 0).count();
    assert!(count(STATUS_FELL) >= 10, "falls: {}", count(STATUS_FELL));
    assert!(
        count(STATUS_CROSSED) >= 10,
        "crossings: {}",
        count(STATUS_CROSSED)
    );
    assert!(
        count(STATUS_STOPPED) >= 1,
        "stops: {}",
        count(STATUS_STOPPED)
    );
    let running = scalar
        .states
        .iter()
        .filter(|s| s.status & STATUS_FROZEN == 0)
        .count();
    assert!(running >= 10, "still running at the end: {running}");
    let mut tested = 0;
    for width in [LaneWidth::Sse2, LaneWidth::Avx2, LaneWidth::Avx512] {
        if !width.supported() {
            eprintln!("skipping {}: not on this CPU", width.describe());
            continue;
        }
        let mut lanes = Batch::from_setups(&setups);
        step_batch_lanes(&c, &set, &mut lanes, steps, width);
        assert_bitwise_equal(&scalar, &lanes, width.describe());
        tested += 1;
    }
    assert!(tested >= 1);
}

#[test]
fn lanes_continue_a_run_in_pieces_as_the_scalar_path_does() {
    // Two calls of 1500 steps each (the batch's state carried between them) equal 3000 at once,
    // and equal the scalar path: a lane refilled mid-run picks up where its instance stopped.
    let (c, set, setups) = mixed_batch(40);
    let width = LaneWidth::detect();
    let mut whole = Batch::from_setups(&setups);
    step_batch(&c, &set, &mut whole, 3000);
    let mut pieces = Batch::from_setups(&setups);
    step_batch_lanes(&c, &set, &mut pieces, 1500, width);
    step_batch_lanes(&c, &set, &mut pieces, 1500, width);
    assert_bitwise_equal(&whole, &pieces, "in pieces");
    let mut none = Batch::from_setups(&setups);
    step_batch_lanes(&c, &set, &mut none, 0, width);
    assert_bitwise_equal(&Batch::from_setups(&setups), &none, "zero steps");
}

#[test]
fn lanes_are_thread_count_invariant() {
    let (c, set, setups) = mixed_batch(70);
    let width = LaneWidth::detect();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let mut b = Batch::from_setups(&setups);
        pool.install(|| step_batch_lanes(&c, &set, &mut b, 2500, width));
        b
    };
    let one = run(1);
    assert_bitwise_equal(&one, &run(2), "2 threads");
    assert_bitwise_equal(&one, &run(3), "3 threads");
}

#[test]
fn a_batch_smaller_than_a_chunk_runs_every_instance() {
    let (c, set, setups) = mixed_batch(3);
    let mut scalar = Batch::from_setups(&setups);
    step_batch(&c, &set, &mut scalar, 800);
    let mut lanes = Batch::from_setups(&setups);
    step_batch_lanes(&c, &set, &mut lanes, 800, LaneWidth::detect());
    assert_bitwise_equal(&scalar, &lanes, "3 instances");
    assert!(lanes.states.iter().any(|s| s.steps == 800));
}

#[test]
fn a_fixed_table_beside_scheduled_lanes_runs_bit_for_bit_as_without_them() {
    // The mixed batch's scheduled and blended instances, with their schedules and blends
    // removed, and the rest as they are: every instance that had neither ends bitwise where it
    // did beside the others (a zero schedule and blend are the fixed table), and the others end
    // elsewhere.
    let (c, set, setups) = mixed_batch(96);
    let unscheduled: Vec<_> = setups
        .iter()
        .map(|s| {
            let mut s = *s;
            s.gains.schedule = engine::schedule::ZERO;
            s.gains.blend = engine::schedule::NO_BLEND;
            s
        })
        .collect();
    let steps = 6000;
    let run = |setups: &[engine::EpisodeSetup]| {
        let mut b = Batch::from_setups(setups);
        step_batch_lanes(&c, &set, &mut b, steps, LaneWidth::detect());
        b
    };
    let (with, without) = (run(&setups), run(&unscheduled));
    let (mut moved, mut blends_moved) = (0, 0);
    for (i, s) in setups.iter().enumerate() {
        let same = bytemuck::bytes_of(&with.states[i]) == bytemuck::bytes_of(&without.states[i]);
        let blends = !engine::schedule::blend_is_zero(&s.gains.blend);
        if engine::schedule::is_zero(&s.gains.schedule) && !blends {
            assert!(same, "instance {i} has no schedule or blend but moved");
        } else if !same {
            moved += 1;
            blends_moved += usize::from(blends && engine::schedule::is_zero(&s.gains.schedule));
        }
    }
    assert!(
        moved >= 10,
        "only {moved} scheduled instances differ from their fixed tables"
    );
    assert!(
        blends_moved >= 5,
        "only {blends_moved} blended instances differ from their fixed tables"
    );
}
