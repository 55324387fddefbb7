//! `sin_cos` and angle wrapping on lanes, the same bits in every lane, width and CPU level.
//!
//! `sin_cos` is Agner Fog's VCL algorithm (as in `wide::f64x4::sin_cos`): Cody-Waite reduction
//! by `pi/2` in three parts, minimax polynomials of degree 5 in `x^2` for sine and cosine on
//! `[-pi/4, pi/4]`, then quadrant swap and signs. It is written with plain multiplies and adds
//! (each rounded), no fused multiply-add: the baseline x86-64 has no FMA, and FMA in some paths
//! only would make results depend on the CPU. It gives the same bits as `wide` compiled without
//! FMA (the portable build); with FMA (`wide` under `-C target-cpu=native`) the two differ in
//! the last bit for some arguments. Rounding to the nearest quadrant uses the `2^52` trick
//! (exact round-half-even for `0 <= v < 2^52`) instead of a rounding instruction, which the
//! baseline lacks, and reads the quadrant's low bits from the same sum.
//! Arguments with `|x| >= 2^52 pi / 2` (about 7e15 rad) give `sin = +-0`, `cos = +-1` (no
//! meaningful reduction exists there); infinities and NaN give NaN.

// The constants exactly as VCL (and `wide`) publish them: their decimal text is the reference.
#![allow(clippy::excessive_precision)]
// Index loops over lanes on purpose: LLVM vectorises them into one instruction per operation.
#![allow(clippy::needless_range_loop)]

use super::lanes::{half, join, whole512};
use super::{Lanes, Mask};

const P0SIN: f64 = -1.666_666_666_666_663_072_95E-1;
const P1SIN: f64 = 8.333_333_333_322_118_588_78E-3;
const P2SIN: f64 = -1.984_126_982_958_953_859_96E-4;
const P3SIN: f64 = 2.755_731_362_138_572_452_13E-6;
const P4SIN: f64 = -2.505_074_776_285_780_728_66E-8;
const P5SIN: f64 = 1.589_623_015_765_465_680_60E-10;
const P0COS: f64 = 4.166_666_666_666_659_292_18E-2;
const P1COS: f64 = -1.388_888_888_887_305_641_16E-3;
const P2COS: f64 = 2.480_158_728_885_170_453_48E-5;
const P3COS: f64 = -2.755_731_417_929_673_881_12E-7;
const P4COS: f64 = 2.087_570_084_197_473_167_78E-9;
const P5COS: f64 = -1.135_853_652_138_768_173_00E-11;
const DP1: f64 = 7.853_981_554_508_209_228_515_625E-1 * 2.;
const DP2: f64 = 7.946_627_356_147_928_367_14E-9 * 2.;
const DP3: f64 = 3.061_616_997_868_382_943_07E-17 * 2.;
const TWO_OVER_PI: f64 = 2.0 / std::f64::consts::PI;
const TWO_52: f64 = 4_503_599_627_370_496.0;

/// `(c3 z + c2) z^2 + ((c5 z + c4) z^4 + (c1 z + c0))`, `wide`'s `polynomial_5` order.
#[inline(always)]
fn poly5<const W: usize>(z: Lanes<W>, c: [f64; 6]) -> Lanes<W> {
    let s = Lanes::<W>::splat;
    let z2 = z * z;
    let z4 = z2 * z2;
    (s(c[3]) * z + s(c[2])) * z2 + ((s(c[5]) * z + s(c[4])) * z4 + (s(c[1]) * z + s(c[0])))
}

/// From the quadrant count `q` (low bits) and the argument's bits: whether sine and cosine
/// swap (all ones where `q` is odd), the sine's sign bit (`q & 2` and the argument's sign),
/// the cosine's (`(q + 1) & 2`).
#[inline(always)]
fn quadrant_bits<const W: usize>(q: [u64; W], x_bits: [u64; W]) -> ([u64; W], [u64; W], [u64; W]) {
    if W == 16 {
        let (lo, hi) = (
            quadrant_bits(half(q, 0), half(x_bits, 0)),
            quadrant_bits(half(q, 1), half(x_bits, 1)),
        );
        return (join(lo.0, hi.0), join(lo.1, hi.1), join(lo.2, hi.2));
    }
    whole512!(W, {
        let q = to8(q);
        let swap = bits(Bits::Sub, [0; 8], bits(Bits::And, q, [1; 8]));
        let sin_sign = bits(Bits::Xor, shl::<62>(q), to8(x_bits));
        let cos_sign = shl::<62>(bits(Bits::And, bits(Bits::Add, q, [1; 8]), [2; 8]));
        (from8(swap), from8(sin_sign), from8(cos_sign))
    });
    let mut swap = [0u64; W];
    let mut sin_sign = [0u64; W];
    let mut cos_sign = [0u64; W];
    for l in 0..W {
        swap[l] = (q[l] & 1).wrapping_neg();
        sin_sign[l] = (q[l] << 62) ^ x_bits[l];
        cos_sign[l] = (q[l].wrapping_add(1) & 2) << 62;
    }
    (swap, sin_sign, cos_sign)
}

impl<const W: usize> Lanes<W> {
    /// `(sin, cos)` of every lane (rad); see the module docs for the algorithm and its range.
    #[inline(always)]
    pub fn sin_cos(self) -> (Self, Self) {
        let s = Self::splat;
        let xa = self.abs();
        let v = xa * s(TWO_OVER_PI);
        let shifted = v + s(TWO_52);
        let y = shifted - s(TWO_52);
        let q = shifted.to_bits();
        let x = xa - y * s(DP1);
        let x = x - y * s(DP2);
        let x = x - y * s(DP3);
        let x2 = x * x;
        let ps = poly5(x2, [P0SIN, P1SIN, P2SIN, P3SIN, P4SIN, P5SIN]);
        let pc = poly5(x2, [P0COS, P1COS, P2COS, P3COS, P4COS, P5COS]);
        let sin_r = (x * x2) * ps + x;
        let cos_r = (x2 * x2) * pc + (s(1.0) - x2 * s(0.5));
        let overflow = v.simd_ge(s(TWO_52));
        let sin_r = overflow.select(s(0.0), sin_r);
        let cos_r = overflow.select(s(1.0), cos_r);
        let (swap, sin_sign, cos_sign) = quadrant_bits(q, self.to_bits());
        let swap = Mask(swap);
        let sin_v = swap.select(cos_r, sin_r).flip_signs_by_bits(sin_sign);
        let cos_v = swap.select(sin_r, cos_r).flip_signs_by_bits(cos_sign);
        let finite = self.is_finite();
        let nan = s(f64::NAN);
        (finite.select(sin_v, nan), finite.select(cos_v, nan))
    }

    /// [`crate::scalar::wrap_angle`] lane by lane, the same bits: `(a + pi) mod 2 pi - pi` in
    /// `[-pi, pi)`. Lanes with `a + pi` in `[-2 pi, 4 pi)` take a vector path (there `fmod` is
    /// the identity or an exact subtraction, Sterbenz), the others the scalar function.
    #[inline(always)]
    pub fn wrap_angle(self) -> Self {
        use std::f64::consts::{PI, TAU};
        let s = Self::splat;
        let v = self + s(PI);
        let below = v.simd_lt(s(0.0));
        let above = v.simd_ge(s(TAU));
        // `rem_euclid`: a negative remainder gets `+ 2 pi` (rounded, as the scalar code does).
        let r = below.select(v + s(TAU), above.select(v - s(TAU), v));
        let near = v.simd_ge(s(-TAU)) & v.simd_lt(s(2.0 * TAU));
        let out = r - s(PI);
        if near.all() {
            return out;
        }
        let mut o = out.0;
        for l in 0..W {
            if !near.test(l) {
                o[l] = crate::scalar::wrap_angle(self.0[l]);
            }
        }
        Self(o)
    }
}

/// Whether `m` holds in lane `l`, as a plain `bool` array (for per-lane bookkeeping).
#[inline(always)]
pub fn mask_bools<const W: usize>(m: Mask<W>) -> [bool; W] {
    let mut out = [false; W];
    for l in 0..W {
        out[l] = m.test(l);
    }
    out
}
