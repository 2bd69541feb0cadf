//! The neural controller: the Matsuoka oscillator against its known properties, the trot
//! network's phase relations, each reflex's sign, and the robot walking with Table 1.

use engine::contact::ContactForces;
use engine::controller::*;
use engine::kinematics::Kinematics;
use engine::model::hip_index;
use engine::state::{FLAG_FIX_BASE, NeuralState, shank_slot};
use engine::terrains::{Profile, TerrainSet};
use engine::{
    ControllerKind, Episode, EpisodeSetup, Gains, InstanceParams, Model, ModelConsts, NDOF,
};
use quadcpg_tests::{obstacle_sweep_state, run_watching, setup_with_state, terrain};

fn osc(g: &Gains) -> FreeOscillation {
    free_oscillator(g, 30.0, 1e-4)
}

#[test]
fn free_oscillator_period_does_not_depend_on_u0_and_amplitude_is_proportional() {
    let base = Gains::default();
    let reference = osc(&base);
    assert!(reference.oscillates);
    let p0 = reference.period_s.unwrap();
    for u0 in [2.0, 4.25, 17.0] {
        let g = Gains { u0, ..base };
        let o = osc(&g);
        let p = o.period_s.unwrap();
        assert!((p - p0).abs() < 0.005 * p0, "u0 {u0}: period {p} vs {p0}");
        let ratio = o.y_max / reference.y_max;
        assert!(
            (ratio - u0 / base.u0).abs() < 0.005 * ratio,
            "u0 {u0}: amplitude ratio {ratio}"
        );
    }
}

#[test]
fn free_oscillator_doubling_both_time_constants_doubles_the_period() {
    let g = Gains::default();
    let p1 = osc(&g).period_s.unwrap();
    let p2 = osc(&Gains {
        tau: 2.0 * g.tau,
        tau_prime: 2.0 * g.tau_prime,
        ..g
    })
    .period_s
    .unwrap();
    assert!((p2 / p1 - 2.0).abs() < 0.005, "{p1} → {p2}");
}

#[test]
fn strong_mutual_inhibition_locks_winner_take_all() {
    // |w_fe| > 1 + β: one neuron at u0/(1 + β), the other silent.
    let g = Gains {
        w_fe: -3.0,
        ..Gains::default()
    };
    let o = osc(&g);
    assert!(!o.oscillates);
    let winner = o.y_final[0].max(o.y_final[1]);
    let loser = o.y_final[0].min(o.y_final[1]);
    let expected = g.u0 / (1.0 + g.beta);
    assert!(
        (winner - expected).abs() < 1e-3 * expected,
        "winner {winner} vs {expected}"
    );
    assert_eq!(loser, 0.0);
}

#[test]
fn weak_mutual_inhibition_decays_to_rest() {
    // |w_fe| < 1 + τ/τ' (1.083 with Table 1): the symmetric fixed point
    // y = u0/(1 + β + |w_fe|) is stable. (Close to the bound the decay is slow: 0.8 decays within
    // the 15 s the measurement waits.)
    let g = Gains {
        w_fe: -0.8,
        ..Gains::default()
    };
    assert!(0.8 < 1.0 + g.tau / g.tau_prime);
    let o = osc(&g);
    assert!(!o.oscillates);
    let expected = g.u0 / (1.0 + g.beta + 0.8);
    for y in o.y_final {
        assert!((y - expected).abs() < 1e-3 * expected, "{y} vs {expected}");
    }
}

/// Runs the four coupled oscillators without feedback; returns each leg's upward crossing times
/// of u_e − u_f.
fn network_crossings(start: NeuralState, seconds: f32) -> [Vec<f32>; 4] {
    let c = ModelConsts::from_model(&Model::default());
    let g = Gains::default();
    let mut n = start;
    let (q, qd) = ([0.0f32; NDOF], [0.0f32; NDOF]);
    let (kin, contact) = (Kinematics::default(), ContactForces::default());
    let mut out: [Vec<f32>; 4] = Default::default();
    let mut prev = [0.0f32; 4];
    for step in 0..(seconds / c.dt) as usize {
        let before = n;
        cpg_controller(&c, 0, &g.lanes(), &q, &qd, &kin, &contact, &before, &mut n);
        for i in 0..4 {
            let d = n.u_e[i] - n.u_f[i];
            if prev[i] < 0.0 && d >= 0.0 {
                out[i].push(step as f32 * c.dt);
            }
            prev[i] = d;
        }
    }
    out
}

#[test]
fn trot_network_puts_diagonals_in_phase_and_the_others_half_a_cycle_apart() {
    // Start far from the trot (legs nearly in phase, with a little asymmetry); after 20 s the
    // extensor-to-extensor inhibition has pulled the network into the trot.
    let mut start = NeuralState {
        flexor_timer: [-1.0; 4],
        ..Default::default()
    };
    start.u_e = [1.0, 0.9, 0.8, 0.7];
    start.u_f = [0.0, 0.1, 0.2, 0.3];
    let x = network_crossings(start, 20.0);
    let lf = &x[0];
    let period = (lf[lf.len() - 1] - lf[lf.len() - 6]) / 5.0;
    let t0 = lf[lf.len() - 2];
    let phase_of = |leg: usize| {
        let t = x[leg]
            .iter()
            .rev()
            .find(|&&t| t <= t0 + 1e-6)
            .copied()
            .unwrap_or(f32::NAN);
        let p = ((t0 - t) / period).rem_euclid(1.0);
        p.min(1.0 - p) // distance from in-phase, in cycles (0 in phase, 0.5 antiphase)
    };
    // Tolerance: 0.03 of a cycle.
    assert!(
        phase_of(3) < 0.03,
        "LF–RH diagonal in phase: {}",
        phase_of(3)
    );
    assert!(
        (phase_of(1) - 0.5).abs() < 0.03,
        "LF–RF half a cycle: {}",
        phase_of(1)
    );
    assert!(
        (phase_of(2) - 0.5).abs() < 0.03,
        "LF–LH half a cycle: {}",
        phase_of(2)
    );
    let free = osc(&Gains::default()).period_s.unwrap();
    assert!(
        period > 0.5 * free && period < 2.0 * free,
        "network period {period} vs free {free}"
    );
}

/// Contact forces with one slot touching, carrying force `f`.
fn contact_with_leg_force(f: glam::Vec2, slot: usize) -> ContactForces {
    let mut c = ContactForces::default();
    c.forces[slot] = f;
    c.contacts = 1 << slot;
    c
}

/// One controller step from a neural state with leg 0's extensor active; returns the feeds.
fn feeds_for(
    reflexes: u32,
    q: [f32; NDOF],
    qd: [f32; NDOF],
    pitch: f32,
    contact: ContactForces,
) -> Feeds {
    let c = ModelConsts::from_model(&Model::default());
    let g = Gains::default();
    let n = trot_initial_neural(&g, 0.0); // LF, RH extensor; RF, LH flexor
    let kin = Kinematics {
        pitch,
        ..Default::default()
    };
    cpg_controller(
        &c,
        reflexes,
        &g.lanes(),
        &q,
        &qd,
        &kin,
        &contact,
        &n,
        &mut n.clone(),
    )
    .1
}

#[test]
fn vestibulospinal_response_excites_the_extensor_walking_uphill() {
    // Uphill the trunk pitches nose up (pitch > 0): θ_vsr = hip + pitch grows, and so does Feed_e.
    let q = [0.0; NDOF];
    let qd = [0.0; NDOF];
    let flat = feeds_for(
        REFLEX_TSR | REFLEX_VSR,
        q,
        qd,
        0.0,
        ContactForces::default(),
    );
    let uphill = feeds_for(
        REFLEX_TSR | REFLEX_VSR,
        q,
        qd,
        12f32.to_radians(),
        ContactForces::default(),
    );
    let without_vsr = feeds_for(
        REFLEX_TSR,
        q,
        qd,
        12f32.to_radians(),
        ContactForces::default(),
    );
    let g = Gains::default();
    for i in 0..4 {
        assert!(
            (uphill.extensor[i] - flat.extensor[i] - g.k_tsr * 12f32.to_radians()).abs() < 1e-5
        );
        assert!(uphill.flexor[i] < flat.flexor[i]);
        assert_eq!(
            without_vsr.extensor[i], flat.extensor[i],
            "tsr alone ignores the body angle"
        );
    }
}

#[test]
fn tendon_response_rises_as_a_supporting_leg_slows() {
    let load = contact_with_leg_force(glam::Vec2::new(0.0, 20.0), 0);
    let mut qd = [0.0; NDOF];
    let mut feed = |rate: f32| {
        qd[hip_index(0)] = rate;
        feeds_for(REFLEX_TR, [0.0; NDOF], qd, 0.0, load).tendon[0]
    };
    let fast = feed(-2.0);
    let slowing = feed(-0.5);
    let stopped = feed(0.0);
    assert_eq!(fast, 0.0, "θ̇ < −1: no tendon feed");
    assert!((slowing - 5.8 * 0.5).abs() < 1e-5 && (stopped - 5.8).abs() < 1e-5);
    assert!(stopped > slowing && slowing > fast);
    // An unloaded leg gets none.
    qd[hip_index(0)] = 0.0;
    assert_eq!(
        feeds_for(REFLEX_TR, [0.0; NDOF], qd, 0.0, ContactForces::default()).tendon[0],
        0.0
    );
}

#[test]
fn shank_stopped_by_obstacle_face_is_a_stumble_and_fires_the_flexor_response() {
    // The passive sweep of the contact tests, now with the CPG's flexor active on LF: the shank
    // meets the 3 cm block's face and the flexor response switches on.
    let m = Model::default();
    let c = ModelConsts::from_model(&m);
    let set = terrain("step:0.03");
    let (q, qd) = obstacle_sweep_state(&c);
    let mut setup = setup_with_state(
        InstanceParams {
            terrain: 0,
            controller: ControllerKind::Cpg as u32,
            flags: FLAG_FIX_BASE,
            reflexes: REFLEX_FR,
        },
        q,
        qd,
    );
    setup.neural = trot_initial_neural(&setup.gains, 0.5); // LF's flexor active
    let mut stumbles = 0;
    let mut fired = false;
    run_watching(&c, &set, &setup, 400, |_, r| {
        stumbles += stumbled(&setup.gains.lanes(), &r.contact, 0) as u32;
        fired |= r.feeds.flexor_response[0] > 0.0;
    });
    assert!(stumbles > 0, "the face's push is a stumble");
    assert!(fired, "the flexor response fired");
}

fn walk(reflexes: u32, seconds: f32, watch: impl FnMut(&engine::StepReport)) -> Episode {
    walk_with(Gains::default(), reflexes, seconds, watch)
}

fn walk_with(
    gains: Gains,
    reflexes: u32,
    seconds: f32,
    mut watch: impl FnMut(&engine::StepReport),
) -> Episode {
    let c = ModelConsts::from_model(&Model::default());
    let set = TerrainSet::pack(&[Profile::from_spec("flat").unwrap()]);
    let params = InstanceParams {
        terrain: 0,
        controller: ControllerKind::Cpg as u32,
        flags: 0,
        reflexes,
    };
    let setup = EpisodeSetup::standing(&c, &set, params, gains, 0.0, 0.0);
    let (end, metrics) = run_watching(&c, &set, &setup, (seconds / c.dt) as usize, |_, r| watch(r));
    Episode::from_metrics(&c, &end.state, &metrics)
}

#[test]
fn the_papers_literal_stumble_test_fires_the_extensor_response_at_flat_touchdowns() {
    // `stumble_literal = 1`: f_x beyond 1.5 kgf alone. This model's landings brake harder than
    // that, so on flat ground the extensor response fires at touchdowns (the default test, which
    // also asks f_x > |f_z|, fires none: the test above). The flexor response still never fires:
    // a leg that has landed is not lifted.
    let g = Gains {
        stumble_literal: 1.0,
        ..Gains::default()
    };
    let (mut er, mut fr) = (0, 0);
    let e = walk_with(g, REFLEX_ALL, 10.0, |r| {
        for i in 0..4 {
            er += (r.feeds.extensor_response[i] > 0.0) as u32;
            fr += (r.feeds.flexor_response[i] > 0.0) as u32;
        }
    });
    assert!(!e.fell && !e.diverged, "{e:?}");
    // About 22 ms at each of some 58 touchdowns in 10 s.
    assert!(
        (1000..5000).contains(&er),
        "{er} leg-steps of extensor response"
    );
    assert_eq!(fr, 0);
}

#[test]
fn flat_walking_with_table_1_keeps_up_at_the_papers_pace() {
    // Table 1 unchanged, all reflexes, the default model: the paper's Patrush-I walked with a
    // 0.8 s period at 0.6 m/s. Target: period within ±25 % of 0.8 s, speed ≥ 0.3 m/s, no fall;
    // and on flat ground no step is a stumble.
    let mut stumbles = 0;
    let e = walk(REFLEX_ALL, 10.0, |r| {
        for i in 0..4 {
            stumbles +=
                (r.feeds.flexor_response[i] > 0.0 || r.feeds.extensor_response[i] > 0.0) as u32;
        }
    });
    assert!(!e.fell && !e.diverged, "{e:?}");
    assert!(e.speed_mps >= 0.3, "speed {} m/s", e.speed_mps);
    let period = e.period_s.expect("a periodic gait");
    assert!((0.6..=1.0).contains(&period), "period {period} s");
    let duty = e.duty_factor.unwrap();
    assert!((0.35..=0.75).contains(&duty), "duty factor {duty}");
    assert_eq!(stumbles, 0, "a foot on flat ground is not a stumble");
}

#[test]
fn each_reflex_switched_off_leaves_its_feed_exactly_zero() {
    let all_but = |bit: u32| REFLEX_ALL & !bit;
    let mut tendon = 0.0f32;
    walk(all_but(REFLEX_TR), 3.0, |r| {
        tendon += r.feeds.tendon.iter().map(|v| v.abs()).sum::<f32>()
    });
    assert_eq!(tendon, 0.0);
    let mut on = 0.0f32;
    walk(REFLEX_ALL, 3.0, |r| {
        on += r.feeds.tendon.iter().map(|v| v.abs()).sum::<f32>()
    });
    assert!(on > 0.0, "with tr on, the tendon feed is used");
    let mut stretch = 0.0f32;
    walk(0, 1.0, |r| {
        stretch += r
            .feeds
            .extensor
            .iter()
            .chain(r.feeds.flexor.iter())
            .map(|v| v.abs())
            .sum::<f32>()
    });
    assert_eq!(stretch, 0.0, "no reflex: no feed at all");
    let (q, qd) = ([0.0; NDOF], [0.0; NDOF]);
    let hit = contact_with_leg_force(glam::Vec2::new(-30.0, 2.0), shank_slot(0));
    let f = feeds_for(all_but(REFLEX_ER | REFLEX_FR), q, qd, 0.0, hit);
    assert_eq!(f.extensor_response, [0.0; 4]);
    assert_eq!(f.flexor_response, [0.0; 4]);
}

#[test]
fn reflex_lists_parse_and_name_bad_entries() {
    assert_eq!(parse_reflexes("all").unwrap(), REFLEX_ALL);
    assert_eq!(parse_reflexes("none").unwrap(), 0);
    assert_eq!(parse_reflexes("tsr,vsr").unwrap(), REFLEX_TSR | REFLEX_VSR);
    assert_eq!(reflex_list(REFLEX_TSR | REFLEX_TR), "tsr,tr");
    let e = parse_reflexes("tsr,xyz").unwrap_err();
    assert!(e.contains("xyz"), "{e}");
}

#[test]
fn uncoupled_network_runs_at_the_single_oscillator_period_and_the_trot_links_slow_it() {
    use engine::controller::{free_network_period, free_oscillator};
    let g = Gains::default();
    let single = free_oscillator(&g, 30.0, 1e-4).period_s.unwrap();
    // With w_ij = 0 the four oscillators are independent: each runs at the single period.
    let uncoupled = free_network_period(&Gains { w_ij: 0.0, ..g }, 30.0, 1e-4).unwrap();
    assert!(
        (uncoupled - single).abs() < 0.01 * single,
        "uncoupled {uncoupled} vs single {single}"
    );
    // The trot network's extra extensor inhibition lengthens the cycle (measured: 2.287 s
    // against 1.911 s with Table 1).
    let coupled = free_network_period(&g, 30.0, 1e-4).unwrap();
    assert!(
        coupled > 1.1 * single && coupled < 1.5 * single,
        "coupled {coupled} vs single {single}"
    );
}

#[test]
fn a_leg_that_has_landed_this_swing_does_not_answer_a_push_with_the_flexor_response() {
    // The same sweep, but LF has already touched down since its swing began (knee phase
    // "landed"): the face's push still reads as a stumble, but a supporting leg is not lifted.
    let m = Model::default();
    let c = ModelConsts::from_model(&m);
    let set = terrain("step:0.03");
    let (q, qd) = obstacle_sweep_state(&c);
    let mut setup = setup_with_state(
        InstanceParams {
            terrain: 0,
            controller: ControllerKind::Cpg as u32,
            flags: FLAG_FIX_BASE,
            reflexes: REFLEX_FR,
        },
        q,
        qd,
    );
    setup.neural = trot_initial_neural(&setup.gains, 0.5);
    setup.neural.knee_phase[0] = KNEE_STANCE_LANDED;
    let mut stumbles = 0;
    let mut fired = false;
    run_watching(&c, &set, &setup, 400, |_, r| {
        stumbles += stumbled(&setup.gains.lanes(), &r.contact, 0) as u32;
        fired |= r.feeds.flexor_response[0] > 0.0;
    });
    assert!(stumbles > 0, "the face's push is a stumble");
    assert!(!fired, "but the landed leg's flexor response stays off");
}

#[test]
fn the_controller_and_the_senses_write_every_word_of_the_next_neural_state_whatever_was_there() {
    // The lane step hands the controller last step's state as its `next` (no clear, no copy):
    // every word must be written, for every controller kind, with the reflexes firing, by the
    // controller and the senses stage after it (which writes the sensed signals).
    let c = ModelConsts::from_model(&Model::default());
    let g = Gains::default();
    let mut n = trot_initial_neural(&g, 0.3);
    n.flexor_timer[1] = 0.05; // a flexor response running on RF
    let mut q = [0.0f32; NDOF];
    q[hip_index(0)] = -0.2;
    let qd = [0.3f32; NDOF];
    let kin = Kinematics {
        pitch: 0.1,
        ..Default::default()
    };
    let contact = contact_with_leg_force(glam::Vec2::new(-30.0, 10.0), shank_slot(0));
    let garbage = NeuralState {
        u_e: [f32::NAN; 4],
        u_f: [1e30; 4],
        v_e: [-7.0; 4],
        v_f: [f32::INFINITY; 4],
        flexor_timer: [3.0; 4],
        extensor_active: [0.5; 4],
        knee_phase: [9.0; 4],
        sensed: [f32::NAN; engine::senses::NSIGNALS],
    };
    let set = quadcpg_tests::terrain("flat");
    let view = engine::contact::TerrainView::of(&set, 0);
    let flat = engine::contact::TerrainLanes::one(&view);
    for kind in [
        ControllerKind::None,
        ControllerKind::Stand,
        ControllerKind::Cpg,
    ] {
        let params = InstanceParams {
            terrain: 0,
            controller: kind as u32,
            flags: 0,
            reflexes: REFLEX_ALL,
        };
        let step = |start: NeuralState| {
            let mut next = start;
            let (tau, _) = controller(
                &c,
                &params,
                &g.lanes(),
                &q,
                &qd,
                &kin,
                &contact,
                &n,
                &mut next,
            );
            engine::senses::senses(&c, &flat, 0, &kin, &contact, &n, &mut next);
            (tau, next)
        };
        let (tau, from_garbage) = step(garbage);
        let (tau2, from_zero) = step(NeuralState::default());
        let bits = |s: &NeuralState| s.words().iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&from_garbage), bits(&from_zero), "{kind:?}");
        assert_eq!(tau, tau2, "{kind:?}");
        let oscillators = |s: &NeuralState| NeuralState {
            sensed: [0.0; engine::senses::NSIGNALS],
            ..*s
        };
        if kind == ControllerKind::Cpg {
            assert_ne!(oscillators(&from_zero), oscillators(&n), "the CPG advanced");
        } else {
            assert_eq!(
                oscillators(&from_zero),
                oscillators(&n),
                "{kind:?} keeps the oscillators"
            );
        }
    }
}
