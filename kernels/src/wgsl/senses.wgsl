// Mirror of engine/src/senses.rs: the sensed signals, each a first-order low-pass (the stumble
// memory a decaying count of flexor-response onsets), advanced by one step. The signals' indices,
// time constants and the fore legs are generated from the engine (SIGNAL_*, SIGNAL_TAU,
// FORE_LEGS, PREVIEW_EVERY, PREVIEW_AHEAD).

/// One low-pass step: `y + (x − y)·dt/τ`.
fn low_pass(y: f32, x: f32, dt_over_tau: f32) -> f32 {
    return y + (x - y) * dt_over_tau;
}

/// The terrain preview: (rise, roughness, face) of the ground at PREVIEW_AHEAD of the leading
/// fore foot's x, on the invocation's terrain.
fn preview(kin: ptr<function, Kinematics>) -> vec3<f32> {
    let x0 = max((*kin).legs[FORE_LEGS.x].foot.x, (*kin).legs[FORE_LEGS.y].foot.x);
    let h0 = height_on(terrain.vertex_offset, terrain.vertex_count, x0 + PREVIEW_AHEAD[0]);
    let h1 = height_on(terrain.vertex_offset, terrain.vertex_count, x0 + PREVIEW_AHEAD[1]);
    let h2 = height_on(terrain.vertex_offset, terrain.vertex_count, x0 + PREVIEW_AHEAD[2]);
    let rise = h2 - h0;
    let spread = max(max(h0, h1), h2) - min(min(h0, h1), h2);
    let bend = abs(h2 - h1 - h1 + h0);
    let face = min(abs(rise), bend);
    return vec3<f32>(rise, spread - abs(rise), select(face, -face, rise < 0.0));
}

/// The senses stage: `next.sensed` from `neural.sensed`, this step's kinematics and contact
/// forces, the flexor responses that started this step (off in `neural`, running in `next`), and
/// the terrain ahead when `steps` (taken before this one) is a multiple of PREVIEW_EVERY.
fn senses(
    steps: u32,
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
    if steps % PREVIEW_EVERY == 0u {
        let p = preview(kin);
        (*next).sensed[SIGNAL_PREVIEW_RISE] = p.x;
        (*next).sensed[SIGNAL_PREVIEW_ROUGH] = p.y;
        (*next).sensed[SIGNAL_PREVIEW_FACE] = p.z;
    } else {
        (*next).sensed[SIGNAL_PREVIEW_RISE] = s[SIGNAL_PREVIEW_RISE];
        (*next).sensed[SIGNAL_PREVIEW_ROUGH] = s[SIGNAL_PREVIEW_ROUGH];
        (*next).sensed[SIGNAL_PREVIEW_FACE] = s[SIGNAL_PREVIEW_FACE];
    }
}
