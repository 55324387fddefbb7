//! The planar chain's reference assembly: the mass matrix and bias computed term by term as the
//! module docs of [`planar_chain`](super) write them, over the full width of `q`, every
//! constant re-derived on every call. This was the hot path before
//! [`planar_chain_fast`](super::fast); it is kept (not used in simulation) as the second
//! implementation the fast assembly is tested against (`tests/flexcore/planar_chain_fast.rs`).

// Index loops over small matrices mirror the formulas of the module docs.
#![allow(clippy::needless_range_loop)]

use super::PlanarChain;
use crate::error::ModelError;
use crate::model::spd::solve_spd_in_place;
use crate::scalar::Real;
use nalgebra::DMatrix;

#[derive(Debug, Clone)]
pub(super) struct Work<T> {
    /// `(2 (n + 1), nq)`: rows `2i, 2i+1` are `J_p,i`, the last pair the chain tip.
    jac: DMatrix<T>,
    /// `(nq,)` scratch row (`J_psi`).
    row: Vec<T>,
    /// `(max modes,)` scratch `M_b delta`.
    mbd: Vec<T>,
}

impl PlanarChain {
    fn reference_work<T: Real>(&self) -> Work<T> {
        let max_modes = self.bodies.iter().map(|b| b.n).max().unwrap_or(0);
        Work {
            jac: DMatrix::zeros(2 * (self.bodies.len() + 1), self.nq),
            row: vec![T::zero(); self.nq],
            mbd: vec![T::zero(); max_modes],
        }
    }

    /// The mass matrix `(nq, nq)` by the reference assembly (allocates: for tests).
    pub fn mass_matrix_reference<T: Real>(&self, q: &[T], out: &mut DMatrix<T>) {
        let mut work = self.reference_work();
        self.assemble_reference(&mut work, q, None, Some(out), None);
    }

    /// The bias `h(q, qdot)` `(nq,)` by the reference assembly (allocates: for tests).
    pub fn bias_reference<T: Real>(&self, q: &[T], qd: &[T], out: &mut [T]) {
        let mut work = self.reference_work();
        self.assemble_reference(&mut work, q, Some(qd), None, Some(out));
    }

    /// The forward dynamics `qdd = M^-1 (B u - h)` `(nq,)` by the reference assembly and the
    /// dense Cholesky solve (allocates: for tests).
    pub fn forward_dynamics_reference<T: Real>(
        &self,
        q: &[T],
        qd: &[T],
        u: &[T],
        qdd: &mut [T],
    ) -> Result<(), ModelError> {
        let mut work = self.reference_work();
        let mut mass = DMatrix::zeros(self.nq, self.nq);
        let mut rhs = vec![T::zero(); self.nq];
        self.assemble_reference(&mut work, q, Some(qd), Some(&mut mass), Some(&mut rhs));
        for (o, h) in qdd.iter_mut().zip(rhs.iter()) {
            *o = -*h;
        }
        for (col, &joint) in self.inputs.iter().enumerate() {
            qdd[joint] += u[col];
        }
        solve_spd_in_place(&mut mass, qdd)
    }

    /// The common pass: mass matrix (if `mass` is given) and bias (if `qd` and `bias` are given).
    fn assemble_reference<T: Real>(
        &self,
        work: &mut Work<T>,
        q: &[T],
        qd: Option<&[T]>,
        mut mass: Option<&mut DMatrix<T>>,
        mut bias: Option<&mut [T]>,
    ) {
        let nq = self.nq;
        let two = T::c(2.0);
        if let Some(m) = mass.as_deref_mut() {
            m.fill(T::zero());
        }
        if let Some(h) = bias.as_deref_mut() {
            for v in h.iter_mut() {
                *v = T::zero();
            }
        }
        let jac = &mut work.jac;
        for col in 0..nq {
            jac[(0, col)] = T::zero();
            jac[(1, col)] = T::zero();
        }
        // Velocity-product acceleration minus gravity of the current joint.
        let mut acc = [T::c(-self.gravity[0]), T::c(-self.gravity[1])];
        for (i, b) in self.bodies.iter().enumerate() {
            let phi = self.link_angle(q, i);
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
                let mut v = T::zero();
                for l in 0..n {
                    v += T::c(b.mb_spin[(k, l)]) * delta[l];
                }
                work.mbd[k] = v;
                d_mb_d += delta[k] * v;
            }
            let (r0, r1) = (2 * i, 2 * i + 1);
            if let Some(m) = mass.as_deref_mut() {
                let mass_i = T::c(b.mass);
                let g = [
                    -a_delta * e1[0] + T::c(b.first_moment) * e2[0],
                    -a_delta * e1[1] + T::c(b.first_moment) * e2[1],
                ];
                let iphi = T::c(b.inertia + b.joint_inertia) + d_mb_d;
                for r in 0..nq {
                    let (jx, jy, fr) = (jac[(r0, r)], jac[(r1, r)], T::c(self.jphi[(i, r)]));
                    let gj = g[0] * jx + g[1] * jy;
                    for col in r..nq {
                        let (kx, ky, fc) =
                            (jac[(r0, col)], jac[(r1, col)], T::c(self.jphi[(i, col)]));
                        m[(r, col)] += mass_i * (jx * kx + jy * ky)
                            + gj * fc
                            + fr * (g[0] * kx + g[1] * ky)
                            + iphi * fr * fc;
                    }
                }
                for k in 0..n {
                    let col = off + k;
                    for r in 0..nq {
                        let v = T::c(b.a[k]) * (e2[0] * jac[(r0, r)] + e2[1] * jac[(r1, r)])
                            + T::c(b.c[k]) * T::c(self.jphi[(i, r)]);
                        // Add v to (r, col) and (col, r), stored in the upper triangle.
                        if r < col {
                            m[(r, col)] += v;
                        } else if r > col {
                            m[(col, r)] += v;
                        } else {
                            m[(r, col)] += two * v;
                        }
                    }
                    for l in k..n {
                        m[(col, off + l)] += T::c(b.mb[(k, l)]);
                    }
                }
            }
            let mut phid = T::zero();
            if let (Some(qd), Some(h)) = (qd, bias.as_deref_mut()) {
                for col in 0..nq {
                    let g = self.jphi[(i, col)];
                    if g != 0.0 {
                        phid += T::c(g) * qd[col];
                    }
                }
                let deltad = &qd[off..off + n];
                let mut a_deltad = T::zero();
                let mut d_mb_dd = T::zero();
                for k in 0..n {
                    a_deltad += T::c(b.a[k]) * deltad[k];
                    d_mb_dd += work.mbd[k] * deltad[k];
                }
                let ph2 = phid * phid;
                let sm = T::c(b.first_moment);
                let force = [
                    T::c(b.mass) * acc[0]
                        - ph2 * (sm * e1[0] + a_delta * e2[0])
                        - two * phid * a_deltad * e1[0],
                    T::c(b.mass) * acc[1]
                        - ph2 * (sm * e1[1] + a_delta * e2[1])
                        - two * phid * a_deltad * e1[1],
                ];
                let e1a = e1[0] * acc[0] + e1[1] * acc[1];
                let e2a = e2[0] * acc[0] + e2[1] * acc[1];
                let torque = -a_delta * e1a + sm * e2a + two * phid * d_mb_dd;
                for r in 0..nq {
                    h[r] += jac[(r0, r)] * force[0]
                        + jac[(r1, r)] * force[1]
                        + T::c(self.jphi[(i, r)]) * torque;
                }
                for k in 0..n {
                    let mut kd = T::zero();
                    for l in 0..n {
                        kd += T::c(b.k[(k, l)]) * delta[l];
                    }
                    h[off + k] += T::c(b.a[k]) * e2a - ph2 * work.mbd[k]
                        + kd
                        + T::c(b.damping[k]) * deltad[k];
                }
                h[i] += T::c(b.friction) * qd[i];
                // Acceleration of the next joint.
                let mut wd_tip = T::zero();
                for k in 0..n {
                    wd_tip += T::c(b.tip[k]) * deltad[k];
                }
                let l = T::c(b.length);
                for d in 0..2 {
                    acc[d] =
                        acc[d] - ph2 * (l * e1[d] + w_tip * e2[d]) - two * phid * wd_tip * e1[d];
                }
            }
            // Jacobian of the next joint: J_p,i+1 = J_p,i + (-w e1 + L e2) J_phi,i + e2 tip^T J_d.
            let l = T::c(b.length);
            let lever = [-w_tip * e1[0] + l * e2[0], -w_tip * e1[1] + l * e2[1]];
            for col in 0..nq {
                let f = T::c(self.jphi[(i, col)]);
                let (x, y) = (jac[(r0, col)] + lever[0] * f, jac[(r1, col)] + lever[1] * f);
                jac[(r0 + 2, col)] = x;
                jac[(r1 + 2, col)] = y;
            }
            for k in 0..n {
                jac[(r0 + 2, off + k)] += e2[0] * T::c(b.tip[k]);
                jac[(r1 + 2, off + k)] += e2[1] * T::c(b.tip[k]);
            }
            // Tip payload.
            if b.tip_mass != 0.0 || b.tip_inertia != 0.0 {
                let mp = T::c(b.tip_mass);
                if let Some(m) = mass.as_deref_mut() {
                    for col in 0..nq {
                        work.row[col] = T::c(self.jphi[(i, col)]);
                    }
                    for k in 0..n {
                        work.row[off + k] += T::c(b.slope[k]);
                    }
                    let jp = T::c(b.tip_inertia);
                    for r in 0..nq {
                        for col in r..nq {
                            m[(r, col)] += mp
                                * (jac[(r0 + 2, r)] * jac[(r0 + 2, col)]
                                    + jac[(r1 + 2, r)] * jac[(r1 + 2, col)])
                                + jp * work.row[r] * work.row[col];
                        }
                    }
                }
                if let Some(h) = bias.as_deref_mut() {
                    if qd.is_some() {
                        for r in 0..nq {
                            h[r] += mp * (jac[(r0 + 2, r)] * acc[0] + jac[(r1 + 2, r)] * acc[1]);
                        }
                    }
                }
            }
        }
        if let Some(m) = mass {
            m.fill_lower_triangle_with_upper_triangle();
        }
    }
}
