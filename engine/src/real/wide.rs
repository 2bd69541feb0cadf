//! N instances side by side: [`Lanes<N>`] (`[f32; N]`) and its mask, `u32` and 2-vector
//! companions, each operation a per-lane loop that LLVM vectorises.

// Per-lane loops index several arrays in step; they are the form LLVM vectorises.
#![allow(clippy::needless_range_loop)]

use core::ops::{Add, AddAssign, BitAnd, BitOr, Div, Mul, MulAssign, Neg, Not, Sub, SubAssign};

use super::{LaneMask, LaneU32, LaneVec2, Real};

/// N `f32` lanes, one instance each.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(transparent)]
pub struct Lanes<const N: usize>(pub [f32; N]);

/// N lane masks: all ones (true) or zero (false) per lane.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(transparent)]
pub struct MaskLanes<const N: usize>(pub [u32; N]);

/// N `u32` lanes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(transparent)]
pub struct U32Lanes<const N: usize>(pub [u32; N]);

/// N 2-vectors, one per lane, stored as two lane vectors.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct V2Lanes<const N: usize> {
    /// x per lane.
    pub x: Lanes<N>,
    /// z per lane.
    pub y: Lanes<N>,
}

impl<const N: usize> Default for Lanes<N> {
    #[inline(always)]
    fn default() -> Self {
        Self([0.0; N])
    }
}
impl<const N: usize> Default for U32Lanes<N> {
    #[inline(always)]
    fn default() -> Self {
        Self([0; N])
    }
}
impl<const N: usize> Default for MaskLanes<N> {
    #[inline(always)]
    fn default() -> Self {
        Self([0; N])
    }
}

// Plain words: a chunk's structs are arrays of these, transposed to and from the instances' own
// `#[repr(C)]` structs word by word (`crate::lanes`).
// SAFETY: `[f32; N]` / `[u32; N]` behind `repr(transparent)`.
unsafe impl<const N: usize> bytemuck::Zeroable for Lanes<N> {}
unsafe impl<const N: usize> bytemuck::Pod for Lanes<N> {}
unsafe impl<const N: usize> bytemuck::Zeroable for U32Lanes<N> {}
unsafe impl<const N: usize> bytemuck::Pod for U32Lanes<N> {}

macro_rules! lanewise {
    ($ty:ident, $tr:ident, $f:ident, $op:tt) => {
        impl<const N: usize> $tr for $ty<N> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                let mut r = self.0;
                for i in 0..N {
                    r[i] = self.0[i] $op o.0[i];
                }
                Self(r)
            }
        }
    };
}
lanewise!(Lanes, Add, add, +);
lanewise!(Lanes, Sub, sub, -);
lanewise!(Lanes, Mul, mul, *);
lanewise!(Lanes, Div, div, /);
lanewise!(MaskLanes, BitAnd, bitand, &);
lanewise!(MaskLanes, BitOr, bitor, |);
lanewise!(U32Lanes, BitAnd, bitand, &);
lanewise!(U32Lanes, BitOr, bitor, |);

impl<const N: usize> Add for U32Lanes<N> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        let mut r = self.0;
        for i in 0..N {
            r[i] = self.0[i].wrapping_add(o.0[i]);
        }
        Self(r)
    }
}

impl<const N: usize> Neg for Lanes<N> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        let mut r = self.0;
        for x in r.iter_mut() {
            *x = -*x;
        }
        Self(r)
    }
}

impl<const N: usize> Not for MaskLanes<N> {
    type Output = Self;
    #[inline(always)]
    fn not(self) -> Self {
        let mut r = self.0;
        for x in r.iter_mut() {
            *x = !*x;
        }
        Self(r)
    }
}

impl<const N: usize> AddAssign for Lanes<N> {
    #[inline(always)]
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}
impl<const N: usize> SubAssign for Lanes<N> {
    #[inline(always)]
    fn sub_assign(&mut self, o: Self) {
        *self = *self - o;
    }
}
impl<const N: usize> MulAssign for Lanes<N> {
    #[inline(always)]
    fn mul_assign(&mut self, o: Self) {
        *self = *self * o;
    }
}

#[inline(always)]
fn mask_word(b: bool) -> u32 {
    (b as u32).wrapping_neg()
}

impl<const N: usize> LaneMask for MaskLanes<N> {
    #[inline(always)]
    fn splat(b: bool) -> Self {
        Self([mask_word(b); N])
    }
    #[inline(always)]
    fn lane(self, i: usize) -> bool {
        self.0[i] != 0
    }
    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> bool) -> Self {
        let mut r = [0u32; N];
        for (i, x) in r.iter_mut().enumerate() {
            *x = mask_word(f(i));
        }
        Self(r)
    }
    #[inline(always)]
    fn any(self) -> bool {
        let mut acc = 0u32;
        for x in self.0 {
            acc |= x;
        }
        acc != 0
    }
    #[inline(always)]
    fn all(self) -> bool {
        let mut acc = u32::MAX;
        for x in self.0 {
            acc &= x;
        }
        acc != 0
    }
}

impl<const N: usize> LaneU32 for U32Lanes<N> {
    type Mask = MaskLanes<N>;
    #[inline(always)]
    fn splat(x: u32) -> Self {
        Self([x; N])
    }
    #[inline(always)]
    fn lane(self, i: usize) -> u32 {
        self.0[i]
    }
    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> u32) -> Self {
        let mut r = [0u32; N];
        for (i, x) in r.iter_mut().enumerate() {
            *x = f(i);
        }
        Self(r)
    }
    #[inline(always)]
    fn select(m: MaskLanes<N>, a: Self, b: Self) -> Self {
        let mut r = [0u32; N];
        for i in 0..N {
            r[i] = if (m.0[i] as i32) < 0 { a.0[i] } else { b.0[i] };
        }
        Self(r)
    }
    #[inline(always)]
    fn nonzero(self) -> MaskLanes<N> {
        let mut r = [0u32; N];
        for i in 0..N {
            r[i] = mask_word(self.0[i] != 0);
        }
        MaskLanes(r)
    }
    #[inline(always)]
    fn eq(self, o: Self) -> MaskLanes<N> {
        let mut r = [0u32; N];
        for i in 0..N {
            r[i] = mask_word(self.0[i] == o.0[i]);
        }
        MaskLanes(r)
    }
    #[inline(always)]
    fn lt(self, o: Self) -> MaskLanes<N> {
        let mut r = [0u32; N];
        for i in 0..N {
            r[i] = mask_word(self.0[i] < o.0[i]);
        }
        MaskLanes(r)
    }
    #[inline(always)]
    fn wrapping_sub(self, o: Self) -> Self {
        let mut r = [0u32; N];
        for i in 0..N {
            r[i] = self.0[i].wrapping_sub(o.0[i]);
        }
        Self(r)
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        let mut r = [0u32; N];
        for i in 0..N {
            r[i] = Ord::max(self.0[i], o.0[i]);
        }
        Self(r)
    }
}

macro_rules! compare {
    ($name:ident, $op:tt) => {
        #[inline(always)]
        fn $name(self, o: Self) -> MaskLanes<N> {
            let mut r = [0u32; N];
            for i in 0..N {
                r[i] = mask_word(self.0[i] $op o.0[i]);
            }
            MaskLanes(r)
        }
    };
}

impl<const N: usize> Real for Lanes<N> {
    const LANES: usize = N;
    type Mask = MaskLanes<N>;
    type U32 = U32Lanes<N>;
    type V2 = V2Lanes<N>;
    #[inline(always)]
    fn splat(x: f32) -> Self {
        Self([x; N])
    }
    #[inline(always)]
    fn lane(self, i: usize) -> f32 {
        self.0[i]
    }
    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> f32) -> Self {
        let mut r = [0.0f32; N];
        for (i, x) in r.iter_mut().enumerate() {
            *x = f(i);
        }
        Self(r)
    }
    #[inline(always)]
    fn select(m: MaskLanes<N>, a: Self, b: Self) -> Self {
        let mut r = [0.0f32; N];
        for i in 0..N {
            // A sign-bit test: what `blendvps` reads, so a compare's mask feeds it directly.
            r[i] = if (m.0[i] as i32) < 0 { a.0[i] } else { b.0[i] };
        }
        Self(r)
    }
    compare!(lt, <);
    compare!(le, <=);
    compare!(eq, ==);
    #[inline(always)]
    fn sqrt(self) -> Self {
        let mut r = self.0;
        for x in r.iter_mut() {
            *x = x.sqrt();
        }
        Self(r)
    }
    #[inline(always)]
    fn to_bits(self) -> U32Lanes<N> {
        let mut r = [0u32; N];
        for i in 0..N {
            r[i] = self.0[i].to_bits();
        }
        U32Lanes(r)
    }
    #[inline(always)]
    fn gather(data: &[f32], idx: U32Lanes<N>) -> Self {
        let mut r = [0.0f32; N];
        if let Some(last) = data.len().checked_sub(1) {
            let last = u32::try_from(last).unwrap_or(u32::MAX);
            for i in 0..N {
                // SAFETY: the index is clamped to `last`, a valid index of `data`.
                r[i] = unsafe { *data.get_unchecked(idx.0[i].min(last) as usize) };
            }
        }
        Self(r)
    }
}

impl<const N: usize> Add for V2Lanes<N> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Self {
            x: self.x + o.x,
            y: self.y + o.y,
        }
    }
}
impl<const N: usize> Sub for V2Lanes<N> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        Self {
            x: self.x - o.x,
            y: self.y - o.y,
        }
    }
}
impl<const N: usize> Neg for V2Lanes<N> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Self {
            x: -self.x,
            y: -self.y,
        }
    }
}
impl<const N: usize> Mul<Lanes<N>> for V2Lanes<N> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, s: Lanes<N>) -> Self {
        Self {
            x: self.x * s,
            y: self.y * s,
        }
    }
}
impl<const N: usize> Div<Lanes<N>> for V2Lanes<N> {
    type Output = Self;
    #[inline(always)]
    fn div(self, s: Lanes<N>) -> Self {
        Self {
            x: self.x / s,
            y: self.y / s,
        }
    }
}
impl<const N: usize> LaneVec2 for V2Lanes<N> {
    type S = Lanes<N>;
    #[inline(always)]
    fn new(x: Lanes<N>, y: Lanes<N>) -> Self {
        Self { x, y }
    }
    #[inline(always)]
    fn x(self) -> Lanes<N> {
        self.x
    }
    #[inline(always)]
    fn y(self) -> Lanes<N> {
        self.y
    }
}
