// Mirror of engine/src/dynamics.rs: the composite mass matrix in blocks, the bias forces, and
// the block (Schur complement) solve for the accelerations.

/// The mass matrix in blocks: trunk (x, z, pitch), trunk–leg couplings, and leg (hip, knee).
struct MassMatrix {
    /// 3×3 trunk block (symmetric; both halves filled).
    bb: array<array<f32, 3>, 3>,
    /// Per leg: 3×2 coupling, rows (x, z, pitch), columns (hip, knee).
    bl: array<array<array<f32, 2>, 3>, NLEGS>,
    /// Per leg: 2×2 block (symmetric), with the reflected rotor inertias.
    ll: array<array<array<f32, 2>, 2>, NLEGS>,
}

/// Adds one leg body (mass `m`, inertia about its COM) with Jacobian columns
/// (e_x, e_z, c_pitch, c_hip, c_knee), angular column (0, 0, 1, 1, w_knee), and `acc` = its
/// bias acceleration plus gravity.
fn add_body(
    mm: ptr<function, MassMatrix>,
    b: ptr<function, array<f32, NDOF>>,
    leg: u32,
    m: f32,
    inertia: f32,
    c_pitch: vec2<f32>,
    c_hip: vec2<f32>,
    c_knee: vec2<f32>,
    w_knee: f32,
    acc: vec2<f32>,
) {
    (*mm).bb[0][0] += m;
    (*mm).bb[1][1] += m;
    (*mm).bb[0][2] += m * c_pitch.x;
    (*mm).bb[1][2] += m * c_pitch.y;
    (*mm).bb[2][2] += m * dot(c_pitch, c_pitch) + inertia;
    (*mm).bl[leg][0][0] += m * c_hip.x;
    (*mm).bl[leg][1][0] += m * c_hip.y;
    (*mm).bl[leg][2][0] += m * dot(c_pitch, c_hip) + inertia;
    (*mm).bl[leg][0][1] += m * c_knee.x;
    (*mm).bl[leg][1][1] += m * c_knee.y;
    (*mm).bl[leg][2][1] += m * dot(c_pitch, c_knee) + inertia * w_knee;
    (*mm).ll[leg][0][0] += m * dot(c_hip, c_hip) + inertia;
    (*mm).ll[leg][0][1] += m * dot(c_hip, c_knee) + inertia * w_knee;
    (*mm).ll[leg][1][1] += m * dot(c_knee, c_knee) + inertia * w_knee * w_knee;
    (*mm).ll[leg][1][0] = (*mm).ll[leg][0][1];
    let fm = m * acc;
    (*b)[0] += fm.x;
    (*b)[1] += fm.y;
    (*b)[2] += dot(c_pitch, fm);
    (*b)[hip_index(leg)] += dot(c_hip, fm);
    (*b)[knee_index(leg)] += dot(c_knee, fm);
}

/// Composite mass matrix and bias forces (Coriolis, centrifugal, gravity) at one state, into
/// `mm` and `b` (both start from zero here).
fn mass_matrix_and_bias(
    kin: ptr<function, Kinematics>,
    mm: ptr<function, MassMatrix>,
    b: ptr<function, array<f32, NDOF>>,
) {
    *mm = MassMatrix();
    *b = array<f32, NDOF>();
    let grav = c.gravity;
    // The payload at the trunk's centre of mass, its inertia scaled with it.
    let trunk_mass = c.trunk_mass + d.payload;
    (*mm).bb[0][0] = trunk_mass;
    (*mm).bb[1][1] = trunk_mass;
    (*mm).bb[2][2] = c.trunk_inertia * (1.0 + d.payload / c.trunk_mass);
    (*b)[1] = trunk_mass * grav;
    let base = (*kin).base;
    let w2b = (*kin).pitch_rate * (*kin).pitch_rate;
    for (var i = 0u; i < NLEGS; i++) {
        let l = (*kin).legs[i];
        let r_hip = l.hip - base;
        let a_hip = -w2b * r_hip;
        // Thigh.
        let p_t = l.hip + l.thigh_dir * c.thigh_com;
        let a_t = a_hip - l.thigh_rate * l.thigh_rate * (p_t - l.hip);
        add_body(
            mm,
            b,
            i,
            c.thigh_mass,
            c.thigh_inertia,
            perp(p_t - base),
            perp(p_t - l.hip),
            vec2<f32>(0.0, 0.0),
            0.0,
            a_t + vec2<f32>(0.0, grav),
        );
        // Shank with foot.
        let p_s = l.knee + l.shank_dir * c.shank_com;
        let a_s = a_hip
            - l.thigh_rate * l.thigh_rate * (l.knee - l.hip)
            - l.shank_rate * l.shank_rate * (p_s - l.knee);
        add_body(
            mm,
            b,
            i,
            c.shank_mass,
            c.shank_inertia,
            perp(p_s - base),
            perp(p_s - l.hip),
            -perp(p_s - l.knee),
            -1.0,
            a_s + vec2<f32>(0.0, grav),
        );
        (*mm).ll[i][0][0] += c.hip_armature;
        (*mm).ll[i][1][1] += c.knee_armature;
    }
    (*mm).bb[1][0] = (*mm).bb[0][1];
    (*mm).bb[2][0] = (*mm).bb[0][2];
    (*mm).bb[2][1] = (*mm).bb[1][2];
}

/// Cholesky solve of a 3×3 symmetric positive-definite system.
fn solve3_spd(a: ptr<function, array<array<f32, 3>, 3>>, b: vec3<f32>) -> vec3<f32> {
    let l00 = sqrt((*a)[0][0]);
    let l10 = (*a)[1][0] / l00;
    let l20 = (*a)[2][0] / l00;
    let l11 = sqrt((*a)[1][1] - l10 * l10);
    let l21 = ((*a)[2][1] - l20 * l10) / l11;
    let l22 = sqrt((*a)[2][2] - l20 * l20 - l21 * l21);
    let y0 = b.x / l00;
    let y1 = (b.y - l10 * y0) / l11;
    let y2 = (b.z - l20 * y0 - l21 * y1) / l22;
    let x2 = y2 / l22;
    let x1 = (y1 - l21 * x2) / l11;
    let x0 = (y0 - l10 * x1 - l20 * x2) / l00;
    return vec3<f32>(x0, x1, x2);
}

/// Solves (M + dt·D)·q̈ = f for q̈, D the diagonal joint damping (`joint_damping_dt` = dt·D for
/// hip and knee). With `fix_base` the trunk's accelerations are zero and only the legs are solved.
fn solve_accelerations(
    mm: ptr<function, MassMatrix>,
    f: ptr<function, array<f32, NDOF>>,
    joint_damping_dt: vec2<f32>,
    fix_base: bool,
    qdd: ptr<function, array<f32, NDOF>>,
) {
    *qdd = array<f32, NDOF>();
    // Per leg: A⁻¹ (2×2).
    var ainv: array<mat2x2<f32>, NLEGS>;
    var s = (*mm).bb;
    var gv = vec3<f32>((*f)[0], (*f)[1], (*f)[2]);
    for (var i = 0u; i < NLEGS; i++) {
        let a00 = (*mm).ll[i][0][0] + joint_damping_dt.x;
        let a11 = (*mm).ll[i][1][1] + joint_damping_dt.y;
        let a01 = (*mm).ll[i][0][1];
        let inv_det = 1.0 / (a00 * a11 - a01 * a01);
        // inv[r][cc] is column r, row cc of the mat2x2: inv is symmetric.
        let inv = mat2x2<f32>(a11 * inv_det, -a01 * inv_det, -a01 * inv_det, a00 * inv_det);
        ainv[i] = inv;
        if fix_base {
            continue;
        }
        let fl = vec2<f32>((*f)[hip_index(i)], (*f)[knee_index(i)]);
        for (var r = 0u; r < 3u; r++) {
            let bl0 = (*mm).bl[i][r][0];
            let bl1 = (*mm).bl[i][r][1];
            let y0 = bl0 * inv[0][0] + bl1 * inv[1][0];
            let y1 = bl0 * inv[0][1] + bl1 * inv[1][1];
            for (var cc = 0u; cc < 3u; cc++) {
                s[r][cc] -= y0 * (*mm).bl[i][cc][0] + y1 * (*mm).bl[i][cc][1];
            }
            gv[r] -= y0 * fl.x + y1 * fl.y;
        }
    }
    if !fix_base {
        let x = solve3_spd(&s, gv);
        (*qdd)[0] = x.x;
        (*qdd)[1] = x.y;
        (*qdd)[2] = x.z;
    }
    for (var i = 0u; i < NLEGS; i++) {
        var r0 = (*f)[hip_index(i)];
        var r1 = (*f)[knee_index(i)];
        for (var r = 0u; r < 3u; r++) {
            r0 -= (*mm).bl[i][r][0] * (*qdd)[r];
            r1 -= (*mm).bl[i][r][1] * (*qdd)[r];
        }
        let inv = ainv[i];
        (*qdd)[hip_index(i)] = inv[0][0] * r0 + inv[0][1] * r1;
        (*qdd)[knee_index(i)] = inv[1][0] * r0 + inv[1][1] * r1;
    }
}
