// Mirror of engine/src/senses.rs: the sensed signals, each a first-order low-pass (the stumble
// memory a decaying count of flexor-response onsets), advanced by one step. The signals' indices,
// time constants and the fore legs are generated from the engine (SIGNAL_*, SIGNAL_TAU,
// FORE_LEGS).

/// One low-pass step: `y + (x − y)·dt/τ`.
fn low_pass(y: f32, x: f32, dt_over_tau: f32) -> f32 {
    return y + (x - y) * dt_over_tau;
}

/// The senses stage: `next.sensed` from `neural.sensed`, this step's kinematics and contact
/// forces, and the flexor responses that started this step (off in `neural`, running in `next`).
fn senses(
    kin: ptr<function, Kinematics>,
    contact: ptr<function, ContactForces>,
    neural: ptr<function, NeuralState>,
    next: ptr<function, NeuralState>,
) {
    var fore = 0.0;
    var hind = 0.0;
    var onsets = 0.0;
    for (var i = 0u; i < NLEGS; i++) {
        let load = leg_force(contact, i).y;
        if i == FORE_LEGS.x || i == FORE_LEGS.y {
            fore += load;
        } else {
            hind += load;
        }
        if (*neural).flexor_timer[i] < 0.0 && (*next).flexor_timer[i] >= 0.0 {
            onsets += 1.0;
        }
    }
    let weight = max(c.total_mass * c.gravity, 1e-3);
    let shift = (fore - hind) * (1.0 / weight);
    let s = (*neural).sensed;
    (*next).sensed[SIGNAL_PITCH] = low_pass(s[SIGNAL_PITCH], (*kin).pitch, c.dt / SIGNAL_TAU[SIGNAL_PITCH]);
    (*next).sensed[SIGNAL_PITCH_RATE] = low_pass(
        s[SIGNAL_PITCH_RATE], (*kin).pitch_rate, c.dt / SIGNAL_TAU[SIGNAL_PITCH_RATE]);
    (*next).sensed[SIGNAL_STUMBLE] = s[SIGNAL_STUMBLE] - s[SIGNAL_STUMBLE] * (c.dt / SIGNAL_TAU[SIGNAL_STUMBLE])
        + onsets;
    (*next).sensed[SIGNAL_LOAD_SHIFT] = low_pass(
        s[SIGNAL_LOAD_SHIFT], shift, c.dt / SIGNAL_TAU[SIGNAL_LOAD_SHIFT]);
}
