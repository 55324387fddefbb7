//! The second-order (foreshortening) terms of the single flexible link (`second_order = true`).
//!
//! # What is added
//!
//! The model of [`super::flexible_link`] puts the point `x` of the link at
//! `r(x) = x e1 + w(x) e2` in the frame turning with the hub, and with centrifugal stiffening
//! keeps the one second-order term `thetadot^2 int rho x u_f` of the kinetic energy. An
//! inextensible beam also shortens along `e1` as it bends: to second order in the slope
//! (`w'^2 << 1`) the point of arc length `x` is at
//!
//! ```text
//! r(x) = (x + u(x)) e1 + w(x) e2,   u(x) = -1/2 int_0^x w'(s)^2 ds = -1/2 delta^T G(x) delta,
//! G(x) = int_0^x phi'(s) phi'(s)^T ds   ((n, n), 1/m; G(L) = slope_gram),
//! ```
//!
//! and the tip payload `m_p` at `r(L)`. This option keeps **the whole kinetic energy of these
//! positions**, `T = 1/2 int rho |rdot|^2 + 1/2 m_p |rdot(L)|^2 + 1/2 J_h thetadot^2
//! + 1/2 J_p (thetadot + wdot'(L))^2`. With `a = x + u`, `b = w`,
//! `rdot = (adot - b thetadot) e1 + (bdot + a thetadot) e2`, so
//!
//! ```text
//! |rdot|^2 = (x thetadot + wdot)^2 + w^2 thetadot^2          (the linear model)
//!          + 2 x u thetadot^2                                  (centrifugal stiffening)
//!          + udot^2 - 2 udot w thetadot + 2 u wdot thetadot + u^2 thetadot^2   (added here)
//! ```
//!
//! with `udot = -g . deltadot`, `g(x) = G(x) delta`. The added part is quadratic in the
//! velocities, `1/2 qdot^T dM(q) qdot`, per unit mass:
//!
//! ```text
//! dM_thth = u^2,   dM_th,k = b g_k + u phi_k,   dM_kl = g_k g_l.
//! ```
//!
//! Its Lagrange equations are those of a point with Jacobian `J_th = (-b, a)`,
//! `J_k = (-g_k, phi_k)` (rotating components) and velocity-product acceleration
//! `c = (-deltadot^T G deltadot - 2 bdot thetadot - a thetadot^2, 2 adot thetadot - b thetadot^2)`,
//! `h = J^T c`, minus the parts the linear model and the stiffening already hold:
//!
//! ```text
//! dh_th = b (deltadot^T G deltadot) + 2 u adot thetadot
//! dh_k  = g_k (deltadot^T G deltadot + 2 bdot thetadot + u thetadot^2) + 2 phi_k adot thetadot
//! ```
//!
//! and gravity acts on the shortened positions: `dV = -u (g . e1)` per unit mass, so
//! `dh_th -= u (g . e2)` and `dh_k += g_k (g . e1)` (a hanging link is stiffened by its weight,
//! a standing one softened).
//!
//! The strain energy keeps the curvature of the inextensible beam to the same order: with
//! `w' = sin psi` the curvature is `psi' = w'' / cos psi`, so
//! `1/2 int EI psi'^2 = 1/2 int EI w''^2 + 1/2 int EI w''^2 w'^2 + O(eps^6)`, and
//! `dh_k += int EI (w'' w'^2 phi_k'' + w''^2 w' phi_k')`. Without this hardening term the
//! kinetic terms alone soften the beam and make a fast slew's error larger, not smaller.
//!
//! # Order and validity
//!
//! With the deflection `delta ~ eps` and the rates `thetadot ~ eps` (a torque `tau` gives both
//! in proportion at small amplitude), the linear model is exact to `O(eps^2)` in the
//! Lagrangian; stiffening and the terms here are all `O(eps^4)`, so leaving them out makes the
//! motion wrong by a relative `O(eps^2)`: the gap that grows with the square of the amplitude.
//! Kept here: every `O(eps^4)` term of the kinetic and of the strain energy, and gravity's
//! work on the second-order shortening. Not kept: the fourth-order shortening
//! `-1/8 int w'^4` (`O(eps^6)` in `T`; under gravity it is `O(eps^4)` in `V`, so with gravity
//! the option is complete to `O(eps^2)` relative only in the horizontal plane; the
//! `exact_kinematics` option keeps all orders, [`super::flexible_link_exact_kinematics`]),
//! and the payload's rotary inertia turning with
//! `asin w'(L)` instead of `w'(L)` (`J_p` enters as in the linear model). The option is for
//! tip slopes up to about 0.5 rad (tip deflections up to about 40 % of the length); beyond
//! that the dropped `O(eps^6)` terms reach a few per cent of the kept ones.
//!
//! # Numerics
//!
//! The integrals over the beam are evaluated at every call by composite Gauss-Legendre
//! quadrature (`n + 4` panels of 8 points) on values stored once: the mass of each node, the
//! shapes `phi(x_q)` (Hermite interpolation of the modal node tables, as
//! [`ModalData::mode_at`]) and `G(x_q)`, integrated exactly over that interpolation. The tip
//! payload is one more node with `phi(L) = tip_deflection`, `G(L) = slope_gram`. The
//! curvatures `phi''(x_q)` are those of the interpolation too (exact derivatives of its
//! quadratic slopes) and `EI` is read from `modal_stiffness` over their quadrature. The cost
//! per evaluation is about `3 n^2` multiply-adds per node. The beam must be uniform (density
//! `mass / length`, one `EI`), as every beam built from `length`, `linear_density`,
//! `flexural_rigidity` is.

// Index loops over small matrices mirror the formulas above; iterator chains would hide them.
#![allow(clippy::needless_range_loop)]

use crate::beam::quadrature::{gauss_legendre, Quadrature};
use crate::beam::{ModalData, MAX_MODES};
use crate::error::ParamError;
use crate::model::flexible_link_exact_kinematics::{curvature_energy, ExactKinematics, POINTS};
use crate::scalar::Real;
use nalgebra::DMatrix;

/// The foreshortening terms' precomputed data (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct SecondOrder {
    n: usize,
    /// `(k,)` mass of each node (kg): quadrature weight times density, the payload last.
    mass: Vec<f64>,
    /// `(k, n)` row-major `phi_i(x_q)`.
    phi: Vec<f64>,
    /// `(k, n, n)` row-major `G_ij(x_q)` (1/m).
    gram: Vec<f64>,
    /// `(n, n)` row-major `G(L)` for the tip's shortening.
    tip_gram: Vec<f64>,
    /// `(k - 1,)` quadrature weight times `EI` of each beam node (N m^3).
    bending: Vec<f64>,
    /// `(k - 1, n)` row-major `phi_i'(x_q)` (1/m).
    slope: Vec<f64>,
    /// `(k - 1, n)` row-major `phi_i''(x_q)` (1/m^2).
    curvature: Vec<f64>,
    /// `(k,)` the position `x` of each node along the undeformed link (m), the payload last.
    along: Vec<f64>,
    /// The exact inextensible kinematics' remainders, when asked for
    /// ([`super::flexible_link_exact_kinematics`]).
    exact: Option<ExactKinematics>,
}

/// `int_a^b phi_i' phi_j'` over one interval where the Hermite slopes are quadratic: the
/// three-point Gauss rule is exact for the degree-4 product.
fn slope_gram_on(modal: &ModalData, a: f64, b: f64, out: &mut [f64]) {
    let n = modal.n_modes();
    let (z, w) = gauss_legendre(3);
    let (mid, half) = (0.5 * (a + b), 0.5 * (b - a));
    let mut s = vec![0.0; n];
    for (zi, wi) in z.iter().zip(&w) {
        let x = mid + half * zi;
        for (i, si) in s.iter_mut().enumerate() {
            *si = modal.mode_at(i, x).1;
        }
        for i in 0..n {
            for j in 0..n {
                out[i * n + j] += half * wi * s[i] * s[j];
            }
        }
    }
}

impl SecondOrder {
    /// Precomputes the node data of a link with this modal data and tip mass `tip_mass` (kg).
    /// Errors (field `second_order`): more than [`MAX_MODES`] modes, or a density that is not
    /// uniform (`first_moment != mass L / 2` or `inertia != mass L^2 / 3`, relative `1e-6`).
    pub fn new(modal: &ModalData, tip_mass: f64) -> Result<Self, ParamError> {
        let n = modal.n_modes();
        if n > MAX_MODES {
            return Err(ParamError::new(
                "second_order",
                format!("true with {n} modes"),
                format!("at most {MAX_MODES} modes"),
            ));
        }
        let (l, m) = (modal.length(), modal.mass());
        let uniform = (modal.first_moment() - m * l / 2.0).abs() <= 1e-6 * m * l
            && (modal.inertia() - m * l * l / 3.0).abs() <= 1e-6 * m * l * l;
        if !uniform {
            return Err(ParamError::new(
                "second_order",
                "true with a non-uniform density",
                "a uniform beam (the terms integrate mass / length along the link)",
            ));
        }
        let rho = m / l;
        let nodes = &modal.parts().nodes;
        // G at every table node, exactly for the interpolated shapes.
        let mut g_nodes = vec![vec![0.0; n * n]; nodes.len()];
        for j in 1..nodes.len() {
            let mut acc = g_nodes[j - 1].clone();
            slope_gram_on(modal, nodes[j - 1], nodes[j], &mut acc);
            g_nodes[j] = acc;
        }
        let quad = Quadrature::composite(0.0, l, n + 4, POINTS);
        let k = quad.nodes.len() + 1;
        let (mut mass, mut phi, mut gram) = (
            Vec::with_capacity(k),
            Vec::with_capacity(k * n),
            Vec::with_capacity(k * n * n),
        );
        let (mut slope, mut curvature) = (Vec::with_capacity(k * n), Vec::with_capacity(k * n));
        // The interpolated slopes are quadratic on each table interval, so a central
        // difference inside it is their exact derivative.
        let e = 1e-7 * l;
        for (&x, &w) in quad.nodes.iter().zip(&quad.weights) {
            mass.push(rho * w);
            phi.extend((0..n).map(|i| modal.mode_at(i, x).0));
            slope.extend((0..n).map(|i| modal.mode_at(i, x).1));
            curvature.extend(
                (0..n).map(|i| (modal.mode_at(i, x + e).1 - modal.mode_at(i, x - e).1) / (2.0 * e)),
            );
            let j = nodes.partition_point(|&v| v <= x).clamp(1, nodes.len()) - 1;
            let mut g = g_nodes[j].clone();
            slope_gram_on(modal, nodes[j], x, &mut g);
            gram.extend(g);
        }
        // Uniform EI from the modal stiffness and the curvatures' own quadrature.
        let k_trace: f64 = (0..n).map(|i| modal.modal_stiffness()[(i, i)]).sum();
        let c_trace: f64 = curvature
            .chunks_exact(n.max(1))
            .zip(&quad.weights)
            .map(|(c, w)| w * c.iter().map(|v| v * v).sum::<f64>())
            .sum();
        let ei = if c_trace > 0.0 {
            k_trace / c_trace
        } else {
            0.0
        };
        let bending = quad.weights.iter().map(|w| w * ei).collect();
        let sg = modal.slope_gram();
        let tip_gram: Vec<f64> = (0..n * n).map(|ij| sg[(ij / n, ij % n)]).collect();
        mass.push(tip_mass);
        phi.extend_from_slice(modal.tip_deflection());
        gram.extend_from_slice(&tip_gram);
        Ok(Self {
            n,
            mass,
            phi,
            gram,
            tip_gram,
            bending,
            slope,
            curvature,
            along: quad.nodes.iter().copied().chain([l]).collect(),
            exact: None,
        })
    }

    /// With the exact kinematics: the first beam node (position `x` along the link, m) where
    /// the slope `|w'(x)|` at modal coordinates `delta (n,)` reaches 1 (the kinematics has no
    /// real value there), and that slope; `None` below it or without the exact kinematics.
    /// The tip is the last node, `x = L`, with slope `tip_slope . delta`.
    pub fn exact_slope_violation(&self, delta: &[f64], tip_slope: &[f64]) -> Option<(f64, f64)> {
        self.exact.as_ref()?;
        let n = self.n;
        let dot = |row: &[f64]| row.iter().zip(delta).map(|(a, b)| a * b).sum::<f64>();
        let beam = self.slope.chunks_exact(n.max(1)).map(dot);
        let slopes = beam.chain([dot(tip_slope)]);
        self.along
            .iter()
            .zip(slopes)
            .find(|(_, s)| s.abs() >= 1.0 || s.is_nan())
            .map(|(&x, s)| (x, s))
    }

    /// The same terms with the exact inextensible kinematics instead of their second-order
    /// truncation (`exact_kinematics`; [`super::flexible_link_exact_kinematics`]): the
    /// shortening `int (sqrt(1 - w'^2) - 1)` and the curvature `w'' / sqrt(1 - w'^2)`, on the
    /// same nodes. `length` is the link's (m).
    pub fn with_exact_kinematics(mut self, length: f64) -> Self {
        let panels = self.n + 4;
        self.exact = Some(ExactKinematics::new(panels, length / panels as f64));
        self
    }

    /// Whether the exact kinematics are on.
    pub fn is_exact(&self) -> bool {
        self.exact.is_some()
    }

    /// The shortening of the tip along the undeformed link, `u(L) = -1/2 delta^T G(L) delta`
    /// (m), `delta` `(n,)`.
    pub fn tip_shortening<T: Real>(&self, delta: &[T]) -> T {
        let n = self.n;
        let mut s = T::zero();
        for i in 0..n {
            for j in 0..n {
                s += delta[i] * T::c(self.tip_gram[i * n + j]) * delta[j];
            }
        }
        let u = T::c(-0.5) * s;
        match &self.exact {
            Some(ex) => u + ex.tip_remainder(&self.slope, delta),
            None => u,
        }
    }

    /// Visits every node with `(mass, phi, G)`.
    fn nodes(&self) -> impl Iterator<Item = (f64, &[f64], &[f64])> {
        let n = self.n;
        self.mass
            .iter()
            .zip(self.phi.chunks_exact(n.max(1)))
            .zip(self.gram.chunks_exact((n * n).max(1)))
            .map(|((&m, p), g)| (m, p, g))
    }

    /// Adds `dM(q)` to the `(n + 1, n + 1)` mass matrix `out`; `q` is `(n + 1,)`.
    pub fn add_mass<T: Real>(&self, q: &[T], out: &mut DMatrix<T>) {
        let n = self.n;
        if n == 0 {
            return;
        }
        let delta = &q[1..];
        let (mut g, mut dg) = ([T::zero(); MAX_MODES], [T::zero(); MAX_MODES]);
        let still = [T::zero(); MAX_MODES];
        let mut sweep = self.exact.as_ref().map(|ex| ex.start::<T>(n));
        for (node, (m, phi, gram)) in self.nodes().enumerate() {
            let (b, mut u) = self.node_position(delta, phi, gram, &mut g);
            let m = T::c(m);
            if let (Some(ex), Some(sw)) = (&self.exact, &mut sweep) {
                let (du, _) = ex.remainders(sw, node, &self.slope, delta, &still, &mut dg);
                u += du;
                for k in 0..n {
                    g[k] -= dg[k];
                }
                // The stiffening's `2 x u thetadot^2` holds `u_2` only.
                out[(0, 0)] += T::c(2.0 * self.along[node]) * m * du;
            }
            out[(0, 0)] += m * u * u;
            for k in 0..n {
                let c = m * (b * g[k] + u * T::c(phi[k]));
                out[(0, k + 1)] += c;
                out[(k + 1, 0)] += c;
                for l in 0..n {
                    out[(k + 1, l + 1)] += m * g[k] * g[l];
                }
            }
        }
    }

    /// Adds `dh(q, qdot)` (inertial and gravity terms) to the `(n + 1,)` bias `out`;
    /// `gravity` is `(g_x, g_y)` (m/s^2).
    pub fn add_bias<T: Real>(&self, q: &[T], qd: &[T], gravity: [f64; 2], out: &mut [T]) {
        let n = self.n;
        if n == 0 {
            return;
        }
        let (th, delta) = (q[0], &q[1..]);
        let (thd, deltad) = (qd[0], &qd[1..]);
        let (s, c) = (th.sin(), th.cos());
        let (gx, gy) = (T::c(gravity[0]), T::c(gravity[1]));
        let (g_e1, g_e2) = (gx * s - gy * c, gx * c + gy * s);
        let two = T::c(2.0);
        let (mut g, mut dg) = ([T::zero(); MAX_MODES], [T::zero(); MAX_MODES]);
        let mut sweep = self.exact.as_ref().map(|ex| ex.start::<T>(n));
        for (node, (m, phi, gram)) in self.nodes().enumerate() {
            let (b, mut u) = self.node_position(delta, phi, gram, &mut g);
            let mut sgs_remainder = T::zero();
            if let (Some(ex), Some(sw)) = (&self.exact, &mut sweep) {
                let (du, dh) = ex.remainders(sw, node, &self.slope, delta, deltad, &mut dg);
                u += du;
                sgs_remainder = -dh;
                // The stiffening's `2 x u thetadot^2` holds `u_2` only: Lagrange's terms of
                // `m x du thetadot^2`.
                let mx = T::c(m * self.along[node]);
                let mut dgd = T::zero();
                for k in 0..n {
                    g[k] -= dg[k];
                    dgd += dg[k] * deltad[k];
                    out[k + 1] -= mx * thd * thd * dg[k];
                }
                out[0] += two * mx * thd * dgd;
            }
            let (mut bd, mut ad, mut sgs) = (T::zero(), T::zero(), T::zero());
            for i in 0..n {
                bd += T::c(phi[i]) * deltad[i];
                ad -= g[i] * deltad[i];
                let mut gd = T::zero();
                for j in 0..n {
                    gd += T::c(gram[i * n + j]) * deltad[j];
                }
                sgs += deltad[i] * gd;
            }
            if self.exact.is_some() {
                sgs += sgs_remainder;
            }
            let m = T::c(m);
            out[0] += m * (b * sgs + two * u * ad * thd - u * g_e2);
            let axial = sgs + two * bd * thd + u * thd * thd + g_e1;
            for k in 0..n {
                out[k + 1] += m * (g[k] * axial + two * T::c(phi[k]) * ad * thd);
            }
        }
        // Nonlinear curvature: d/d delta_k of 1/2 int EI w''^2 w'^2.
        for (ei, (s, c)) in self.bending.iter().zip(
            self.slope
                .chunks_exact(n)
                .zip(self.curvature.chunks_exact(n)),
        ) {
            let (ws, wc) = slope_and_curvature(delta, s, c);
            let ei = T::c(*ei);
            if self.exact.is_some() {
                let (_, d_ws, d_wc) = curvature_energy(ei, ws, wc);
                for k in 0..n {
                    out[k + 1] += d_wc * T::c(c[k]) + d_ws * T::c(s[k]);
                }
                continue;
            }
            for k in 0..n {
                out[k + 1] += ei * (wc * ws * ws * T::c(c[k]) + wc * wc * ws * T::c(s[k]));
            }
        }
    }

    /// The added `(kinetic, potential)` energy (J) at `(q, qdot)` under `gravity` (m/s^2).
    pub fn energy<T: Real>(&self, q: &[T], qd: &[T], gravity: [f64; 2]) -> (T, T) {
        let n = self.n;
        if n == 0 {
            return (T::zero(), T::zero());
        }
        let (th, delta) = (q[0], &q[1..]);
        let (thd, deltad) = (qd[0], &qd[1..]);
        let g_e1 = T::c(gravity[0]) * th.sin() - T::c(gravity[1]) * th.cos();
        let (mut kinetic, mut potential) = (T::zero(), T::zero());
        let (mut g, mut dg) = ([T::zero(); MAX_MODES], [T::zero(); MAX_MODES]);
        let still = [T::zero(); MAX_MODES];
        let mut sweep = self.exact.as_ref().map(|ex| ex.start::<T>(n));
        for (node, (m, phi, gram)) in self.nodes().enumerate() {
            let (b, mut u) = self.node_position(delta, phi, gram, &mut g);
            if let (Some(ex), Some(sw)) = (&self.exact, &mut sweep) {
                let (du, _) = ex.remainders(sw, node, &self.slope, delta, &still, &mut dg);
                u += du;
                for k in 0..n {
                    g[k] -= dg[k];
                }
                // The stiffening's `x u thetadot^2` holds `u_2` only.
                kinetic += T::c(m * self.along[node]) * du * thd * thd;
            }
            let (mut bd, mut ad) = (T::zero(), T::zero());
            for i in 0..n {
                bd += T::c(phi[i]) * deltad[i];
                ad -= g[i] * deltad[i];
            }
            let ut = u * thd;
            let m = T::c(m);
            kinetic += T::c(0.5) * m * (ut * ut + T::c(2.0) * thd * (u * bd - b * ad) + ad * ad);
            potential -= m * u * g_e1;
        }
        for (ei, (s, c)) in self.bending.iter().zip(
            self.slope
                .chunks_exact(n)
                .zip(self.curvature.chunks_exact(n)),
        ) {
            let (ws, wc) = slope_and_curvature(delta, s, c);
            potential += match self.exact {
                Some(_) => curvature_energy(T::c(*ei), ws, wc).0,
                None => T::c(0.5 * ei) * wc * wc * ws * ws,
            };
        }
        (kinetic, potential)
    }

    /// At one node: `g = G delta` into `g[..n]`, returns `(w, u)`.
    fn node_position<T: Real>(
        &self,
        delta: &[T],
        phi: &[f64],
        gram: &[f64],
        g: &mut [T; MAX_MODES],
    ) -> (T, T) {
        let n = self.n;
        let (mut b, mut dgd) = (T::zero(), T::zero());
        for i in 0..n {
            b += T::c(phi[i]) * delta[i];
            let mut gi = T::zero();
            for j in 0..n {
                gi += T::c(gram[i * n + j]) * delta[j];
            }
            g[i] = gi;
            dgd += delta[i] * gi;
        }
        (b, T::c(-0.5) * dgd)
    }
}

/// `(w', w'')` at one node from the mode slopes `s` and curvatures `c` there.
fn slope_and_curvature<T: Real>(delta: &[T], s: &[f64], c: &[f64]) -> (T, T) {
    let (mut ws, mut wc) = (T::zero(), T::zero());
    for i in 0..delta.len() {
        ws += T::c(s[i]) * delta[i];
        wc += T::c(c[i]) * delta[i];
    }
    (ws, wc)
}

/// The shortening `u(x) = -1/2 int_0^x w'(s)^2 ds` (m) of the link's centreline along the
/// undeformed coordinate, at each of the increasing points `xs` (m, in `[0, L]`), for modal
/// coordinates `delta` `(n,)`: the axial displacement the second-order model gives every point
/// (`u(L)` is [`SecondOrder::tip_shortening`]). Exact for the interpolated mode shapes: the
/// integral is split at the shape table's nodes, where `w'^2` is a quartic per interval, and
/// each piece takes the three-point Gauss rule. For drawing (`FlexibleLink::deformed_shape`).
pub fn shortening_along(modal: &ModalData, delta: &[f64], xs: &[f64]) -> Vec<f64> {
    let nodes = &modal.parts().nodes;
    let (z, w) = gauss_legendre(3);
    let slope_squared_on = |a: f64, b: f64| -> f64 {
        let (mid, half) = (0.5 * (a + b), 0.5 * (b - a));
        z.iter()
            .zip(&w)
            .map(|(zi, wi)| {
                let x = mid + half * zi;
                let slope: f64 = (0..delta.len())
                    .map(|i| modal.mode_at(i, x).1 * delta[i])
                    .sum();
                half * wi * slope * slope
            })
            .sum()
    };
    let (mut integral, mut from) = (0.0, 0.0);
    xs.iter()
        .map(|&to| {
            let mut a = from;
            for &node in nodes.iter().filter(|&&v| v > from && v < to) {
                integral += slope_squared_on(a, node);
                a = node;
            }
            if to > a {
                integral += slope_squared_on(a, to);
            }
            from = to.max(from);
            -0.5 * integral
        })
        .collect()
}
