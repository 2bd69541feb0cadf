//! Exact rigid-body dynamics of the planar tree in reduced coordinates.
//!
//! The equations of motion are `M(q)·q̈ + b(q, q̇) = τ`, with `M` the joint-space mass matrix
//! (composite rigid bodies, plus each motor's reflected rotor inertia on its joint's diagonal)
//! and `b` the Coriolis, centrifugal and gravity forces. The tree is a floating trunk (x, z,
//! pitch) carrying four two-link legs, so `M` has an arrow structure: each leg's 2×2 block couples
//! only to the 3×3 trunk block. [`solve_accelerations`] eliminates the legs (a Schur complement:
//! the planar articulated-body algorithm for this topology) and solves a 3×3 system, exactly and
//! without allocation.
//!
//! `M` and `b` are built from each body's centre-of-mass Jacobian: for a point P of leg i,
//! `∂P/∂x = (1,0)`, `∂P/∂z = (0,1)`, `∂P/∂pitch = perp(P − trunk)`, `∂P/∂hip = perp(P − hip)`, and
//! for shank points `∂P/∂knee = −perp(P − knee)` (the knee folds clockwise). With `q̈ = 0` the
//! point accelerates by `−Σ ω_k² r_k` over the chain of lever arms `r_k` (planar, so no gyroscopic
//! terms); `b = Σ_bodies m·Jᵀ(a_bias + g·e_z)`.

use crate::kinematics::{Body, KinematicsOf, add_point_force, kinematics, perp};
use crate::model::{ModelConsts, NDOF, NLEGS, hip_index, knee_index};
use crate::real::{LaneVec2, Real, dot};
use glam::Vec2;

/// The mass matrix in blocks: trunk (x, z, pitch), trunk–leg couplings, and leg (hip, knee).
#[derive(Clone, Copy, Debug, Default)]
pub struct MassMatrixOf<R: Real> {
    /// 3×3 trunk block (symmetric; both halves filled).
    pub bb: [[R; 3]; 3],
    /// Per leg: 3×2 coupling, rows (x, z, pitch), columns (hip, knee).
    pub bl: [[[R; 2]; 3]; NLEGS],
    /// Per leg: 2×2 block (symmetric), with the reflected rotor inertias.
    pub ll: [[[R; 2]; 2]; NLEGS],
}

/// One instance's mass matrix.
pub type MassMatrix = MassMatrixOf<f32>;

/// Composite mass matrix and bias forces (Coriolis, centrifugal, gravity) at one state, with
/// `payload` kg at the trunk's centre of mass (the trunk's inertia scaled by its new mass over its
/// own: the load spread like the trunk). A zero payload is the model's trunk bit for bit.
#[inline(always)]
pub fn mass_matrix_and_bias<R: Real>(
    c: &ModelConsts,
    payload: R,
    kin: &KinematicsOf<R>,
) -> (MassMatrixOf<R>, [R; NDOF]) {
    let k = R::splat;
    let zero = k(0.0);
    // The blocks are built as locals and the matrix assembled once (a default-then-filled
    // 3 KB struct was a memset and a copy a step); the sums are the same, term by term.
    let mut bb = [[zero; 3]; 3];
    let mut b = [zero; NDOF];
    let g = c.gravity;
    let trunk_mass = k(c.trunk_mass) + payload;
    bb[0][0] = trunk_mass;
    bb[1][1] = trunk_mass;
    bb[2][2] = k(c.trunk_inertia) * (k(1.0) + payload / k(c.trunk_mass));
    b[1] = trunk_mass * k(g);
    let w2b = kin.pitch_rate * kin.pitch_rate;
    let gravity = R::v2(zero, k(g));
    let origin = R::v2(zero, zero);
    let mut bl = [[[zero; 2]; 3]; NLEGS];
    let mut ll = [[[zero; 2]; 2]; NLEGS];
    for i in 0..NLEGS {
        let l = &kin.legs[i];
        let r_hip = l.hip - kin.base;
        let a_hip = r_hip * (-w2b);
        let mut leg = LegBlocks {
            bb: &mut bb,
            bl: &mut bl[i],
            ll: &mut ll[i],
            b: &mut b,
            leg: i,
        };
        // Thigh.
        let p_t = l.hip + l.thigh_dir * k(c.thigh_com);
        let a_t = a_hip - (p_t - l.hip) * (l.thigh_rate * l.thigh_rate);
        leg.add_body(
            c.thigh_mass,
            c.thigh_inertia,
            perp(p_t - kin.base),
            perp(p_t - l.hip),
            origin,
            0.0,
            a_t + gravity,
        );
        // Shank with foot.
        let p_s = l.knee + l.shank_dir * k(c.shank_com);
        let a_s = a_hip
            - (l.knee - l.hip) * (l.thigh_rate * l.thigh_rate)
            - (p_s - l.knee) * (l.shank_rate * l.shank_rate);
        leg.add_body(
            c.shank_mass,
            c.shank_inertia,
            perp(p_s - kin.base),
            perp(p_s - l.hip),
            -perp(p_s - l.knee),
            -1.0,
            a_s + gravity,
        );
        ll[i][0][0] += k(c.hip_armature);
        ll[i][1][1] += k(c.knee_armature);
    }
    bb[1][0] = bb[0][1];
    bb[2][0] = bb[0][2];
    bb[2][1] = bb[1][2];
    (MassMatrixOf { bb, bl, ll }, b)
}

/// What one leg's bodies add to: the trunk block, the leg's coupling and own blocks, and the bias.
struct LegBlocks<'a, R: Real> {
    bb: &'a mut [[R; 3]; 3],
    bl: &'a mut [[R; 2]; 3],
    ll: &'a mut [[R; 2]; 2],
    b: &'a mut [R; NDOF],
    leg: usize,
}

impl<R: Real> LegBlocks<'_, R> {
    /// Adds one leg body (mass `m`, inertia `inertia` about its COM) with Jacobian columns
    /// `(e_x, e_z, c_pitch, c_hip, c_knee)`, angular column `(0, 0, 1, 1, w_knee)`, and
    /// `acc` = its bias acceleration plus gravity.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn add_body(
        &mut self,
        m: f32,
        inertia: f32,
        c_pitch: R::V2,
        c_hip: R::V2,
        c_knee: R::V2,
        w_knee: f32,
        acc: R::V2,
    ) {
        let (m, inertia, w_knee) = (R::splat(m), R::splat(inertia), R::splat(w_knee));
        let bb = &mut *self.bb;
        bb[0][0] += m;
        bb[1][1] += m;
        bb[0][2] += m * c_pitch.x();
        bb[1][2] += m * c_pitch.y();
        bb[2][2] += m * dot(c_pitch, c_pitch) + inertia;
        let bl = &mut *self.bl;
        bl[0][0] += m * c_hip.x();
        bl[1][0] += m * c_hip.y();
        bl[2][0] += m * dot(c_pitch, c_hip) + inertia;
        bl[0][1] += m * c_knee.x();
        bl[1][1] += m * c_knee.y();
        bl[2][1] += m * dot(c_pitch, c_knee) + inertia * w_knee;
        let ll = &mut *self.ll;
        ll[0][0] += m * dot(c_hip, c_hip) + inertia;
        ll[0][1] += m * dot(c_hip, c_knee) + inertia * w_knee;
        ll[1][1] += m * dot(c_knee, c_knee) + inertia * w_knee * w_knee;
        ll[1][0] = ll[0][1];
        let fm = acc * m;
        let b = &mut *self.b;
        b[0] += fm.x();
        b[1] += fm.y();
        b[2] += dot(c_pitch, fm);
        b[hip_index(self.leg)] += dot(c_hip, fm);
        b[knee_index(self.leg)] += dot(c_knee, fm);
    }
}

/// Solves `(M + dt·D)·q̈ = f` for q̈, D the diagonal joint damping (`joint_damping_dt` = dt·D for
/// hip and knee, the implicit part of the motors' viscous damping). In the lanes of `fix_base`
/// the trunk's accelerations are zero and only the legs are solved.
#[inline(always)]
pub fn solve_accelerations<R: Real>(
    mm: &MassMatrixOf<R>,
    f: &[R; NDOF],
    joint_damping_dt: [f32; 2],
    fix_base: R::Mask,
) -> [R; NDOF] {
    let zero = R::splat(0.0);
    let mut qdd = [zero; NDOF];
    // Per leg: A⁻¹ (2×2), Y = B·A⁻¹ (3×2).
    let mut ainv = [[[zero; 2]; 2]; NLEGS];
    let mut s = mm.bb;
    let mut g = [f[0], f[1], f[2]];
    for i in 0..NLEGS {
        let a00 = mm.ll[i][0][0] + R::splat(joint_damping_dt[0]);
        let a11 = mm.ll[i][1][1] + R::splat(joint_damping_dt[1]);
        let a01 = mm.ll[i][0][1];
        let inv_det = R::splat(1.0) / (a00 * a11 - a01 * a01);
        let inv = [
            [a11 * inv_det, -a01 * inv_det],
            [-a01 * inv_det, a00 * inv_det],
        ];
        ainv[i] = inv;
        let bl = &mm.bl[i];
        let fl = [f[hip_index(i)], f[knee_index(i)]];
        for r in 0..3 {
            let y0 = bl[r][0] * inv[0][0] + bl[r][1] * inv[1][0];
            let y1 = bl[r][0] * inv[0][1] + bl[r][1] * inv[1][1];
            for (cc, s_rc) in s[r].iter_mut().enumerate() {
                *s_rc -= y0 * bl[cc][0] + y1 * bl[cc][1];
            }
            g[r] -= y0 * fl[0] + y1 * fl[1];
        }
    }
    let x = solve3_spd(&s, &g);
    for r in 0..3 {
        qdd[r] = R::select(fix_base, zero, x[r]);
    }
    for i in 0..NLEGS {
        let bl = &mm.bl[i];
        let mut r0 = f[hip_index(i)];
        let mut r1 = f[knee_index(i)];
        for (r, row) in bl.iter().enumerate() {
            r0 -= row[0] * qdd[r];
            r1 -= row[1] * qdd[r];
        }
        let inv = &ainv[i];
        qdd[hip_index(i)] = inv[0][0] * r0 + inv[0][1] * r1;
        qdd[knee_index(i)] = inv[1][0] * r0 + inv[1][1] * r1;
    }
    qdd
}

/// Cholesky solve of a 3×3 symmetric positive-definite system.
#[inline(always)]
fn solve3_spd<R: Real>(a: &[[R; 3]; 3], b: &[R; 3]) -> [R; 3] {
    let l00 = a[0][0].sqrt();
    let l10 = a[1][0] / l00;
    let l20 = a[2][0] / l00;
    let l11 = (a[1][1] - l10 * l10).sqrt();
    let l21 = (a[2][1] - l20 * l10) / l11;
    let l22 = (a[2][2] - l20 * l20 - l21 * l21).sqrt();
    let y0 = b[0] / l00;
    let y1 = (b[1] - l10 * y0) / l11;
    let y2 = (b[2] - l20 * y0 - l21 * y1) / l22;
    let x2 = y2 / l22;
    let x1 = (y1 - l21 * x2) / l11;
    let x0 = (y0 - l10 * x1 - l20 * x2) / l00;
    [x0, x1, x2]
}

#[allow(clippy::needless_range_loop)]
/// The full symmetric mass matrix, dense (for tests and diagnostics; the step uses the blocks).
pub fn dense_mass_matrix(mm: &MassMatrix) -> [[f32; NDOF]; NDOF] {
    let mut m = [[0.0f32; NDOF]; NDOF];
    for r in 0..3 {
        m[r][..3].copy_from_slice(&mm.bb[r]);
    }
    for i in 0..NLEGS {
        let idx = [hip_index(i), knee_index(i)];
        for r in 0..3 {
            for cc in 0..2 {
                m[r][idx[cc]] = mm.bl[i][r][cc];
                m[idx[cc]][r] = mm.bl[i][r][cc];
            }
        }
        for r in 0..2 {
            for cc in 0..2 {
                m[idx[r]][idx[cc]] = mm.ll[i][r][cc];
            }
        }
    }
    m
}

/// The nominal standing posture: trunk level at standing height, legs vertical, knees straight.
pub fn nominal_posture(c: &ModelConsts) -> [f32; NDOF] {
    let mut q = [0.0f32; NDOF];
    q[1] = c.standing_height();
    q
}

/// Effective mass (kg) that a force along unit `dir` at point `p` of `body` meets: `1/(τᵀM⁻¹τ)`
/// with `τ = Jᵀ·dir`.
pub fn effective_mass(c: &ModelConsts, q: &[f32; NDOF], body: Body, p: Vec2, dir: Vec2) -> f32 {
    let kin = kinematics(c, q, &[0.0; NDOF]);
    let (mm, _) = mass_matrix_and_bias(c, 0.0, &kin);
    let mut tau = [0.0f32; NDOF];
    add_point_force(&kin, body, p, dir, &mut tau);
    let qdd = solve_accelerations(&mm, &tau, [0.0, 0.0], false);
    let inv: f32 = tau.iter().zip(qdd.iter()).map(|(a, b)| a * b).sum();
    1.0 / inv
}

/// The smallest effective mass any contact point (foot bottom, knee, trunk bottom corners) shows
/// along x or z in the nominal posture: the mass the contact springs' stability check uses.
pub fn smallest_contact_effective_mass(c: &ModelConsts) -> f32 {
    let q = nominal_posture(c);
    let kin = kinematics(c, &q, &[0.0; NDOF]);
    let mut m_min = f32::INFINITY;
    for i in 0..NLEGS {
        let l = &kin.legs[i];
        let points = [
            (Body::Shank(i), l.foot - Vec2::new(0.0, c.foot_radius)),
            (Body::Thigh(i), l.knee),
        ];
        for (body, p) in points {
            for dir in [Vec2::X, Vec2::Y] {
                m_min = m_min.min(effective_mass(c, &q, body, p, dir));
            }
        }
    }
    for j in 0..2 {
        let p = crate::kinematics::trunk_corner(c, &kin, j);
        for dir in [Vec2::X, Vec2::Y] {
            m_min = m_min.min(effective_mass(c, &q, Body::Trunk, p, dir));
        }
    }
    m_min
}

/// Effective inertia (kg·m²) the knee end-stop meets in the nominal posture: `1/(M⁻¹)_kk`.
pub fn knee_effective_inertia(c: &ModelConsts) -> f32 {
    joint_effective_inertia(c, knee_index(0))
}

/// kg·m²: the effective inertia a hip presents in the nominal posture (see
/// [`knee_effective_inertia`]).
pub fn hip_effective_inertia(c: &ModelConsts) -> f32 {
    joint_effective_inertia(c, hip_index(0))
}

/// kg·m²: 1 / (the acceleration of joint `j` under a unit torque on it) in the nominal posture.
fn joint_effective_inertia(c: &ModelConsts, j: usize) -> f32 {
    let q = nominal_posture(c);
    let kin = kinematics(c, &q, &[0.0; NDOF]);
    let (mm, _) = mass_matrix_and_bias(c, 0.0, &kin);
    let mut tau = [0.0f32; NDOF];
    tau[j] = 1.0;
    let qdd = solve_accelerations(&mm, &tau, [0.0, 0.0], false);
    1.0 / qdd[j]
}
