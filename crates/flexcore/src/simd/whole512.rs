//! The 8-lane operations as 512-bit instructions, in every x86-64 build: 8- and 16-lane kernels
//! (16 lanes are two 8-lane halves) run only inside [`dispatch`](super::dispatch)'s AVX-512
//! function (`W = 16` is that level's width and no other's), where these `#[inline(always)]`
//! functions and the intrinsics in them are compiled with AVX-512 F/DQ/VL, whether or not the
//! build target has it.
//!
//! Why: LLVM's tuning for these CPUs (`prefer-256-bit`) makes its vectorisers split the
//! `[f64; 8]` loops of [`Lanes<8>`](super::Lanes) into two 256-bit halves, and the halves it
//! could not keep apart it joins again with a few 512-bit instructions. While a 512-bit
//! instruction is in flight Intel cores fuse port 1's vector unit into port 0, so the 256-bit
//! work around it runs on two ports instead of three: the split kernel ran slower than the
//! 4-lane one (docs/performance.md, "Where the time goes"). Written with `core::arch`
//! intrinsics, whose 512-bit types pin the width, an 8-lane kernel stays whole.
//!
//! Every function is the same IEEE operation lane by lane as the portable loop it replaces
//! (add, sub, mul, div, sqrt, ordered compares, bitwise selects), so results keep their bits.

use std::arch::x86_64::*;

/// `a` as `[T; 8]`; `W == 8` is checked (callers branch on it, so the check folds away).
#[inline(always)]
pub(super) fn to8<const W: usize, T: Copy>(a: [T; W]) -> [T; 8] {
    assert!(W == 8, "512-bit lanes hold 8 values");
    // SAFETY: `W == 8`: both types are eight `T`s.
    unsafe { std::mem::transmute_copy(&a) }
}

/// `a` as `[T; W]`; `W == 8` is checked.
#[inline(always)]
pub(super) fn from8<const W: usize, T: Copy>(a: [T; 8]) -> [T; W] {
    assert!(W == 8, "512-bit lanes hold 8 values");
    // SAFETY: `W == 8`: both types are eight `T`s.
    unsafe { std::mem::transmute_copy(&a) }
}

#[inline(always)]
pub(super) fn pd(a: [f64; 8]) -> __m512d {
    // SAFETY: 64 bytes to 64 bytes, every bit pattern valid in both.
    unsafe { std::mem::transmute(a) }
}

#[inline(always)]
pub(super) fn unpd(a: __m512d) -> [f64; 8] {
    // SAFETY: as in `pd`.
    unsafe { std::mem::transmute(a) }
}

#[inline(always)]
pub(super) fn epi(a: [u64; 8]) -> __m512i {
    // SAFETY: as in `pd`.
    unsafe { std::mem::transmute(a) }
}

#[inline(always)]
pub(super) fn unepi(a: __m512i) -> [u64; 8] {
    // SAFETY: as in `pd`.
    unsafe { std::mem::transmute(a) }
}

/// The doubles whose bits are `a`.
#[inline(always)]
pub(super) fn unpd_bits(a: [u64; 8]) -> [f64; 8] {
    // SAFETY: as in `pd`.
    unsafe { std::mem::transmute(a) }
}

/// The bits of `a`.
#[inline(always)]
pub(super) fn pd_bits(a: [f64; 8]) -> [u64; 8] {
    // SAFETY: as in `pd`.
    unsafe { std::mem::transmute(a) }
}

/// A compare's `k` mask as all-ones / all-zero 64-bit lanes (the layout of `Mask<8>`).
#[inline(always)]
pub(super) fn mask_lanes(k: __mmask8) -> [u64; 8] {
    // SAFETY: the CPU has AVX-512 DQ (8 lanes run only at the AVX-512 level, module docs).
    unepi(unsafe { _mm512_movm_epi64(k) })
}

/// Lane-wise `a op b` for the five IEEE operations.
#[derive(Clone, Copy)]
pub(super) enum Arith {
    Add,
    Sub,
    Mul,
    Div,
}

#[inline(always)]
pub(super) fn arith(op: Arith, a: [f64; 8], b: [f64; 8]) -> [f64; 8] {
    let (a, b) = (pd(a), pd(b));
    // SAFETY: the CPU has AVX-512 F (8 lanes run only at the AVX-512 level, module docs).
    unpd(unsafe {
        match op {
            Arith::Add => _mm512_add_pd(a, b),
            Arith::Sub => _mm512_sub_pd(a, b),
            Arith::Mul => _mm512_mul_pd(a, b),
            Arith::Div => _mm512_div_pd(a, b),
        }
    })
}

#[inline(always)]
pub(super) fn sqrt(a: [f64; 8]) -> [f64; 8] {
    // SAFETY: the CPU has AVX-512 F (module docs).
    unpd(unsafe { _mm512_sqrt_pd(pd(a)) })
}

/// Ordered compares: false where either side is NaN, as Rust's `<`, `<=`, `>`, `>=`.
#[derive(Clone, Copy)]
pub(super) enum Cmp {
    Lt,
    Le,
    Gt,
    Ge,
}

#[inline(always)]
pub(super) fn cmp(op: Cmp, a: [f64; 8], b: [f64; 8]) -> [u64; 8] {
    let (a, b) = (pd(a), pd(b));
    // SAFETY: the CPU has AVX-512 F (module docs).
    let k = unsafe {
        match op {
            Cmp::Lt => _mm512_cmp_pd_mask::<_CMP_LT_OQ>(a, b),
            Cmp::Le => _mm512_cmp_pd_mask::<_CMP_LE_OQ>(a, b),
            Cmp::Gt => _mm512_cmp_pd_mask::<_CMP_GT_OQ>(a, b),
            Cmp::Ge => _mm512_cmp_pd_mask::<_CMP_GE_OQ>(a, b),
        }
    };
    mask_lanes(k)
}

/// Bitwise operations on 64-bit lanes.
#[derive(Clone, Copy)]
pub(super) enum Bits {
    And,
    Or,
    Xor,
    /// `!a & b`.
    AndNot,
    Add,
    Sub,
}

#[inline(always)]
pub(super) fn bits(op: Bits, a: [u64; 8], b: [u64; 8]) -> [u64; 8] {
    let (a, b) = (epi(a), epi(b));
    // SAFETY: the CPU has AVX-512 F (module docs).
    unepi(unsafe {
        match op {
            Bits::And => _mm512_and_si512(a, b),
            Bits::Or => _mm512_or_si512(a, b),
            Bits::Xor => _mm512_xor_si512(a, b),
            Bits::AndNot => _mm512_andnot_si512(a, b),
            Bits::Add => _mm512_add_epi64(a, b),
            Bits::Sub => _mm512_sub_epi64(a, b),
        }
    })
}

/// `a << N` on 64-bit lanes.
#[inline(always)]
pub(super) fn shl<const N: u32>(a: [u64; 8]) -> [u64; 8] {
    // SAFETY: the CPU has AVX-512 F (module docs).
    unepi(unsafe { _mm512_slli_epi64::<N>(epi(a)) })
}

/// `t` where `m` is set, else `f`, bit by bit.
#[inline(always)]
pub(super) fn select(m: [u64; 8], t: [u64; 8], f: [u64; 8]) -> [u64; 8] {
    // 0xCA: `m ? t : f` per bit, with `m`, `t`, `f` as the first, second, third operand.
    // SAFETY: the CPU has AVX-512 F (module docs).
    unepi(unsafe { _mm512_ternarylogic_epi64::<0xCA>(epi(m), epi(t), epi(f)) })
}

/// Whether every (`all`) or some (`!all`) lane of `m` has its top bit set.
#[inline(always)]
pub(super) fn reduce(m: [u64; 8], all: bool) -> bool {
    // SAFETY: the CPU has AVX-512 DQ (module docs).
    let k = unsafe { _mm512_movepi64_mask(epi(m)) };
    if all {
        k == 0xff
    } else {
        k != 0
    }
}

/// Lanes whose bits are not all of `mask`'s bits (`b & mask != mask`): the finite test.
#[inline(always)]
pub(super) fn not_all_of(b: [u64; 8], mask: u64) -> [u64; 8] {
    let m = epi([mask; 8]);
    // SAFETY: the CPU has AVX-512 F (module docs).
    let k = unsafe { _mm512_cmpneq_epi64_mask(_mm512_and_si512(epi(b), m), m) };
    mask_lanes(k)
}
