//! `Lanes<W>`: `W` doubles operated on elementwise, and `Mask<W>`, a per-lane condition.
//!
//! Every operation is a loop over `[f64; W]` marked `#[inline(always)]`, so it is compiled
//! inside the kernel that uses it, with that kernel's instruction set (see [`super::Level`]):
//! LLVM turns each loop into one SSE2, AVX2 or AVX-512 instruction per register. Every operation
//! is a correctly rounded IEEE operation on each lane (add, sub, mul, div, sqrt, compare,
//! select, bit operations), never a fused multiply-add: a lane's result does not depend on the
//! width, the lane index or the instruction set. The API follows `wide::f64x4` (`new`, `splat`,
//! `to_array`, arithmetic, `sqrt`, `sin_cos`, `simd_le`, `blend`) so kernels written against
//! `wide` port by changing the type.
//!
//! On x86-64 the 8-lane operations are 512-bit intrinsics instead of loops, in every build
//! ([`super::whole512`] says why), and 16 lanes are two 8-lane halves, one operation each (the
//! AVX-512 level's width: two independent chains of work per instruction stream); the bits are
//! the same. So there `Lanes<8>` and `Lanes<16>` need an AVX-512 CPU: they run inside
//! [`super::dispatch`]'s AVX-512 function.

// Index loops over lanes on purpose: LLVM vectorises them into one instruction per operation.
#![allow(clippy::needless_range_loop)]

use std::ops::{Add, AddAssign, BitAnd, BitOr, Div, Mul, MulAssign, Neg, Not, Sub, SubAssign};

/// `W` `f64` lanes.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(transparent)]
pub struct Lanes<const W: usize>(pub [f64; W]);

/// A per-lane condition: all bits set (true) or clear (false) in each lane.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(transparent)]
pub struct Mask<const W: usize>(pub [u64; W]);

/// A zeroed buffer of `len` doubles that starts on a 64-byte boundary (a cache line, one
/// AVX-512 register), for [`Lanes::view_mut`]: buffers carved from it in whole lanes keep
/// every `Lanes<8>` inside one cache line and every `Lanes<4>` inside one half. A `Vec<f64>`
/// starts on 16 bytes, where each 512-bit load or store of a lane buffer would straddle two
/// lines (docs/performance.md, "Aligned lane buffers").
pub struct LaneBuffer {
    lines: Vec<CacheLine>,
    len: usize,
}

#[derive(Clone, Copy)]
#[repr(C, align(64))]
struct CacheLine([f64; 8]);

impl LaneBuffer {
    pub fn zeroed(len: usize) -> Self {
        Self {
            lines: vec![CacheLine([0.0; 8]); len.div_ceil(8)],
            len,
        }
    }
    /// The `len` doubles.
    #[inline(always)]
    pub fn as_mut_slice(&mut self) -> &mut [f64] {
        // SAFETY: `lines` holds `8 * lines.len() >= len` initialised, contiguous f64 (a
        // `CacheLine` is `repr(C)` over `[f64; 8]`, size 64: no padding); the borrow of `self`
        // is handed on.
        unsafe { std::slice::from_raw_parts_mut(self.lines.as_mut_ptr().cast::<f64>(), self.len) }
    }
}

/// Four lanes: AVX2, or two SSE2 registers on the baseline.
pub type F64x4 = Lanes<4>;
/// Eight lanes: one AVX-512 register (on x86-64 only for an AVX-512 CPU, see the module docs).
pub type F64x8 = Lanes<8>;

/// The 8-lane operations as 512-bit intrinsics on x86-64 ([`super::whole512`]).
macro_rules! whole512 {
    ($w:expr, $e:expr) => {
        #[cfg(target_arch = "x86_64")]
        if $w == 8 {
            #[allow(unused_imports)]
            use super::whole512::*;
            return $e;
        }
    };
}
pub(super) use whole512;

/// Half `k` (0 or 1) of `W == 16` lanes: at the AVX-512 level a kernel advances 16 rollouts
/// in two 512-bit registers, two independent dependency chains interleaved, since one 8-lane
/// chain (an RK4 step is a serial chain through `sin_cos` and a division) left much of the
/// core's vector units idle (docs/performance.md, "Two registers per lane group").
#[inline(always)]
pub(super) fn half<const W: usize, T: Copy>(a: [T; W], k: usize) -> [T; 8] {
    assert!(W == 16, "paired 512-bit lanes hold 16 values");
    // SAFETY: `W == 16`: `[T; 16]` and `[[T; 8]; 2]` are the same sixteen `T`s.
    let pair: [[T; 8]; 2] = unsafe { std::mem::transmute_copy(&a) };
    pair[k]
}

/// `[lo, hi]` as `W == 16` lanes; `W == 16` is checked.
#[inline(always)]
pub(super) fn join<const W: usize, T: Copy>(lo: [T; 8], hi: [T; 8]) -> [T; W] {
    assert!(W == 16, "paired 512-bit lanes hold 16 values");
    // SAFETY: as in `half`.
    unsafe { std::mem::transmute_copy(&[lo, hi]) }
}

/// `[f(0), f(1)]`: an 8-lane operation on each half of 16 lanes.
#[inline(always)]
fn twin<const W: usize, T: Copy>(f: impl Fn(usize) -> [T; 8]) -> [T; W] {
    join(f(0), f(1))
}

/// `Lanes<8>` of half `k` of `a`.
#[inline(always)]
fn l8<const W: usize>(a: [f64; W], k: usize) -> Lanes<8> {
    Lanes(half(a, k))
}

/// `Mask<8>` of half `k` of `a`.
#[inline(always)]
fn m8<const W: usize>(a: [u64; W], k: usize) -> Mask<8> {
    Mask(half(a, k))
}

const SIGN: u64 = 1 << 63;
const EXP: u64 = 0x7ff0_0000_0000_0000;

#[inline(always)]
fn map<const W: usize>(a: [f64; W], f: impl Fn(f64) -> f64) -> [f64; W] {
    let mut out = [0.0; W];
    for l in 0..W {
        out[l] = f(a[l]);
    }
    out
}

#[inline(always)]
fn zip<const W: usize>(a: [f64; W], b: [f64; W], f: impl Fn(f64, f64) -> f64) -> [f64; W] {
    let mut out = [0.0; W];
    for l in 0..W {
        out[l] = f(a[l], b[l]);
    }
    out
}

#[inline(always)]
fn cmp<const W: usize>(a: [f64; W], b: [f64; W], f: impl Fn(f64, f64) -> bool) -> Mask<W> {
    let mut out = [0u64; W];
    for l in 0..W {
        out[l] = if f(a[l], b[l]) { u64::MAX } else { 0 };
    }
    Mask(out)
}

impl<const W: usize> Lanes<W> {
    /// The lane width.
    pub const WIDTH: usize = W;

    #[inline(always)]
    pub fn new(v: [f64; W]) -> Self {
        Self(v)
    }
    #[inline(always)]
    pub fn splat(v: f64) -> Self {
        Self([v; W])
    }
    #[inline(always)]
    pub fn to_array(self) -> [f64; W] {
        self.0
    }
    #[inline(always)]
    pub fn as_array(&self) -> &[f64; W] {
        &self.0
    }
    /// `flat` (a whole number of `W`-double groups, rollout-minor) viewed as lanes, so one
    /// `f64` buffer can serve kernels of any width.
    #[inline(always)]
    pub fn view_mut(flat: &mut [f64]) -> &mut [Self] {
        assert_eq!(flat.len() % W, 0, "a lane buffer holds whole lanes");
        // SAFETY: `Lanes<W>` is `repr(transparent)` over `[f64; W]`, which has the size,
        // alignment and validity of `W` consecutive `f64`s; the length is checked above and the
        // borrow of `flat` is handed on.
        unsafe { std::slice::from_raw_parts_mut(flat.as_mut_ptr().cast(), flat.len() / W) }
    }
    /// Lanes from the raw bits of `u64`s.
    #[inline(always)]
    pub fn from_bits(b: [u64; W]) -> Self {
        if W == 16 {
            return Self(twin(|k| Lanes::<8>::from_bits(half(b, k)).0));
        }
        whole512!(W, Self(from8(unpd_bits(to8(b)))));
        let mut out = [0.0; W];
        for l in 0..W {
            out[l] = f64::from_bits(b[l]);
        }
        Self(out)
    }
    #[inline(always)]
    pub fn to_bits(self) -> [u64; W] {
        if W == 16 {
            return twin(|k| l8(self.0, k).to_bits());
        }
        whole512!(W, from8(pd_bits(to8(self.0))));
        let mut out = [0u64; W];
        for l in 0..W {
            out[l] = self.0[l].to_bits();
        }
        out
    }
    #[inline(always)]
    pub fn abs(self) -> Self {
        if W == 16 {
            return Self(twin(|k| l8(self.0, k).abs().0));
        }
        whole512!(
            W,
            Self(from8(unpd_bits(bits(
                Bits::AndNot,
                [SIGN; 8],
                to8(self.to_bits())
            ))))
        );
        let mut b = self.to_bits();
        for v in b.iter_mut() {
            *v &= !SIGN;
        }
        Self::from_bits(b)
    }
    #[inline(always)]
    pub fn sqrt(self) -> Self {
        if W == 16 {
            return Self(twin(|k| l8(self.0, k).sqrt().0));
        }
        whole512!(W, Self(from8(sqrt(to8(self.0)))));
        Self(map(self.0, f64::sqrt))
    }
    /// Finite lanes (not NaN, not infinite).
    #[inline(always)]
    pub fn is_finite(self) -> Mask<W> {
        if W == 16 {
            return Mask(twin(|k| l8(self.0, k).is_finite().0));
        }
        whole512!(W, Mask(from8(not_all_of(to8(self.to_bits()), EXP))));
        let b = self.to_bits();
        let mut out = [0u64; W];
        for l in 0..W {
            out[l] = if b[l] & EXP != EXP { u64::MAX } else { 0 };
        }
        Mask(out)
    }
    #[inline(always)]
    pub fn simd_lt(self, o: Self) -> Mask<W> {
        if W == 16 {
            return Mask(twin(|k| l8(self.0, k).simd_lt(l8(o.0, k)).0));
        }
        whole512!(W, Mask(from8(cmp(Cmp::Lt, to8(self.0), to8(o.0)))));
        cmp(self.0, o.0, |a, b| a < b)
    }
    #[inline(always)]
    pub fn simd_le(self, o: Self) -> Mask<W> {
        if W == 16 {
            return Mask(twin(|k| l8(self.0, k).simd_le(l8(o.0, k)).0));
        }
        whole512!(W, Mask(from8(cmp(Cmp::Le, to8(self.0), to8(o.0)))));
        cmp(self.0, o.0, |a, b| a <= b)
    }
    #[inline(always)]
    pub fn simd_gt(self, o: Self) -> Mask<W> {
        if W == 16 {
            return Mask(twin(|k| l8(self.0, k).simd_gt(l8(o.0, k)).0));
        }
        whole512!(W, Mask(from8(cmp(Cmp::Gt, to8(self.0), to8(o.0)))));
        cmp(self.0, o.0, |a, b| a > b)
    }
    #[inline(always)]
    pub fn simd_ge(self, o: Self) -> Mask<W> {
        if W == 16 {
            return Mask(twin(|k| l8(self.0, k).simd_ge(l8(o.0, k)).0));
        }
        whole512!(W, Mask(from8(cmp(Cmp::Ge, to8(self.0), to8(o.0)))));
        cmp(self.0, o.0, |a, b| a >= b)
    }
    /// `self` with the sign bit flipped where `signs` has its sign bit set.
    #[inline(always)]
    pub fn flip_signs_by_bits(self, signs: [u64; W]) -> Self {
        if W == 16 {
            return Self(twin(|k| l8(self.0, k).flip_signs_by_bits(half(signs, k)).0));
        }
        whole512!(W, {
            let flips = bits(Bits::And, to8(signs), [SIGN; 8]);
            Self(from8(unpd_bits(bits(
                Bits::Xor,
                to8(self.to_bits()),
                flips,
            ))))
        });
        let mut b = self.to_bits();
        for l in 0..W {
            b[l] ^= signs[l] & SIGN;
        }
        Self::from_bits(b)
    }
    /// `f64::clamp(lo, hi)` lane by lane (a NaN lane stays NaN): the same two comparisons.
    #[inline(always)]
    pub fn clamp(self, lo: f64, hi: f64) -> Self {
        let (lo, hi) = (Self::splat(lo), Self::splat(hi));
        let x = self.simd_lt(lo).select(lo, self);
        x.simd_gt(hi).select(hi, x)
    }
}

impl<const W: usize> Mask<W> {
    #[inline(always)]
    pub fn splat(v: bool) -> Self {
        Self([if v { u64::MAX } else { 0 }; W])
    }
    #[inline(always)]
    pub fn from_bools(v: [bool; W]) -> Self {
        let mut out = [0u64; W];
        for l in 0..W {
            out[l] = if v[l] { u64::MAX } else { 0 };
        }
        Self(out)
    }
    #[inline(always)]
    pub fn test(&self, l: usize) -> bool {
        self.0[l] != 0
    }
    #[inline(always)]
    pub fn all(self) -> bool {
        if W == 16 {
            return (m8(self.0, 0) & m8(self.0, 1)).all();
        }
        whole512!(W, reduce(to8(self.0), true));
        let mut acc = u64::MAX;
        for l in 0..W {
            acc &= self.0[l];
        }
        acc != 0
    }
    #[inline(always)]
    pub fn any(self) -> bool {
        if W == 16 {
            return (m8(self.0, 0) | m8(self.0, 1)).any();
        }
        whole512!(W, reduce(to8(self.0), false));
        let mut acc = 0;
        for l in 0..W {
            acc |= self.0[l];
        }
        acc != 0
    }
    /// `t` where the mask is set, else `f` (a bitwise select: exact, NaN payloads kept).
    #[inline(always)]
    pub fn select(self, t: Lanes<W>, f: Lanes<W>) -> Lanes<W> {
        if W == 16 {
            return Lanes(twin(|k| m8(self.0, k).select(l8(t.0, k), l8(f.0, k)).0));
        }
        whole512!(
            W,
            Lanes(from8(unpd_bits(select(
                to8(self.0),
                to8(t.to_bits()),
                to8(f.to_bits())
            ))))
        );
        let (tb, fb) = (t.to_bits(), f.to_bits());
        let mut out = [0u64; W];
        for l in 0..W {
            out[l] = (tb[l] & self.0[l]) | (fb[l] & !self.0[l]);
        }
        Lanes::from_bits(out)
    }
    /// `wide`'s name for [`Mask::select`].
    #[inline(always)]
    pub fn blend(self, t: Lanes<W>, f: Lanes<W>) -> Lanes<W> {
        self.select(t, f)
    }
}

macro_rules! binary {
    ($tr:ident, $f:ident, $tra:ident, $fa:ident, $op:tt) => {
        impl<const W: usize> $tr for Lanes<W> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                if W == 16 {
                    return Self(twin(|k| (l8(self.0, k) $op l8(o.0, k)).0));
                }
                whole512!(W, Self(from8(arith(Arith::$tr, to8(self.0), to8(o.0)))));
                Self(zip(self.0, o.0, |a, b| a $op b))
            }
        }
        impl<const W: usize> $tra for Lanes<W> {
            #[inline(always)]
            fn $fa(&mut self, o: Self) {
                *self = *self $op o;
            }
        }
    };
}
binary!(Add, add, AddAssign, add_assign, +);
binary!(Sub, sub, SubAssign, sub_assign, -);
binary!(Mul, mul, MulAssign, mul_assign, *);

impl<const W: usize> Div for Lanes<W> {
    type Output = Self;
    #[inline(always)]
    fn div(self, o: Self) -> Self {
        if W == 16 {
            return Self(twin(|k| (l8(self.0, k) / l8(o.0, k)).0));
        }
        whole512!(W, Self(from8(arith(Arith::Div, to8(self.0), to8(o.0)))));
        Self(zip(self.0, o.0, |a, b| a / b))
    }
}

impl<const W: usize> Neg for Lanes<W> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        if W == 16 {
            return Self(twin(|k| (-l8(self.0, k)).0));
        }
        whole512!(
            W,
            Self(from8(unpd_bits(bits(
                Bits::Xor,
                to8(self.to_bits()),
                [SIGN; 8]
            ))))
        );
        Self(map(self.0, |a| -a))
    }
}

impl<const W: usize> BitAnd for Mask<W> {
    type Output = Self;
    #[inline(always)]
    fn bitand(self, o: Self) -> Self {
        if W == 16 {
            return Self(twin(|k| (m8(self.0, k) & m8(o.0, k)).0));
        }
        whole512!(W, Self(from8(bits(Bits::And, to8(self.0), to8(o.0)))));
        let mut out = self.0;
        for l in 0..W {
            out[l] &= o.0[l];
        }
        Self(out)
    }
}

impl<const W: usize> BitOr for Mask<W> {
    type Output = Self;
    #[inline(always)]
    fn bitor(self, o: Self) -> Self {
        if W == 16 {
            return Self(twin(|k| (m8(self.0, k) | m8(o.0, k)).0));
        }
        whole512!(W, Self(from8(bits(Bits::Or, to8(self.0), to8(o.0)))));
        let mut out = self.0;
        for l in 0..W {
            out[l] |= o.0[l];
        }
        Self(out)
    }
}

impl<const W: usize> Not for Mask<W> {
    type Output = Self;
    #[inline(always)]
    fn not(self) -> Self {
        if W == 16 {
            return Self(twin(|k| (!m8(self.0, k)).0));
        }
        whole512!(W, Self(from8(bits(Bits::Xor, to8(self.0), [u64::MAX; 8]))));
        let mut out = self.0;
        for v in out.iter_mut() {
            *v = !*v;
        }
        Self(out)
    }
}
