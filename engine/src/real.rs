//! The number type the step is written over: one instance (`f32`) or a chunk of instances side by
//! side in SIMD lanes ([`Lanes<N>`], the lane-batched CPU backend).
//!
//! Every stage of the step is generic over [`Real`]. The scalar path is that same code at width 1,
//! so the scalar and the lane results are bitwise identical by construction:
//! - every lane operation is the scalar IEEE operation applied per lane (add, sub, mul, div, sqrt,
//!   compare; Rust never contracts `a·b + c` into an FMA);
//! - `min`, `max`, `abs`, `clamp` and `copysign` are defined once here, by comparisons and
//!   selects, for both widths (not by `f32::max`, whose NaN rule differs from a vector max);
//! - `sin_cos` is one polynomial ([`sin_cos`]), not the platform's libm, which has no lane form;
//! - a branch is a masked select: both sides are computed and each lane keeps its own.
//!
//! `Lanes<N>` is a plain `[f32; N]` with per-lane loops; LLVM turns them into vector instructions
//! of the width the enclosing function is compiled for (see [`crate::lanes`] for the runtime
//! dispatch between AVX-512, AVX2 and the SSE2 baseline).

// Per-lane loops index several arrays in step; they are the form LLVM vectorises.
#![allow(clippy::needless_range_loop)]

use core::ops::{Add, AddAssign, BitAnd, BitOr, Div, Mul, MulAssign, Neg, Not, Sub, SubAssign};
use glam::Vec2;

mod wide;

pub use wide::{Lanes, MaskLanes, U32Lanes, V2Lanes};

/// Per-lane truth values: `bool` for one instance, a bit mask per lane for a chunk.
pub trait LaneMask:
    Copy + BitAnd<Output = Self> + BitOr<Output = Self> + Not<Output = Self> + 'static
{
    /// The same value in every lane.
    fn splat(b: bool) -> Self;
    /// Lane `i`.
    fn lane(self, i: usize) -> bool;
    /// Built lane by lane.
    fn from_fn(f: impl FnMut(usize) -> bool) -> Self;
    /// True in any lane.
    fn any(self) -> bool;
    /// True in every lane.
    fn all(self) -> bool;
}

/// Per-lane `u32` words (status and contact bits, counters).
pub trait LaneU32:
    Copy
    + Default
    + PartialEq
    + core::fmt::Debug
    + BitAnd<Output = Self>
    + BitOr<Output = Self>
    + Add<Output = Self>
    + 'static
{
    /// The mask type these words compare into.
    type Mask: LaneMask;
    /// The same value in every lane.
    fn splat(x: u32) -> Self;
    /// Lane `i`.
    fn lane(self, i: usize) -> u32;
    /// Built lane by lane.
    fn from_fn(f: impl FnMut(usize) -> u32) -> Self;
    /// Per lane: `a` where `m`, else `b`.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
    /// Per lane: the word is not zero.
    fn nonzero(self) -> Self::Mask;
    /// Per lane `==`.
    fn eq(self, o: Self) -> Self::Mask;
    /// Per lane `<`.
    fn lt(self, o: Self) -> Self::Mask;
    /// Per lane `a − b` (wrapping).
    fn wrapping_sub(self, o: Self) -> Self;
    /// Per lane, the larger word (unsigned).
    fn max(self, o: Self) -> Self;
}

/// 2-vectors of a [`Real`]: `glam::Vec2` for one instance (so the scalar API keeps its types),
/// [`V2Lanes`] for a chunk. Only the operations here and in the helpers below are used by the step,
/// each defined the same way for both widths (products summed left to right).
pub trait LaneVec2:
    Copy
    + Default
    + PartialEq
    + core::fmt::Debug
    + Add<Output = Self>
    + Sub<Output = Self>
    + Neg<Output = Self>
    + 'static
{
    /// The component type.
    type S: Real<V2 = Self>;
    /// `(x, z)`.
    fn new(x: Self::S, y: Self::S) -> Self;
    /// The x component.
    fn x(self) -> Self::S;
    /// The z component (`.y`, as glam names it).
    fn y(self) -> Self::S;
}

/// The scalar of the step: `f32` (one instance) or [`Lanes<N>`] (N instances).
pub trait Real:
    Copy
    + Default
    + PartialEq
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
    + core::fmt::Debug
    + 'static
{
    /// Instances side by side.
    const LANES: usize;
    /// Per-lane truth values.
    type Mask: LaneMask;
    /// Per-lane `u32` words.
    type U32: LaneU32<Mask = Self::Mask>;
    /// Per-lane 2-vectors.
    type V2: LaneVec2<S = Self> + Mul<Self, Output = Self::V2> + Div<Self, Output = Self::V2>;

    /// The same value in every lane.
    fn splat(x: f32) -> Self;
    /// Lane `i`.
    fn lane(self, i: usize) -> f32;
    /// Built lane by lane.
    fn from_fn(f: impl FnMut(usize) -> f32) -> Self;
    /// Per lane: `a` where `m`, else `b`.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
    /// Per lane `<`.
    fn lt(self, o: Self) -> Self::Mask;
    /// Per lane `<=`.
    fn le(self, o: Self) -> Self::Mask;
    /// Per lane `==`.
    fn eq(self, o: Self) -> Self::Mask;
    /// Per-lane square root (IEEE, correctly rounded).
    fn sqrt(self) -> Self;
    /// Per lane `data[idx]`, the index clamped to the slice (0.0 for an empty slice).
    fn gather(data: &[f32], idx: Self::U32) -> Self;
    /// The IEEE bit pattern per lane.
    fn to_bits(self) -> Self::U32;

    /// Per lane `>`.
    #[inline(always)]
    fn gt(self, o: Self) -> Self::Mask {
        o.lt(self)
    }
    /// Per lane `>=`.
    #[inline(always)]
    fn ge(self, o: Self) -> Self::Mask {
        o.le(self)
    }
    /// The larger of the two per lane (`self` when they compare equal).
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        Self::select(o.gt(self), o, self)
    }
    /// The smaller of the two per lane (`self` when they compare equal).
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        Self::select(o.lt(self), o, self)
    }
    /// `max(lo).min(hi)`.
    #[inline(always)]
    fn clamp(self, lo: Self, hi: Self) -> Self {
        self.max(lo).min(hi)
    }
    /// |x| (for a non-NaN x; −0 stays −0, which no step result depends on).
    #[inline(always)]
    fn abs(self) -> Self {
        Self::select(self.lt(Self::splat(0.0)), -self, self)
    }
    /// |self| with the sign of `sign` (the sign of `sign`'s comparison with 0; a zero `sign`
    /// counts as positive).
    #[inline(always)]
    fn copysign(self, sign: Self) -> Self {
        let a = self.abs();
        Self::select(sign.lt(Self::splat(0.0)), -a, a)
    }
    /// The two-vector `(x, y)`.
    #[inline(always)]
    fn v2(x: Self, y: Self) -> Self::V2 {
        Self::V2::new(x, y)
    }
}

// ---------------------------------------------------------------------------------------------
// One instance: f32, bool, u32, glam::Vec2.

impl LaneMask for bool {
    #[inline(always)]
    fn splat(b: bool) -> Self {
        b
    }
    #[inline(always)]
    fn lane(self, _: usize) -> bool {
        self
    }
    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> bool) -> Self {
        f(0)
    }
    #[inline(always)]
    fn any(self) -> bool {
        self
    }
    #[inline(always)]
    fn all(self) -> bool {
        self
    }
}

impl LaneU32 for u32 {
    type Mask = bool;
    #[inline(always)]
    fn splat(x: u32) -> Self {
        x
    }
    #[inline(always)]
    fn lane(self, _: usize) -> u32 {
        self
    }
    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> u32) -> Self {
        f(0)
    }
    #[inline(always)]
    fn select(m: bool, a: Self, b: Self) -> Self {
        if m { a } else { b }
    }
    #[inline(always)]
    fn nonzero(self) -> bool {
        self != 0
    }
    #[inline(always)]
    fn eq(self, o: Self) -> bool {
        self == o
    }
    #[inline(always)]
    fn lt(self, o: Self) -> bool {
        self < o
    }
    #[inline(always)]
    fn wrapping_sub(self, o: Self) -> Self {
        u32::wrapping_sub(self, o)
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        Ord::max(self, o)
    }
}

impl LaneVec2 for Vec2 {
    type S = f32;
    #[inline(always)]
    fn new(x: f32, y: f32) -> Self {
        Vec2::new(x, y)
    }
    #[inline(always)]
    fn x(self) -> f32 {
        self.x
    }
    #[inline(always)]
    fn y(self) -> f32 {
        self.y
    }
}

impl Real for f32 {
    const LANES: usize = 1;
    type Mask = bool;
    type U32 = u32;
    type V2 = Vec2;
    #[inline(always)]
    fn splat(x: f32) -> Self {
        x
    }
    #[inline(always)]
    fn lane(self, _: usize) -> f32 {
        self
    }
    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> f32) -> Self {
        f(0)
    }
    #[inline(always)]
    fn select(m: bool, a: Self, b: Self) -> Self {
        if m { a } else { b }
    }
    #[inline(always)]
    fn lt(self, o: Self) -> bool {
        self < o
    }
    #[inline(always)]
    fn le(self, o: Self) -> bool {
        self <= o
    }
    #[inline(always)]
    fn eq(self, o: Self) -> bool {
        self == o
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f32::sqrt(self)
    }
    #[inline(always)]
    fn to_bits(self) -> u32 {
        f32::to_bits(self)
    }
    #[inline(always)]
    fn gather(data: &[f32], idx: u32) -> f32 {
        match data.len() {
            0 => 0.0,
            n => data[(idx as usize).min(n - 1)],
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Vector helpers, one definition for both widths.

/// `a · b = a.x b.x + a.z b.z`.
#[inline(always)]
pub fn dot<V: LaneVec2>(a: V, b: V) -> V::S {
    a.x() * b.x() + a.y() * b.y()
}

/// `|a|²`.
#[inline(always)]
pub fn length_squared<V: LaneVec2>(a: V) -> V::S {
    dot(a, a)
}

/// `|a|`.
#[inline(always)]
pub fn length<V: LaneVec2>(a: V) -> V::S {
    length_squared(a).sqrt()
}

/// `a · s`.
#[inline(always)]
pub fn scale<V: LaneVec2>(a: V, s: V::S) -> V {
    V::new(a.x() * s, a.y() * s)
}

/// `a / |a|` (as `a · (1/|a|)`, glam's rule).
#[inline(always)]
pub fn normalize<V: LaneVec2>(a: V) -> V {
    scale(a, V::S::splat(1.0) / length(a))
}

/// Per lane: `a` where `m`, else `b`.
#[inline(always)]
pub fn select_v2<V: LaneVec2>(m: <V::S as Real>::Mask, a: V, b: V) -> V {
    V::new(V::S::select(m, a.x(), b.x()), V::S::select(m, a.y(), b.y()))
}

/// `round(x)` to the nearest integer (ties to even) for |x| < 2²², by the float magic number, so
/// that it is the same pure-float sequence at every width.
#[inline(always)]
fn round_small<R: Real>(x: R) -> R {
    let magic = R::splat(12_582_912.0); // 1.5 · 2²³
    (x + magic) - magic
}

/// `(sin x, cos x)` in single precision: Cody–Waite reduction by π/2 and the Cephes minimax
/// polynomials on [−π/4, π/4], one definition for every width (see the module doc). Absolute
/// error below 2·10⁻⁷ for |x| ≤ 10⁴ (test `sin_cos_matches_f64`); beyond 2²² rad the reduction
/// is not meaningful (no state of the step gets there: `sim.blowup` bounds every coordinate).
#[inline(always)]
pub fn sin_cos<R: Real>(x: R) -> (R, R) {
    let k = round_small(x * R::splat(core::f32::consts::FRAC_2_PI));
    // π/2 = DP1 + DP2 + DP3, DP1 and DP2 with few mantissa bits so that k·DP1, k·DP2 are exact.
    let r =
        ((x - k * R::splat(1.570_312_5)) - k * R::splat(4.837_513e-4)) - k * R::splat(7.549_79e-8);
    let z = r * r;
    let s = r + r
        * z
        * (R::splat(-1.666_665_5e-1)
            + z * (R::splat(8.332_161e-3) + z * R::splat(-1.951_529_6e-4)));
    let c = R::splat(1.0) - R::splat(0.5) * z
        + z * z
            * (R::splat(4.166_664_6e-2)
                + z * (R::splat(-1.388_731_6e-3) + z * R::splat(2.443_315_7e-5)));
    // The quadrant k mod 4, as an exact small float.
    let quarter = k * R::splat(0.25);
    let fl = round_small(quarter);
    let fl = fl - R::select(fl.gt(quarter), R::splat(1.0), R::splat(0.0));
    let j = k - R::splat(4.0) * fl;
    let q1 = j.eq(R::splat(1.0));
    let q2 = j.eq(R::splat(2.0));
    let q3 = j.eq(R::splat(3.0));
    let sin = R::select(q1, c, R::select(q2, -s, R::select(q3, -c, s)));
    let cos = R::select(q1, -s, R::select(q2, -c, R::select(q3, s, c)));
    (sin, cos)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sin_cos_matches_f64() {
        let mut worst = 0.0f64;
        let mut x = -1.0e4f32;
        while x <= 1.0e4 {
            let (s, c) = sin_cos(x);
            let xd = f64::from(x);
            worst = worst
                .max((f64::from(s) - xd.sin()).abs())
                .max((f64::from(c) - xd.cos()).abs());
            x += 0.000_731 * (1.0 + x.abs());
        }
        let mut x = -7.0f32;
        while x <= 7.0 {
            let (s, c) = sin_cos(x);
            let xd = f64::from(x);
            worst = worst
                .max((f64::from(s) - xd.sin()).abs())
                .max((f64::from(c) - xd.cos()).abs());
            x += 1.0e-4;
        }
        assert!(worst < 2.0e-7, "worst absolute error {worst}");
    }

    #[test]
    fn lanes_equal_scalar_bit_for_bit() {
        let xs: [f32; 8] = [-3.0, -0.7, 0.0, 0.1, 1.5707964, 2.9, 100.25, -55.5];
        let l = Lanes(xs);
        let (s8, c8) = sin_cos(l);
        for i in 0..8 {
            let (s, c) = sin_cos(xs[i]);
            assert_eq!(s.to_bits(), s8.0[i].to_bits());
            assert_eq!(c.to_bits(), c8.0[i].to_bits());
            let m = xs[i].clamp(0.5, 2.0);
            assert_eq!(
                m.to_bits(),
                l.clamp(Lanes::splat(0.5), Lanes::splat(2.0)).0[i].to_bits()
            );
            assert_eq!(
                Real::sqrt(xs[i].abs()).to_bits(),
                Real::sqrt(Real::abs(l)).0[i].to_bits()
            );
        }
        let m = Lanes(xs).lt(Lanes::splat(0.0));
        assert!(m.any() && !m.all());
        assert!(m.lane(0));
        assert!(!m.lane(2));
    }
}
