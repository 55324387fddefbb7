//! The planar chain's hot path: the mass matrix and bias of
//! [`PlanarChain`](super::PlanarChain) with everything constant computed once, when the model is
//! built, and the sparsity of the chain's Jacobians exploited.
//!
//! The equations are those of the module docs of [`planar_chain`](super); what changes is the
//! bookkeeping:
//!
//! * **Constant part of `M`** (`M_const`, `(nq, nq)`, computed once): the rotary inertias
//!   `(I + J_joint) J_phi^T J_phi`, the modal couplings `J_phi^T c^T J_d + J_d^T c J_phi`, the
//!   modal mass blocks `J_d^T M_b J_d` and the payload inertias `J_p J_psi^T J_psi` do not depend
//!   on `q`. A step starts from a copy of `M_const` and adds only the state-dependent terms.
//! * **Active columns**: `J_phi,i` and `J_p,i` are zero outside the joints `0..=i` and the modes
//!   of the links before `i` (`q` orders joints first, so these are two ranges); the loops of
//!   link `i` run over that list only. For a two-link arm this halves the work of link 2 and
//!   removes that of link 1 (its base Jacobian is zero).
//! * **Payload merged with the next body**: the point mass at the tip of link `i - 1` sits at
//!   joint `i` and moves with `J_p,i`, the Jacobian of link `i`'s body terms, so its
//!   `m_p J_p^T J_p` and `m_p J_p^T A` are folded into link `i`'s `m J_p^T J_p` and `m J_p^T A`
//!   (`m_eff = m_i + m_p,i-1`); only the last payload has a pass of its own.
//! * Flat arrays (`M` written through its column-major slice, the Jacobian as two `(nq,)`
//!   rows updated in place link by link), one `sin` and one `cos` per link, no allocation; the
//!   Cholesky solve on the same flat slice ([`solve_spd_flat`]: the operations of
//!   `solve_spd_in_place`, bit for bit).
//!
//! The result equals the reference assembly
//! ([`PlanarChain::mass_matrix_reference`](super::PlanarChain::mass_matrix_reference) and
//! [`PlanarChain::bias_reference`](super::PlanarChain::bias_reference)) to rounding: the same
//! terms summed in another order (`tests/flexcore/planar_chain_fast.rs`).

// Index loops over small matrices mirror the formulas above.
#![allow(clippy::needless_range_loop)]

use super::Body;
use crate::error::ModelError;
use crate::linalg::unrolled_sum;
use crate::scalar::Real;

#[path = "planar_chain_lanes.rs"]
pub(crate) mod lanes;

/// The constants of one link of the fast assembly.
#[derive(Debug, Clone)]
struct KernelLink {
    /// Range of this link's active columns in [`ChainKernel::cols`] and
    /// [`ChainKernel::phi_grad`].
    active: std::ops::Range<usize>,
    /// Index in `q` of the first modal coordinate, number of modes.
    offset: usize,
    n: usize,
    /// Body mass plus the payload of the previous link's tip (kg): the mass moving with
    /// `J_p,i`'s point terms.
    mass_at_joint: f64,
    first_moment: f64,
    length: f64,
    tip_mass: f64,
    friction: f64,
    /// `(n,)` `int rho phi`, `phi(L)`, modal damping.
    a: Vec<f64>,
    tip: Vec<f64>,
    damping: Vec<f64>,
    /// `(n, n)` row-major `M_b - P` (the modal mass of the `phidot^2` terms) and stiffness.
    mb_spin: Vec<f64>,
    k: Vec<f64>,
}

/// The fast assembly of a planar chain (built once by [`ChainKernel::new`]).
#[derive(Debug, Clone)]
pub(crate) struct ChainKernel {
    nq: usize,
    gravity: [f64; 2],
    /// `(nq, nq)` column-major: the part of `M` that does not depend on `q`.
    mass_const: Vec<f64>,
    links: Vec<KernelLink>,
    /// Active columns of every link, concatenated (ascending within a link).
    cols: Vec<usize>,
    /// `d phi_i / d q_col` for the columns of `cols`.
    phi_grad: Vec<f64>,
    /// Columns of the chain tip's Jacobian `J_p,n`: every joint but the last, every mode.
    tip_cols: Vec<usize>,
}

/// Scratch of the fast assembly: `(nq,)` rows of the current joint's Jacobian `J_p,i` (x and
/// y), `g . J_p,i`, and `(max modes,)` `(M_b - P) delta`.
#[derive(Debug, Clone)]
pub(super) struct KernelWork<T> {
    jx: Vec<T>,
    jy: Vec<T>,
    gj: Vec<T>,
    mbd: Vec<T>,
}

fn row_major(m: &nalgebra::DMatrix<f64>) -> Vec<f64> {
    let n = m.nrows();
    (0..n * n).map(|k| m[(k / n, k % n)]).collect()
}

impl ChainKernel {
    /// Precomputes the constants from the chain's bodies and the gradient rows `jphi`
    /// (`jphi(i, col)` = `d phi_i / d q_col`).
    pub(super) fn new(
        bodies: &[Body],
        jphi: &nalgebra::DMatrix<f64>,
        gravity: [f64; 2],
        nq: usize,
    ) -> Self {
        let n_links = bodies.len();
        let mut cols = Vec::new();
        let mut phi_grad = Vec::new();
        let mut links = Vec::with_capacity(n_links);
        let mut mass_const = vec![0.0; nq * nq];
        // Symmetric accumulation: both triangles, so the copy at run time is the whole matrix.
        let mut add = |r: usize, c: usize, v: f64| {
            mass_const[c * nq + r] += v;
            if r != c {
                mass_const[r * nq + c] += v;
            }
        };
        for (i, b) in bodies.iter().enumerate() {
            let start = cols.len();
            for col in (0..=i).chain(n_links..b.offset) {
                cols.push(col);
                phi_grad.push(jphi[(i, col)]);
            }
            let active = start..cols.len();
            // (I + J_joint) J_phi^T J_phi; the payload's rotary inertia turns with
            // J_psi = J_phi,i + slope^T on the own modes.
            let rot = b.inertia + b.joint_inertia;
            let mut psi: Vec<(usize, f64)> =
                active.clone().map(|p| (cols[p], phi_grad[p])).collect();
            for k in 0..b.n {
                psi.push((b.offset + k, b.slope[k]));
            }
            for (p, &(r, fr)) in psi.iter().enumerate() {
                for &(c, fc) in &psi[p..] {
                    let mut v = b.tip_inertia * fr * fc;
                    if c < b.offset {
                        v += rot * fr * fc;
                    }
                    add(r, c, v);
                }
            }
            // J_phi^T c^T J_d + J_d^T c J_phi and the modal mass block.
            for k in 0..b.n {
                for p in active.clone() {
                    add(cols[p], b.offset + k, b.c[k] * phi_grad[p]);
                }
                for l in k..b.n {
                    add(b.offset + k, b.offset + l, b.mb[(k, l)]);
                }
            }
            let previous_tip = if i == 0 { 0.0 } else { bodies[i - 1].tip_mass };
            links.push(KernelLink {
                active,
                offset: b.offset,
                n: b.n,
                mass_at_joint: b.mass + previous_tip,
                first_moment: b.first_moment,
                length: b.length,
                tip_mass: b.tip_mass,
                friction: b.friction,
                a: b.a.clone(),
                tip: b.tip.clone(),
                damping: b.damping.clone(),
                mb_spin: row_major(&b.mb_spin),
                k: row_major(&b.k),
            });
        }
        // J_p,n depends on every coordinate.
        let tip_cols = (0..nq).collect();
        Self {
            nq,
            gravity,
            mass_const,
            links,
            cols,
            phi_grad,
            tip_cols,
        }
    }

    /// The scratch for [`ChainKernel::assemble`].
    pub(super) fn make_work<T: Real>(&self) -> KernelWork<T> {
        let max_modes = self.links.iter().map(|l| l.n).max().unwrap_or(0);
        KernelWork {
            jx: vec![T::zero(); self.nq],
            jy: vec![T::zero(); self.nq],
            gj: vec![T::zero(); self.nq],
            mbd: vec![T::zero(); max_modes],
        }
    }

    /// The mass matrix into `mass` (`(nq, nq)` column-major slice, if given) and the bias
    /// `h(q, qdot)` into `bias` (`(nq,)`, if `qd` and `bias` are given), as
    /// [`PlanarChain::assemble_reference`](super::PlanarChain) does.
    pub(super) fn assemble<T: Real>(
        &self,
        work: &mut KernelWork<T>,
        q: &[T],
        qd: Option<&[T]>,
        mut mass: Option<&mut [T]>,
        bias: Option<&mut [T]>,
    ) {
        let nq = self.nq;
        let two = T::c(2.0);
        if let Some(m) = mass.as_deref_mut() {
            for (o, &v) in m.iter_mut().zip(&self.mass_const) {
                *o = T::c(v);
            }
        }
        // The bias needs the rates; a call without them assembles the mass matrix only.
        let mut rates = match (qd, bias) {
            (Some(qd), Some(h)) => {
                h.fill(T::zero());
                Some((qd, h))
            }
            _ => None,
        };
        let KernelWork { jx, jy, gj, mbd } = work;
        jx.fill(T::zero());
        jy.fill(T::zero());
        // Velocity-product acceleration minus gravity of the current joint.
        let mut acc = [T::c(-self.gravity[0]), T::c(-self.gravity[1])];
        for (i, b) in self.links.iter().enumerate() {
            let cols = &self.cols[b.active.clone()];
            let grad = &self.phi_grad[b.active.clone()];
            // phi_i = J_phi,i q, summed over the nonzero gradient in column order.
            let mut phi = T::zero();
            for (&col, &f) in cols.iter().zip(grad) {
                phi += T::c(f) * q[col];
            }
            let (s, c) = (phi.sin(), phi.cos());
            let e1 = [s, -c];
            let e2 = [c, s];
            let (off, n) = (b.offset, b.n);
            let delta = &q[off..off + n];
            let mut a_delta = T::zero();
            let mut w_tip = T::zero();
            let mut d_mb_d = T::zero();
            for k in 0..n {
                a_delta += T::c(b.a[k]) * delta[k];
                w_tip += T::c(b.tip[k]) * delta[k];
                let row = &b.mb_spin[k * n..(k + 1) * n];
                let mut v = T::zero();
                for l in 0..n {
                    v += T::c(row[l]) * delta[l];
                }
                mbd[k] = v;
                d_mb_d += delta[k] * v;
            }
            if let Some(m) = mass.as_deref_mut() {
                let sm = T::c(b.first_moment);
                let g = [-a_delta * e1[0] + sm * e2[0], -a_delta * e1[1] + sm * e2[1]];
                for &r in cols {
                    gj[r] = g[0] * jx[r] + g[1] * jy[r];
                }
                let mi = T::c(b.mass_at_joint);
                for (p, &c) in cols.iter().enumerate() {
                    let (kx, ky, gc, fc) = (jx[c], jy[c], gj[c], T::c(grad[p]));
                    let column = &mut m[c * nq..c * nq + nq];
                    for (&r, &fr) in cols[..=p].iter().zip(&grad[..=p]) {
                        let fr = T::c(fr);
                        column[r] += mi * (jx[r] * kx + jy[r] * ky)
                            + gj[r] * fc
                            + fr * gc
                            + d_mb_d * fr * fc;
                    }
                }
                for k in 0..n {
                    let ak = T::c(b.a[k]);
                    let column = &mut m[(off + k) * nq..(off + k + 1) * nq];
                    for &r in cols {
                        column[r] += ak * (e2[0] * jx[r] + e2[1] * jy[r]);
                    }
                }
            }
            if let Some((qd, h)) = rates.as_mut() {
                let mut phid = T::zero();
                for (&col, &f) in cols.iter().zip(grad) {
                    phid += T::c(f) * qd[col];
                }
                let deltad = &qd[off..off + n];
                let mut a_deltad = T::zero();
                let mut d_mb_dd = T::zero();
                let mut wd_tip = T::zero();
                for k in 0..n {
                    a_deltad += T::c(b.a[k]) * deltad[k];
                    d_mb_dd += mbd[k] * deltad[k];
                    wd_tip += T::c(b.tip[k]) * deltad[k];
                }
                let ph2 = phid * phid;
                let sm = T::c(b.first_moment);
                let mj = T::c(b.mass_at_joint);
                let force = [
                    mj * acc[0]
                        - ph2 * (sm * e1[0] + a_delta * e2[0])
                        - two * phid * a_deltad * e1[0],
                    mj * acc[1]
                        - ph2 * (sm * e1[1] + a_delta * e2[1])
                        - two * phid * a_deltad * e1[1],
                ];
                let e1a = e1[0] * acc[0] + e1[1] * acc[1];
                let e2a = e2[0] * acc[0] + e2[1] * acc[1];
                let torque = -a_delta * e1a + sm * e2a + two * phid * d_mb_dd;
                for (&r, &fr) in cols.iter().zip(grad) {
                    h[r] += jx[r] * force[0] + jy[r] * force[1] + T::c(fr) * torque;
                }
                for k in 0..n {
                    let row = &b.k[k * n..(k + 1) * n];
                    let mut kd = T::zero();
                    for l in 0..n {
                        kd += T::c(row[l]) * delta[l];
                    }
                    h[off + k] +=
                        T::c(b.a[k]) * e2a - ph2 * mbd[k] + kd + T::c(b.damping[k]) * deltad[k];
                }
                h[i] += T::c(b.friction) * qd[i];
                // Acceleration of the next joint.
                let l = T::c(b.length);
                for d in 0..2 {
                    acc[d] =
                        acc[d] - ph2 * (l * e1[d] + w_tip * e2[d]) - two * phid * wd_tip * e1[d];
                }
            }
            // J_p,i+1 = J_p,i + (-w e1 + L e2) J_phi,i + e2 tip^T J_d, in place.
            let l = T::c(b.length);
            let lever = [-w_tip * e1[0] + l * e2[0], -w_tip * e1[1] + l * e2[1]];
            for (&col, &f) in cols.iter().zip(grad) {
                let f = T::c(f);
                jx[col] += lever[0] * f;
                jy[col] += lever[1] * f;
            }
            for k in 0..n {
                jx[off + k] += e2[0] * T::c(b.tip[k]);
                jy[off + k] += e2[1] * T::c(b.tip[k]);
            }
        }
        // The last payload (the others were folded into the next link's body terms).
        let last = &self.links[self.links.len() - 1];
        if last.tip_mass != 0.0 {
            let mp = T::c(last.tip_mass);
            if let Some(m) = mass.as_deref_mut() {
                for (p, &c) in self.tip_cols.iter().enumerate() {
                    let (kx, ky) = (mp * jx[c], mp * jy[c]);
                    let column = &mut m[c * nq..c * nq + nq];
                    for &r in &self.tip_cols[..=p] {
                        column[r] += jx[r] * kx + jy[r] * ky;
                    }
                }
            }
            if let Some((_, h)) = rates.as_mut() {
                let f = [mp * acc[0], mp * acc[1]];
                for &r in &self.tip_cols {
                    h[r] += jx[r] * f[0] + jy[r] * f[1];
                }
            }
        }
        if let Some(m) = mass {
            for c in 0..nq {
                for r in c + 1..nq {
                    m[c * nq + r] = m[r * nq + c];
                }
            }
        }
    }
}

/// Solves `mass x = rhs` in place, `mass` `(n, n)` column-major (overwritten by its Cholesky
/// factor), `rhs` `(n,)` (overwritten by `x`): [`solve_spd_in_place`] on a flat slice, the same
/// operations in the same order (so the same bits, the same errors), without the generic
/// matrix indexing that made the solve a quarter of the chain's step.
///
/// [`solve_spd_in_place`]: crate::model::spd::solve_spd_in_place
pub(super) fn solve_spd_flat<T: Real>(mass: &mut [T], rhs: &mut [T]) -> Result<(), ModelError> {
    let n = rhs.len();
    debug_assert_eq!(mass.len(), n * n);
    if !(mass.iter().all(|v| v.is_finite()) && rhs.iter().all(|v| v.is_finite())) {
        return Err(ModelError::NonFinite);
    }
    // Left-looking Cholesky, column j from the columns before it (`linalg::cholesky_in_place`).
    for j in 0..n {
        let (done, rest) = mass.split_at_mut(j * n);
        let col = &mut rest[..n];
        for k in 0..j {
            let prev = &done[k * n..(k + 1) * n];
            let factor = -prev[j];
            for i in j..n {
                col[i] = factor * prev[i] * T::one() + T::one() * col[i];
            }
        }
        let diag = col[j];
        let root = if diag.is_zero() {
            None
        } else {
            diag.try_sqrt()
        };
        match root {
            Some(d) if d.is_finite() => {
                col[j] = d;
                for v in &mut col[j + 1..] {
                    *v /= d;
                }
            }
            _ => return Err(ModelError::MassMatrixNotPositiveDefinite),
        }
    }
    // L y = b, an axpy per column; L^T x = y, a dot product per row (`linalg::cholesky_solve`).
    for i in 0..n {
        let col = &mass[i * n..(i + 1) * n];
        let coeff = rhs[i] / col[i];
        rhs[i] = coeff;
        for r in i + 1..n {
            rhs[r] = -coeff * col[r] * T::one() + T::one() * rhs[r];
        }
    }
    for i in (0..n).rev() {
        let col = &mass[i * n..(i + 1) * n];
        let dot = unrolled_dot(&col[i + 1..], &rhs[i + 1..]);
        rhs[i] = (rhs[i] - dot) / col[i];
    }
    if rhs.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(ModelError::NonFinite)
    }
}

/// `sum_k l[k] b[k]` summed as the crate's Cholesky solve sums it ([`unrolled_sum`]).
#[inline(always)]
fn unrolled_dot<T: Real>(l: &[T], b: &[T]) -> T {
    unrolled_sum(l.len(), |k| l[k] * b[k])
}
