//! The single flexible link's hot path: forward dynamics with the constant modal block solved
//! once, when the model is built.
//!
//! The mass matrix of [`FlexibleLink`](super::flexible_link::FlexibleLink) is
//! `M = [[m11(delta), m^T], [m, M22]]` with `m11 = J_T + delta^T Phi delta` the only entry that
//! depends on the state. With `M22` constant, `M qdd = r` (`r = [r0, r1]`, `r1` over the modes)
//! is solved by the Schur complement on the hub row, with `W = M22^-1 m` and
//! `J_s = J_T - m^T M22^-1 m` precomputed:
//!
//! ```text
//! sigma   = J_s + delta^T Phi delta            (> 0 exactly when M is positive definite)
//! thetadd = (r0 - W^T r1) / sigma
//! deltadd = M22^-1 r1 - W thetadd
//! ```
//!
//! So a right-hand side costs three `n x n` matrix-vector products (`Phi delta`, `K delta`,
//! `M22^-1 r1`) and one `sin_cos`, with no factorization and no allocation. The constants are
//! flat row-major arrays; for `n <= 8` modes the kernel is instantiated with `n` a constant, so
//! the loops unroll and the bounds checks fold away.
//!
//! The arithmetic here is written out in a fixed order that the SIMD lanes
//! (`rollout::lanes_flexible`) repeat operation for operation: a rollout gives the same bits on
//! either path. It is not the order of the dense Cholesky path
//! ([`FlexibleLink::forward_dynamics_dense`](super::flexible_link::FlexibleLink::forward_dynamics_dense)),
//! which it matches to rounding (`tests/flexcore/flexible_link_fast.rs`).

// Index loops over small matrices mirror the formulas above.
#![allow(clippy::needless_range_loop)]

use crate::error::ModelError;
use crate::linalg::{cholesky_in_place, cholesky_solve};
use crate::scalar::Real;
use nalgebra::DMatrix;

/// The largest mode count with its own unrolled instance of the kernel.
pub const UNROLLED_MODES: usize = 8;

/// The constants of the fast forward dynamics of a single flexible link (`n` modes).
///
/// Matrices are `(n, n)` row-major, vectors `(n,)`. Units as in
/// [`FlexibleLink`](super::flexible_link::FlexibleLink): `Phi`, `M22^-1` in kg and 1/kg,
/// `K` in N/m (per modal coordinate), `W` in m, `J_s` in kg m^2.
#[derive(Debug, Clone, PartialEq)]
pub struct FastLink {
    /// Number of modes `n`.
    pub n: usize,
    /// `Phi` (with the stiffening correction when enabled).
    pub phi: Vec<f64>,
    /// Modal stiffness `K`.
    pub stiffness: Vec<f64>,
    /// `M22^-1`.
    pub m22_inv: Vec<f64>,
    /// `W = M22^-1 m`.
    pub schur_coupling: Vec<f64>,
    /// Modal damping coefficients (diagonal `D`).
    pub damping: Vec<f64>,
    /// Gravity integrals `a = int rho phi + m_p phi(L)` (kg).
    pub grav_modal: Vec<f64>,
    /// `J_s = J_T - m^T M22^-1 m` (kg m^2): the hub inertia with the modes free.
    pub schur_inertia: f64,
    /// `S + m_p L` (kg m).
    pub grav_first: f64,
    /// Hub viscous friction `b` (N m s/rad).
    pub hub_friction: f64,
    /// Downward gravity `g = -g_y` (m/s^2).
    pub g_down: f64,
    /// Horizontal gravity `g_x` (m/s^2).
    pub g_x: f64,
}

/// The parts of the flexible link's equations of motion that [`FastLink::new`] reads.
pub struct LinkTerms<'a> {
    pub j_total: f64,
    pub phi: &'a DMatrix<f64>,
    pub coupling: &'a [f64],
    pub m22: &'a DMatrix<f64>,
    pub stiffness: &'a DMatrix<f64>,
    pub damping: &'a [f64],
    pub grav_first: f64,
    pub grav_modal: &'a [f64],
    pub hub_friction: f64,
    pub gravity: [f64; 2],
}

fn row_major(m: &DMatrix<f64>) -> Vec<f64> {
    let n = m.nrows();
    (0..n * n).map(|k| m[(k / n, k % n)]).collect()
}

impl FastLink {
    /// Precomputes the solve. `None` when `M22` is not positive definite (or not finite):
    /// such a model has no positive definite `M` either, which the dense path reports.
    pub fn new(t: &LinkTerms<'_>) -> Option<Self> {
        let n = t.m22.nrows();
        let mut factor = t.m22.clone();
        if !t.m22.iter().all(|v| v.is_finite()) || cholesky_in_place(&mut factor).is_err() {
            return None;
        }
        let mut m22_inv = vec![0.0; n * n];
        let mut column = vec![0.0; n];
        for j in 0..n {
            column.fill(0.0);
            column[j] = 1.0;
            cholesky_solve(&factor, &mut column);
            for i in 0..n {
                m22_inv[i * n + j] = column[i];
            }
        }
        // Symmetric by construction in exact arithmetic; make it so in floating point, so that
        // `W^T r1` and `M22^-1 r1` use one and the same matrix.
        for i in 0..n {
            for j in 0..i {
                let v = 0.5 * (m22_inv[i * n + j] + m22_inv[j * n + i]);
                m22_inv[i * n + j] = v;
                m22_inv[j * n + i] = v;
            }
        }
        let schur_coupling: Vec<f64> = (0..n)
            .map(|i| (0..n).map(|j| m22_inv[i * n + j] * t.coupling[j]).sum())
            .collect();
        let mw: f64 = (0..n).map(|i| t.coupling[i] * schur_coupling[i]).sum();
        Some(Self {
            n,
            phi: row_major(t.phi),
            stiffness: row_major(t.stiffness),
            m22_inv,
            schur_coupling,
            damping: t.damping.to_vec(),
            grav_modal: t.grav_modal.to_vec(),
            schur_inertia: t.j_total - mw,
            grav_first: t.grav_first,
            hub_friction: t.hub_friction,
            g_down: -t.gravity[1],
            g_x: t.gravity[0],
        })
    }

    /// `qdd = M^-1 (B u - h)` for `q`, `qd`, `qdd` of length `n + 1`; `work` holds at least `n`
    /// values (overwritten). Errors as
    /// [`solve_spd_in_place`](crate::model::spd::solve_spd_in_place): a non-finite `m11` or
    /// right-hand side, or a non-finite solution, is `NonFinite`; `sigma <= 0`
    /// `MassMatrixNotPositiveDefinite`.
    #[inline]
    pub fn forward_dynamics<T: Real>(
        &self,
        work: &mut [T],
        q: &[T],
        qd: &[T],
        u: T,
        qdd: &mut [T],
    ) -> Result<(), ModelError> {
        match self.n {
            1 => self.kernel(1, work, q, qd, u, qdd),
            2 => self.kernel(2, work, q, qd, u, qdd),
            3 => self.kernel(3, work, q, qd, u, qdd),
            4 => self.kernel(4, work, q, qd, u, qdd),
            5 => self.kernel(5, work, q, qd, u, qdd),
            6 => self.kernel(6, work, q, qd, u, qdd),
            7 => self.kernel(7, work, q, qd, u, qdd),
            UNROLLED_MODES => self.kernel(UNROLLED_MODES, work, q, qd, u, qdd),
            n => self.kernel(n, work, q, qd, u, qdd),
        }
    }

    /// The kernel; inlined into each arm of [`forward_dynamics`](Self::forward_dynamics) so
    /// that `n` is a constant there.
    #[inline(always)]
    fn kernel<T: Real>(
        &self,
        n: usize,
        work: &mut [T],
        q: &[T],
        qd: &[T],
        u: T,
        qdd: &mut [T],
    ) -> Result<(), ModelError> {
        let phi = &self.phi[..n * n];
        let stiffness = &self.stiffness[..n * n];
        let m22_inv = &self.m22_inv[..n * n];
        let w = &self.schur_coupling[..n];
        let damping = &self.damping[..n];
        let a = &self.grav_modal[..n];
        let r1 = &mut work[..n];
        let (th, delta) = (q[0], &q[1..n + 1]);
        let (thd, deltad) = (qd[0], &qd[1..n + 1]);
        let qdd = &mut qdd[..n + 1];
        let (g, gx) = (T::c(self.g_down), T::c(self.g_x));
        let (s, c) = th.sin_cos_fast();
        let thd2 = thd * thd;
        let (gs, gxc) = (g * s, gx * c);
        let mut quad = T::zero();
        let mut coriolis = T::zero();
        let mut a_delta = T::zero();
        for i in 0..n {
            let mut phi_delta = T::zero();
            let mut k_delta = T::zero();
            for j in 0..n {
                phi_delta += T::c(phi[i * n + j]) * delta[j];
                k_delta += T::c(stiffness[i * n + j]) * delta[j];
            }
            quad += delta[i] * phi_delta;
            coriolis += phi_delta * deltad[i];
            a_delta += T::c(a[i]) * delta[i];
            // r1 = -h_delta, h_delta = K delta + D deltad - thetadot^2 Phi delta + g a s - g_x a c.
            r1[i] = T::c(a[i]) * (gxc - gs) + thd2 * phi_delta
                - (k_delta + T::c(damping[i]) * deltad[i]);
        }
        let sf = T::c(self.grav_first);
        let h0 = T::c(2.0) * thd * coriolis
            + g * (sf * s + a_delta * c)
            + T::c(self.hub_friction) * thd
            + gx * (a_delta * s - sf * c);
        let r0 = u - h0;
        let sigma = T::c(self.schur_inertia) + quad;
        let mut finite = sigma.is_finite() && r0.is_finite();
        for i in 0..n {
            finite &= r1[i].is_finite();
        }
        if !finite {
            return Err(ModelError::NonFinite);
        }
        // `sigma` is finite here, so this is `!(sigma > 0)`.
        if sigma <= T::zero() {
            return Err(ModelError::MassMatrixNotPositiveDefinite);
        }
        let mut wr = T::zero();
        for i in 0..n {
            wr += T::c(w[i]) * r1[i];
        }
        let thdd = (r0 - wr) / sigma;
        qdd[0] = thdd;
        let mut ok = thdd.is_finite();
        for i in 0..n {
            let mut v = T::zero();
            for j in 0..n {
                v += T::c(m22_inv[i * n + j]) * r1[j];
            }
            let dd = v - T::c(w[i]) * thdd;
            ok &= dd.is_finite();
            qdd[i + 1] = dd;
        }
        if ok {
            Ok(())
        } else {
            Err(ModelError::NonFinite)
        }
    }
}
