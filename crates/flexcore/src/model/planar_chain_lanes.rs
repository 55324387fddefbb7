//! The planar chain's fast assembly ([`ChainKernel::assemble`]) and its Cholesky solve
//! ([`solve_spd_flat`]) over `W` rollouts in SIMD lanes, for the batch engine's lane paths
//! (`rollout::lanes_chain`, `rollout::lanes_flexible_joint`).
//!
//! Every function here is the scalar one with `f64` replaced by [`Lanes<W>`]: the same terms in
//! the same order (Rust never fuses or reorders floating-point operations), so every lane gets
//! the bits the scalar code gives its rollout. The chain's scalar assembly takes `sin` and `cos`
//! from the standard library (not the lane `sin_cos` of [`crate::simd`]), so the lanes call the
//! same functions lane by lane: switching the scalar path to the vector `sin_cos` would change
//! the example outputs. The models of one group may differ in their values but not in their
//! structure (links, modes, active columns, whether the last link carries a payload):
//! [`ChainKernel::same_lane_structure`] is the test.
//!
//! [`solve_spd_flat`]: super::solve_spd_flat

// Index loops on purpose: they mirror the scalar code line for line (same operation order).
#![allow(clippy::needless_range_loop)]

use super::ChainKernel;
use crate::simd::{Lanes, Mask};

/// Per-lane outcome of a lane function: fine.
pub(crate) const LANE_OK: u8 = 0;
/// Per-lane outcome: the scalar `ModelError::NonFinite`.
pub(crate) const LANE_NON_FINITE: u8 = 1;
/// Per-lane outcome: the scalar `ModelError::MassMatrixNotPositiveDefinite`.
pub(crate) const LANE_NOT_SPD: u8 = 2;

impl ChainKernel {
    /// Visits every constant the lane assembly reads, in the order it reads them: gravity (2),
    /// `M_const` (`nq^2`), the active gradients, then per link `a`, `tip`, `damping` (`n`
    /// each), `mb_spin`, `k` (`n^2` each) and five scalars.
    fn visit_constants(&self, mut put: impl FnMut(f64)) {
        put(self.gravity[0]);
        put(self.gravity[1]);
        self.mass_const.iter().for_each(|&v| put(v));
        self.phi_grad.iter().for_each(|&v| put(v));
        for b in &self.links {
            for v in b.a.iter().chain(&b.tip).chain(&b.damping) {
                put(*v);
            }
            for v in b.mb_spin.iter().chain(&b.k) {
                put(*v);
            }
            for v in [
                b.mass_at_joint,
                b.first_moment,
                b.length,
                b.tip_mass,
                b.friction,
            ] {
                put(v);
            }
        }
    }

    fn n_constants(&self) -> usize {
        let mut n = 0;
        self.visit_constants(|_| n += 1);
        n
    }

    fn max_modes(&self) -> usize {
        self.links.iter().map(|l| l.n).max().unwrap_or(0)
    }

    /// Lanes of scratch [`ChainLanes::load`] takes: the constants and the work rows.
    pub(crate) fn lane_scratch(&self) -> usize {
        self.n_constants() + 3 * self.nq + self.max_modes()
    }

    /// Whether `other` runs in the same lane group as `self`: the same coordinates, links,
    /// modes and active columns, and a payload on the last link in both or in neither (the
    /// scalar assembly skips that pass on a zero payload).
    pub(crate) fn same_lane_structure(&self, other: &Self) -> bool {
        let last_payload = |k: &Self| k.links.last().is_some_and(|l| l.tip_mass != 0.0);
        self.nq == other.nq
            && self.cols == other.cols
            && self.tip_cols == other.tip_cols
            && last_payload(self) == last_payload(other)
            && self.links.len() == other.links.len()
            && self
                .links
                .iter()
                .zip(&other.links)
                .all(|(a, b)| a.active == b.active && a.offset == b.offset && a.n == b.n)
    }
}

/// Hands out the next `len` lanes of a constants slice.
#[inline(always)]
fn take<'a, const W: usize>(c: &mut &'a [Lanes<W>], len: usize) -> &'a [Lanes<W>] {
    let (out, rest) = c.split_at(len);
    *c = rest;
    out
}

/// The assembly of `W` chains of one structure: their constants lane by lane and the work rows
/// of [`KernelWork`](super::KernelWork) (`jx`, `jy`, `gj`: `nq`; `mbd`: max modes).
pub(crate) struct ChainLanes<'a, const W: usize> {
    /// Lane 0's kernel: the structure every lane shares.
    kernel: &'a ChainKernel,
    consts: &'a [Lanes<W>],
    jx: &'a mut [Lanes<W>],
    jy: &'a mut [Lanes<W>],
    gj: &'a mut [Lanes<W>],
    mbd: &'a mut [Lanes<W>],
}

impl<'a, const W: usize> ChainLanes<'a, W> {
    /// Gathers the constants of `kernels` (one structure, [`ChainKernel::same_lane_structure`])
    /// into the first [`ChainKernel::lane_scratch`] lanes of `scratch`; returns the rest.
    #[inline(always)]
    pub(crate) fn load(
        kernels: &[&'a ChainKernel; W],
        scratch: &'a mut [Lanes<W>],
    ) -> (Self, &'a mut [Lanes<W>]) {
        let k0 = kernels[0];
        let (consts, rest) = scratch.split_at_mut(k0.n_constants());
        for (l, k) in kernels.iter().enumerate() {
            let mut i = 0;
            k.visit_constants(|v| {
                consts[i].0[l] = v;
                i += 1;
            });
        }
        let (jx, rest) = rest.split_at_mut(k0.nq);
        let (jy, rest) = rest.split_at_mut(k0.nq);
        let (gj, rest) = rest.split_at_mut(k0.nq);
        let (mbd, rest) = rest.split_at_mut(k0.max_modes());
        let lanes = Self {
            kernel: k0,
            consts,
            jx,
            jy,
            gj,
            mbd,
        };
        (lanes, rest)
    }

    /// The number of coordinates `nq` of the chains.
    pub(crate) fn nq(&self) -> usize {
        self.kernel.nq
    }

    /// `M(q)` into `m` (`(nq, nq)` column-major) and `h(q, qdot)` into `h` (`(nq,)`), lane by
    /// lane; mirrors [`ChainKernel::assemble`] called with both outputs. `nq` is
    /// [`ChainLanes::nq`], passed in so that a caller can make it a constant (the loops over
    /// `M` then have a known length).
    #[inline(always)]
    pub(crate) fn mass_and_bias(
        &mut self,
        nq: usize,
        q: &[Lanes<W>],
        qd: &[Lanes<W>],
        m: &mut [Lanes<W>],
        h: &mut [Lanes<W>],
    ) {
        let kernel = self.kernel;
        debug_assert_eq!(nq, kernel.nq);
        let (m, h) = (&mut m[..nq * nq], &mut h[..nq]);
        let zero = Lanes::<W>::splat(0.0);
        let two = Lanes::<W>::splat(2.0);
        let mut c = self.consts;
        let gravity = take(&mut c, 2);
        m.copy_from_slice(take(&mut c, nq * nq));
        let phi_grad = take(&mut c, kernel.phi_grad.len());
        h.fill(zero);
        let (jx, jy, gj, mbd) = (&mut *self.jx, &mut *self.jy, &mut *self.gj, &mut *self.mbd);
        jx.fill(zero);
        jy.fill(zero);
        let mut acc = [-gravity[0], -gravity[1]];
        for (i, b) in kernel.links.iter().enumerate() {
            let (off, n) = (b.offset, b.n);
            let a = take(&mut c, n);
            let tip = take(&mut c, n);
            let damping = take(&mut c, n);
            let mb_spin = take(&mut c, n * n);
            let stiffness = take(&mut c, n * n);
            let scalars = take(&mut c, 5);
            let (mass_at_joint, first_moment, length, friction) =
                (scalars[0], scalars[1], scalars[2], scalars[4]);
            let cols = &kernel.cols[b.active.clone()];
            let grad = &phi_grad[b.active.clone()];
            let mut phi = zero;
            for (&col, &f) in cols.iter().zip(grad) {
                phi += f * q[col];
            }
            // The scalar assembly's `phi.sin()` and `phi.cos()`: the standard library's.
            let s = Lanes::new(std::array::from_fn(|l| phi.0[l].sin()));
            let co = Lanes::new(std::array::from_fn(|l| phi.0[l].cos()));
            let e1 = [s, -co];
            let e2 = [co, s];
            let delta = &q[off..off + n];
            let mut a_delta = zero;
            let mut w_tip = zero;
            let mut d_mb_d = zero;
            for k in 0..n {
                a_delta += a[k] * delta[k];
                w_tip += tip[k] * delta[k];
                let row = &mb_spin[k * n..(k + 1) * n];
                let mut v = zero;
                for l in 0..n {
                    v += row[l] * delta[l];
                }
                mbd[k] = v;
                d_mb_d += delta[k] * v;
            }
            let sm = first_moment;
            let g = [-a_delta * e1[0] + sm * e2[0], -a_delta * e1[1] + sm * e2[1]];
            for &r in cols {
                gj[r] = g[0] * jx[r] + g[1] * jy[r];
            }
            let mi = mass_at_joint;
            for (p, &cc) in cols.iter().enumerate() {
                let (kx, ky, gc, fc) = (jx[cc], jy[cc], gj[cc], grad[p]);
                let column = &mut m[cc * nq..cc * nq + nq];
                for (&r, &fr) in cols[..=p].iter().zip(&grad[..=p]) {
                    column[r] +=
                        mi * (jx[r] * kx + jy[r] * ky) + gj[r] * fc + fr * gc + d_mb_d * fr * fc;
                }
            }
            for k in 0..n {
                let ak = a[k];
                let column = &mut m[(off + k) * nq..(off + k + 1) * nq];
                for &r in cols {
                    column[r] += ak * (e2[0] * jx[r] + e2[1] * jy[r]);
                }
            }
            let mut phid = zero;
            for (&col, &f) in cols.iter().zip(grad) {
                phid += f * qd[col];
            }
            let deltad = &qd[off..off + n];
            let mut a_deltad = zero;
            let mut d_mb_dd = zero;
            let mut wd_tip = zero;
            for k in 0..n {
                a_deltad += a[k] * deltad[k];
                d_mb_dd += mbd[k] * deltad[k];
                wd_tip += tip[k] * deltad[k];
            }
            let ph2 = phid * phid;
            let mj = mass_at_joint;
            let force = [
                mj * acc[0] - ph2 * (sm * e1[0] + a_delta * e2[0]) - two * phid * a_deltad * e1[0],
                mj * acc[1] - ph2 * (sm * e1[1] + a_delta * e2[1]) - two * phid * a_deltad * e1[1],
            ];
            let e1a = e1[0] * acc[0] + e1[1] * acc[1];
            let e2a = e2[0] * acc[0] + e2[1] * acc[1];
            let torque = -a_delta * e1a + sm * e2a + two * phid * d_mb_dd;
            for (&r, &fr) in cols.iter().zip(grad) {
                h[r] += jx[r] * force[0] + jy[r] * force[1] + fr * torque;
            }
            for k in 0..n {
                let row = &stiffness[k * n..(k + 1) * n];
                let mut kd = zero;
                for l in 0..n {
                    kd += row[l] * delta[l];
                }
                h[off + k] += a[k] * e2a - ph2 * mbd[k] + kd + damping[k] * deltad[k];
            }
            h[i] += friction * qd[i];
            let l = length;
            for d in 0..2 {
                acc[d] = acc[d] - ph2 * (l * e1[d] + w_tip * e2[d]) - two * phid * wd_tip * e1[d];
            }
            let lever = [-w_tip * e1[0] + l * e2[0], -w_tip * e1[1] + l * e2[1]];
            for (&col, &f) in cols.iter().zip(grad) {
                jx[col] += lever[0] * f;
                jy[col] += lever[1] * f;
            }
            for k in 0..n {
                jx[off + k] += e2[0] * tip[k];
                jy[off + k] += e2[1] * tip[k];
            }
        }
        let last = &kernel.links[kernel.links.len() - 1];
        if last.tip_mass != 0.0 {
            // The last link's payload, from the scalars it left behind.
            let mp = self.consts[self.consts.len() - 2];
            for (p, &cc) in kernel.tip_cols.iter().enumerate() {
                let (kx, ky) = (mp * jx[cc], mp * jy[cc]);
                let column = &mut m[cc * nq..cc * nq + nq];
                for &r in &kernel.tip_cols[..=p] {
                    column[r] += jx[r] * kx + jy[r] * ky;
                }
            }
            let f = [mp * acc[0], mp * acc[1]];
            for &r in &kernel.tip_cols {
                h[r] += jx[r] * f[0] + jy[r] * f[1];
            }
        }
        for cc in 0..nq {
            for r in cc + 1..nq {
                m[cc * nq + r] = m[r * nq + cc];
            }
        }
    }
}

/// `sum_k term(k)` in [`unrolled_sum`](crate::linalg::unrolled_sum)'s order, lane by lane.
#[inline(always)]
fn unrolled_sum<const W: usize>(len: usize, term: impl Fn(usize) -> Lanes<W>) -> Lanes<W> {
    let zero = Lanes::<W>::splat(0.0);
    let mut acc = [zero; 8];
    let mut k = 0;
    while len - k >= 8 {
        for (m, a) in acc.iter_mut().enumerate() {
            *a += term(k + m);
        }
        k += 8;
    }
    let mut res = zero;
    res += acc[0] + acc[4];
    res += acc[1] + acc[5];
    res += acc[2] + acc[6];
    res += acc[3] + acc[7];
    for k in k..len {
        res += term(k);
    }
    res
}

/// Sets `code` for the lanes of `failed` that have no failure yet.
#[inline(always)]
fn mark<const W: usize>(codes: &mut [u8; W], failed: Mask<W>, code: u8) {
    if failed.any() {
        for l in 0..W {
            if failed.test(l) && codes[l] == LANE_OK {
                codes[l] = code;
            }
        }
    }
}

/// Solves `mass x = rhs` in place lane by lane (`mass` `(n, n)` column-major, overwritten by its
/// Cholesky factor; `rhs` `(n,)`, overwritten by `x`); mirrors [`solve_spd_flat`], whose checks
/// stop at the first failure: each lane's code is that first failure ([`LANE_OK`],
/// [`LANE_NON_FINITE`], [`LANE_NOT_SPD`]); a failed lane's values are garbage.
///
/// [`solve_spd_flat`]: super::solve_spd_flat
#[inline(always)]
pub(crate) fn solve_spd_lanes<const W: usize>(
    mass: &mut [Lanes<W>],
    rhs: &mut [Lanes<W>],
) -> [u8; W] {
    let n = rhs.len();
    let zero = Lanes::<W>::splat(0.0);
    let one = Lanes::<W>::splat(1.0);
    let mut codes = [LANE_OK; W];
    let mut finite = Mask::splat(true);
    for v in mass.iter().chain(rhs.iter()) {
        finite = finite & v.is_finite();
    }
    mark(&mut codes, !finite, LANE_NON_FINITE);
    for j in 0..n {
        let (done, rest) = mass.split_at_mut(j * n);
        let col = &mut rest[..n];
        for k in 0..j {
            let prev = &done[k * n..(k + 1) * n];
            let factor = -prev[j];
            for i in j..n {
                col[i] = factor * prev[i] * one + one * col[i];
            }
        }
        let diag = col[j];
        let d = diag.sqrt();
        // The scalar test: `diag` nonzero with `try_sqrt` (`diag >= 0`) giving a finite root.
        let spd = diag.simd_gt(zero) & d.is_finite();
        mark(&mut codes, !spd, LANE_NOT_SPD);
        col[j] = d;
        for v in &mut col[j + 1..] {
            *v = *v / d;
        }
    }
    for i in 0..n {
        let col = &mass[i * n..(i + 1) * n];
        let coeff = rhs[i] / col[i];
        rhs[i] = coeff;
        for r in i + 1..n {
            rhs[r] = -coeff * col[r] * one + one * rhs[r];
        }
    }
    for i in (0..n).rev() {
        let col = &mass[i * n..(i + 1) * n];
        let (l, b) = (&col[i + 1..], &rhs[i + 1..]);
        let dot = unrolled_sum(l.len(), |k| l[k] * b[k]);
        rhs[i] = (rhs[i] - dot) / col[i];
    }
    let mut finite = Mask::splat(true);
    for v in rhs.iter() {
        finite = finite & v.is_finite();
    }
    mark(&mut codes, !finite, LANE_NON_FINITE);
    codes
}
