//! The exact inextensible kinematics of the single flexible link (`exact_kinematics = true`,
//! with `second_order = true`): the remainders the second-order terms truncate.
//!
//! # What is added
//!
//! [`super::flexible_link_second_order`] shortens the beam by the second-order
//! `u_2(x) = -1/2 int_0^x w'^2` and bends it with the curvature `w''^2 (1 + w'^2)`. For an
//! inextensible beam whose transverse displacement `w` is a function of the arc length `x`,
//! the exact values are
//!
//! ```text
//! u(x) = int_0^x (sqrt(1 - w'^2) - 1) ds = u_2(x) + int_0^x f(w'(s)) ds,
//! f(s) = sqrt(1 - s^2) - 1 + s^2 / 2 = -s^4 / (2 (1 + c)^2),   c = sqrt(1 - s^2),
//! kappa^2 = w''^2 / (1 - w'^2) = w''^2 (1 + w'^2) + w''^2 w'^4 / (1 - w'^2),
//! ```
//!
//! so this option adds to the shortening the remainder `du(x) = int_0^x f(w')` (`O(eps^4)`), and
//! to the strain energy `1/2 int EI w''^2 w'^4 / (1 - w'^2)` (`O(eps^6)`). The node positions
//! of the second-order model keep their form, `r = (x + u) e1 + w e2`, so its mass matrix and
//! bias hold with, per node,
//!
//! ```text
//! u   = u_2 + du,                     du  = sum_j C_qj f(s_j),
//! g_k = -du/d delta_k = (G delta)_k - sum_j C_qj f'(s_j) phi_k'(x_j),
//! deltadot^T H deltadot = deltadot^T G deltadot - sum_j C_qj f''(s_j) (phi'(x_j) . deltadot)^2,
//! ```
//!
//! `s_j = w'(x_j)` at the beam's quadrature nodes `x_j`, `H = -d^2 u / d delta^2`,
//! `f'(s) = -s^3 / (c (1 + c))`, `f''(s) = 1 - 1 / c^3` (each written so that it keeps its
//! digits at small slope). The weights `C_qj` integrate from the hub to node `q`: whole
//! panels by their Gauss weights, the part of `q`'s own panel by the integrals of the
//! panel's Lagrange polynomials from its start to `q` (`C_qj` for the payload: every weight).
//! The discrete model is a Lagrangian system in its own right (the positions of finitely many
//! mass nodes as functions of `delta`), so its energy is conserved exactly by the flow.
//!
//! # Validity
//!
//! Exact for every slope below 90 degrees (`|w'| < 1`), up to the assumed-modes truncation:
//! `w` stays a combination of the clamped shapes of the straight beam and the payload's
//! rotary inertia turns with `w'(L)` (exact: `asin w'(L)`). At `|w'| >= 1` at a node, the
//! kinematics has no real value and the step fails with `model_error` (a non-finite mass
//! matrix).

// Index loops over small matrices mirror the formulas above; iterator chains would hide them.
#![allow(clippy::needless_range_loop)]

use crate::beam::quadrature::gauss_legendre;
use crate::beam::MAX_MODES;
use crate::scalar::Real;

/// Points per panel of the second-order model's quadrature (its `Quadrature::composite`).
pub const POINTS: usize = 8;

/// The cumulative-integration weights of the exact shortening (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct ExactKinematics {
    panels: usize,
    /// `(POINTS, POINTS)` row-major: `int` from the panel's start to its node `i` of the
    /// Lagrange polynomial of node `j`, for a panel of this width (m).
    within: [f64; POINTS * POINTS],
    /// `(POINTS,)` the Gauss weights of one whole panel (m).
    whole: [f64; POINTS],
}

/// `(f(s), f'(s), f''(s))` of the remainder `f(s) = sqrt(1 - s^2) - 1 + s^2 / 2`.
#[inline]
fn remainder<T: Real>(s: T) -> (T, T, T) {
    let one = T::one();
    let s2 = s * s;
    let c = (one - s2).sqrt();
    let cp = one + c;
    let f = -(s2 * s2) / (T::c(2.0) * cp * cp);
    let df = -(s2 * s) / (c * cp);
    let ddf = -(s2 * (c * c + c + one)) / (cp * c * c * c);
    (f, df, ddf)
}

/// Per-evaluation sums of the remainder: the integral up to the current panel's start and
/// the current panel's node values.
pub struct Sweep<T> {
    n: usize,
    /// `du`, `int f'(s) phi'`, `int f''(s) (phi' . deltadot)^2` over the panels done (m, m, m/s^2).
    prefix_u: T,
    prefix_g: [T; MAX_MODES],
    prefix_h: T,
    /// This panel's `f(s_j)`, `f'(s_j) phi'(x_j)` (`(POINTS, n)`), `f''(s_j) (phi'(x_j) . deltadot)^2`.
    f: [T; POINTS],
    fg: [T; POINTS * MAX_MODES],
    fh: [T; POINTS],
}

impl ExactKinematics {
    /// The weights for `panels` equal panels of width `width` (m) of `POINTS` Gauss points.
    pub fn new(panels: usize, width: f64) -> Self {
        let (z, w) = gauss_legendre(POINTS);
        let half = 0.5 * width;
        let lagrange = |j: usize, x: f64| -> f64 {
            (0..POINTS)
                .filter(|&m| m != j)
                .map(|m| (x - z[m]) / (z[j] - z[m]))
                .product()
        };
        let mut within = [0.0; POINTS * POINTS];
        for i in 0..POINTS {
            // int_{-1}^{z_i} l_j by the same Gauss rule on [-1, z_i]: exact for degree 7.
            let (a, b) = (-1.0, z[i]);
            let (mid, h) = (0.5 * (a + b), 0.5 * (b - a));
            for j in 0..POINTS {
                let s: f64 = z
                    .iter()
                    .zip(&w)
                    .map(|(zm, wm)| wm * lagrange(j, mid + h * zm))
                    .sum();
                within[i * POINTS + j] = half * h * s;
            }
        }
        let mut whole = [0.0; POINTS];
        for j in 0..POINTS {
            whole[j] = half * w[j];
        }
        Self {
            panels,
            within,
            whole,
        }
    }

    /// An empty sweep for `n` modes, before the first node.
    pub fn start<T: Real>(&self, n: usize) -> Sweep<T> {
        Sweep {
            n,
            prefix_u: T::zero(),
            prefix_g: [T::zero(); MAX_MODES],
            prefix_h: T::zero(),
            f: [T::zero(); POINTS],
            fg: [T::zero(); POINTS * MAX_MODES],
            fh: [T::zero(); POINTS],
        }
    }

    /// Node `q`'s remainders: returns `(du, dh)` and fills `dg[..n]`, so that the exact
    /// `u = u_2 + du`, `g = G delta - dg` (`dg = d du / d delta`) and
    /// `deltadot^T H deltadot = deltadot^T G deltadot - dh`. Nodes are visited in order: the
    /// beam nodes `0..panels * POINTS` (slopes `slope`, `(panels * POINTS, n)` row-major),
    /// then the payload. `deltad` may be all zeros when `dh` is not needed.
    pub fn remainders<T: Real>(
        &self,
        sweep: &mut Sweep<T>,
        q: usize,
        slope: &[f64],
        delta: &[T],
        deltad: &[T],
        dg: &mut [T; MAX_MODES],
    ) -> (T, T) {
        let n = sweep.n;
        let beam_nodes = self.panels * POINTS;
        let i = q % POINTS;
        if i == 0 {
            if q > 0 {
                self.close_panel(sweep);
            }
            if q < beam_nodes {
                self.open_panel(sweep, q, slope, delta, deltad);
            }
        }
        let (mut du, mut dh) = (sweep.prefix_u, sweep.prefix_h);
        *dg = sweep.prefix_g;
        if q < beam_nodes {
            for j in 0..POINTS {
                let c = T::c(self.within[i * POINTS + j]);
                du += c * sweep.f[j];
                dh += c * sweep.fh[j];
                for k in 0..n {
                    dg[k] += c * sweep.fg[j * n + k];
                }
            }
        }
        (du, dh)
    }

    /// The remainder's node values on the panel starting at beam node `q0`.
    fn open_panel<T: Real>(
        &self,
        sweep: &mut Sweep<T>,
        q0: usize,
        slope: &[f64],
        delta: &[T],
        deltad: &[T],
    ) {
        let n = sweep.n;
        for j in 0..POINTS {
            let row = &slope[(q0 + j) * n..(q0 + j + 1) * n];
            let (mut s, mut sd) = (T::zero(), T::zero());
            for k in 0..n {
                s += T::c(row[k]) * delta[k];
                sd += T::c(row[k]) * deltad[k];
            }
            let (f, df, ddf) = remainder(s);
            sweep.f[j] = f;
            sweep.fh[j] = ddf * sd * sd;
            for k in 0..n {
                sweep.fg[j * n + k] = df * T::c(row[k]);
            }
        }
    }

    /// Adds the finished panel's whole integral to the prefix.
    fn close_panel<T: Real>(&self, sweep: &mut Sweep<T>) {
        let n = sweep.n;
        for j in 0..POINTS {
            let w = T::c(self.whole[j]);
            sweep.prefix_u += w * sweep.f[j];
            sweep.prefix_h += w * sweep.fh[j];
            for k in 0..n {
                sweep.prefix_g[k] += w * sweep.fg[j * n + k];
            }
        }
    }

    /// The tip's remainder `du(L) = sum_j w_j f(s_j)` (m), for the `tip_position` output.
    pub fn tip_remainder<T: Real>(&self, slope: &[f64], delta: &[T]) -> T {
        let n = delta.len();
        let mut du = T::zero();
        for q in 0..self.panels * POINTS {
            let mut s = T::zero();
            for k in 0..n {
                s += T::c(slope[q * n + k]) * delta[k];
            }
            du += T::c(self.whole[q % POINTS]) * remainder(s).0;
        }
        du
    }
}

/// The strain energy's remainder at one node, `1/2 ei wc^2 ws^4 / (1 - ws^2)`, beyond the
/// second-order `1/2 ei wc^2 ws^2`: returns the whole nonlinear part's
/// `(energy, d/d ws, d/d wc)` (`ei` N m^3 times the node weight, `ws = w'`, `wc = w''`):
/// `1/2 ei wc^2 ws^2 / (1 - ws^2)`.
#[inline]
pub fn curvature_energy<T: Real>(ei: T, ws: T, wc: T) -> (T, T, T) {
    let r = (T::one() - ws * ws).recip();
    let half = T::c(0.5);
    (
        half * ei * wc * wc * ws * ws * r,
        ei * wc * wc * ws * r * r,
        ei * wc * ws * ws * r,
    )
}

/// The shortening `u(x) = int_0^x (sqrt(1 - w'^2) - 1) ds` (m) at each increasing point of
/// `xs` (m), for drawing: each interval between table nodes of `modal` by 12-point Gauss
/// (the integrand is smooth there). Slopes at or beyond 1 count as 1.
pub fn exact_shortening_along(
    modal: &crate::beam::ModalData,
    delta: &[f64],
    xs: &[f64],
) -> Vec<f64> {
    let nodes = &modal.parts().nodes;
    let (z, w) = gauss_legendre(12);
    let piece = |a: f64, b: f64| -> f64 {
        let (mid, half) = (0.5 * (a + b), 0.5 * (b - a));
        z.iter()
            .zip(&w)
            .map(|(zi, wi)| {
                let x = mid + half * zi;
                let s: f64 = (0..delta.len())
                    .map(|i| modal.mode_at(i, x).1 * delta[i])
                    .sum();
                let s2 = (s * s).min(1.0);
                half * wi * (-s2 / (1.0 + (1.0 - s2).sqrt()))
            })
            .sum()
    };
    let (mut integral, mut from) = (0.0, 0.0);
    xs.iter()
        .map(|&to| {
            let mut a = from;
            for &node in nodes.iter().filter(|&&v| v > from && v < to) {
                integral += piece(a, node);
                a = node;
            }
            if to > a {
                integral += piece(a, to);
            }
            from = to.max(from);
            integral
        })
        .collect()
}
