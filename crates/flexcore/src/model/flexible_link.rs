//! The classic single flexible link rotating about an actuated hub (assumed modes, closed form).
//!
//! # Model
//!
//! A link of length `L` is clamped to a hub of inertia `J_h` turning about the base origin; the
//! hub angle `theta` is measured from the -y axis, counterclockwise (`docs/design.md`). In the frame
//! turning with the hub, `e1 = (sin theta, -cos theta)` along the undeformed link and
//! `e2 = (cos theta, sin theta)` normal to it, a point `x` of the link is at
//! `r(x) = x e1 + w(x) e2` with `w(x) = sum_i phi_i(x) delta_i` ([`ModalData`]). A tip payload
//! of mass `m_p` sits at `r(L)` and its rotary inertia `J_p` turns with the tip tangent
//! `theta + w'(L)`. Coordinates `q = [theta, delta_1..delta_n]`.
//!
//! `|rdot|^2 = (x thetadot + wdot)^2 + w^2 thetadot^2`, so the kinetic energy is
//! `T = 1/2 (J_T + delta^T Phi delta) thetadot^2 + thetadot m^T deltadot + 1/2 deltadot^T M22 deltadot`:
//!
//! * `J_T = J_h + int rho x^2 + m_p L^2 + J_p` (kg m^2),
//! * `Phi = int rho phi phi^T + m_p phi(L) phi(L)^T` (kg; note: no `J_p` term),
//! * `m = int rho x phi + m_p L phi(L) + J_p phi'(L)` (kg m),
//! * `M22 = int rho phi phi^T + m_p phi(L) phi(L)^T + J_p phi'(L) phi'(L)^T` (kg).
//!
//! With gravity `(g_x, g_y)` the potential is `-int rho g . r` (plus the payload's share),
//! `V = 1/2 delta^T K delta - g_y (-(S + m_p L) cos theta + a^T delta sin theta)
//!      - g_x ((S + m_p L) sin theta + a^T delta cos theta)` with
//! `K = int EI phi'' phi''^T`, `S = int rho x`, `a = int rho phi + m_p phi(L)`. Lagrange's
//! equations give `M(q) qdd + h = B u`, `B = [1, 0, ..., 0]^T`, with `g = -g_y` (the downward
//! component) and `S' = S + m_p L`:
//!
//! ```text
//! M = [[J_T + delta^T Phi delta, m^T], [m, M22]]
//! h_theta = 2 thetadot delta^T Phi deltadot + g (S' sin theta + a^T delta cos theta)
//!           + g_x (a^T delta sin theta - S' cos theta) + b thetadot
//! h_delta = K delta + D deltadot - thetadot^2 Phi delta + g a sin theta - g_x a cos theta
//! ```
//!
//! The `g_x` terms are added last, so that for `(0, -g)` every result is bit for bit the one
//! of the former magnitude-only model.
//!
//! with hub viscous friction `b` and diagonal modal damping `D` ([`ModalData::modal_damping`]
//! with this payload).
//!
//! ## Centrifugal stiffening (flag, default on)
//!
//! The model above is linear in the deflection: it neglects the axial foreshortening
//! `u_f(x) = -1/2 int_0^x w'^2`. Keeping its leading effect adds
//! `-1/2 thetadot^2 delta^T (K_c + m_p L G) delta` to `T` (`K_c` = `centrifugal_stiffness`,
//! `G` = `slope_gram`), i.e. replaces `Phi` by `Phi - K_c - m_p L G` everywhere; in `h_delta` this
//! is the stiffening `+thetadot^2 (K_c + m_p L G) delta`. It is on by default because it is
//! physically right for a rotating link: without it the `-thetadot^2 Phi delta` term softens the
//! beam and, for `thetadot^2` above the first `K/Phi` ratio, predicts a spurious divergence
//! (Kane, Ryan and Banerjee 1987); against a geometrically exact beam (an ANCF cable,
//! `benchmarks/validate_exudyn.py`) it divides the tip-deflection error of a slow slew by
//! about three and of a fast one by four. Turn it off only to compare with models that omit
//! it: the classical one-link models (Cannon-Schmitz, De Luca-Siciliano) and the general
//! [`planar_chain`](super::planar_chain) (its flexible links have no stiffening yet), which
//! must reproduce this model with the flag off. Linearizations at rest (`thetadot = 0`) do not
//! depend on it. It is the only second-order term kept by default; the others (the
//! foreshortening's own kinetic energy, gravity acting on the shortened link, the nonlinear
//! curvature) come with `second_order`
//! ([`flexible_link_second_order`](super::flexible_link_second_order), `docs/large_deflection.md`),
//! and their untruncated form with `exact_kinematics`
//! ([`flexible_link_exact_kinematics`](super::flexible_link_exact_kinematics)).
//!
//! # Linearized frequencies and the hub-pinned characteristic equation
//!
//! At `theta = 0`, zero gravity, the linearization is `M(0) qdd + diag(0, K) q = 0`, whose
//! generalized eigenvalues (one zero rigid-body mode) are the assumed-modes approximations of the
//! natural frequencies of the **hub-pinned** link. Those solve the Euler-Bernoulli problem for the
//! absolute transverse displacement `u(x, t) = x theta + w` (linear theory):
//! `rho u_tt + EI u_xxxx = 0` with
//! * `u(0) = 0` (pinned hub), `theta = u_x(0)` (link clamped to the hub);
//! * hub balance `J_h theta_tt = EI u_xx(0)` (the root bending moment drives the hub);
//! * tip `EI u_xx(L) = -J_p u_xtt(L)`, `EI u_xxx(L) = m_p u_tt(L)`.
//!
//! With `u = U(x) cos(omega t)`, `b^4 = rho omega^2 / EI`, `beta = b L`, `xi = x / L` and the
//! ratios `mu_h = J_h / (rho L^3)`, `mu = m_p / (rho L)`, `mu_j = J_p / (rho L^3)`:
//! `U(0) = 0`, `U''(0) + mu_h beta^3 U'(0) = 0`, `U''(1) - mu_j beta^3 U'(1) = 0`,
//! `U'''(1) + mu beta U(1) = 0`, derivatives here in `beta xi` (`U^(k) = d^k U / d(beta xi)^k`).
//! In the bounded basis `U = A cos + B sin + C e^(-beta xi) + D e^(-beta (1 - xi))` (see
//! [`crate::beam::shapes`]), with `c = cos beta`, `s = sin beta`, `E = e^(-beta)`,
//! `k_h = mu_h beta^3`, `k = mu_j beta^3`, `m = mu beta`, the four conditions are the rows of
//!
//! ```text
//! [ 1             0             1           E           ]   U(0) = 0
//! [ -1            k_h           1 - k_h     E (1 + k_h) ]   U''(0) + k_h U'(0) = 0
//! [ -c + k s      -s - k c      E (1 + k)   1 - k       ]   U''(1) - k U'(1) = 0
//! [ s + m c       -c + m s      E (m - 1)   1 + m       ]   U'''(1) + m U(1) = 0
//! ```
//!
//! (columns `A, B, C, D`), and the frequencies are the roots
//! `beta > 0` of its determinant, `omega = (beta / L)^2 sqrt(EI / rho)`. For `J_h -> inf` this
//! is the clamped-mass equation of [`crate::beam::roots`]; for `J_h = 0` the pinned-free one.
//! The tests solve it by bracketing and bisection and compare with the assumed-modes
//! eigenvalues, which converge to it from above (Rayleigh-Ritz).

// Index loops over small matrices mirror the formulas above; iterator chains would hide them.
#![allow(clippy::needless_range_loop)]

use crate::beam::from_params::{beam_params, modal_data_from_params};
use crate::beam::ModalData;
use crate::error::{require_finite, require_non_negative, ModelError, ParamError};
use crate::model::flexible_link_exact_kinematics::exact_shortening_along;
use crate::model::flexible_link_fast::{FastLink, LinkTerms};
use crate::model::flexible_link_second_order::{shortening_along, SecondOrder};
use crate::model::joint_extras::{self, JointDrive, JointExtras, Placement};
use crate::model::motor::{winding_states, Windings};
use crate::model::spd::{require_spd_at_rest, solve_spd_in_place};
use crate::model::{Energy, Mechanism, OutputKind};
use crate::scalar::Real;
use crate::schema::{Bound, DefaultRule, Fixed, Param, Params, Preset, Schema, Type, Value};
use nalgebra::DMatrix;

/// Physical parameters of a [`FlexibleLink`] besides the beam itself.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlexibleLinkParams {
    /// Hub inertia `J_h` about the joint axis (kg m^2), `>= 0`.
    pub hub_inertia: f64,
    /// Tip payload mass `m_p` (kg), `>= 0`.
    pub tip_mass: f64,
    /// Tip payload rotary inertia `J_p` about its own centre (kg m^2), `>= 0`.
    pub tip_inertia: f64,
    /// Gravity vector `(g_x, g_y)` in the plane (m/s^2): `(0, -9.81)` for a vertical arm on
    /// Earth, `(0, 0)` for an arm moving in a horizontal plane.
    pub gravity: [f64; 2],
    /// Hub viscous friction `b` (N m s/rad), `>= 0`.
    pub hub_friction: f64,
    /// Include centrifugal stiffening (see the module docs). Default `true`.
    pub centrifugal_stiffening: bool,
    /// Include the second-order foreshortening terms
    /// ([`flexible_link_second_order`](super::flexible_link_second_order)); needs
    /// `centrifugal_stiffening`. Default `false`.
    pub second_order: bool,
    /// With `second_order`: the exact inextensible kinematics instead of their second-order
    /// truncation ([`flexible_link_exact_kinematics`](super::flexible_link_exact_kinematics)).
    /// Default `false`.
    pub exact_kinematics: bool,
}

impl Default for FlexibleLinkParams {
    /// No hub inertia, payload or friction, gravity `(0, -9.81)` (`docs/design.md`),
    /// centrifugal stiffening on, no second-order terms. (The schema's default,
    /// [`FLEXIBLE_LINK`], is horizontal instead: see there.)
    fn default() -> Self {
        Self {
            hub_inertia: 0.0,
            tip_mass: 0.0,
            tip_inertia: 0.0,
            gravity: [0.0, -9.81],
            hub_friction: 0.0,
            centrifugal_stiffening: true,
            second_order: false,
            exact_kinematics: false,
        }
    }
}

/// The single flexible link `q = [theta, delta_1..delta_n]`, one input (hub torque, N m).
#[derive(Debug, Clone)]
pub struct FlexibleLink {
    modal: ModalData,
    params: FlexibleLinkParams,
    n: usize,
    j_total: f64,
    /// `(n, n)` `Phi` (with the stiffening correction when enabled).
    phi: DMatrix<f64>,
    /// `(n,)` coupling `m`.
    coupling: Vec<f64>,
    /// `(n, n)` `M22`.
    m22: DMatrix<f64>,
    /// `(n, n)` `K`.
    stiffness: DMatrix<f64>,
    /// `(n,)` modal damping coefficients.
    damping: Vec<f64>,
    /// `S + m_p L` (kg m).
    grav_first: f64,
    /// `(n,)` `a = int rho phi + m_p phi(L)` (kg).
    grav_modal: Vec<f64>,
    /// The hot path's precomputed solve, while the modal block `M22` is constant (see
    /// [`forward_dynamics`](Mechanism::forward_dynamics)).
    fast: Option<FastLink>,
    /// The foreshortening terms when `second_order` is on.
    second_order: Option<SecondOrder>,
    /// The hub's drive: motor, gear, friction, stops ([`JointExtras`]; none by default).
    extras: JointExtras,
}

/// Workspace of a [`FlexibleLink`].
#[derive(Debug, Clone)]
pub struct FlexibleLinkData<T> {
    mass: DMatrix<T>,
    rhs: Vec<T>,
}

impl FlexibleLink {
    /// Builds the model; every parameter must be finite and `>= 0`.
    pub fn new(modal: ModalData, params: FlexibleLinkParams) -> Result<Self, ParamError> {
        require_non_negative("hub_inertia", params.hub_inertia)?;
        require_non_negative("tip_mass", params.tip_mass)?;
        require_non_negative("tip_inertia", params.tip_inertia)?;
        require_finite("gravity[0]", params.gravity[0])?;
        require_finite("gravity[1]", params.gravity[1])?;
        require_non_negative("hub_friction", params.hub_friction)?;
        let n = modal.n_modes();
        let l = modal.length();
        let (mp, jp) = (params.tip_mass, params.tip_inertia);
        let (t, s) = (modal.tip_deflection(), modal.tip_slope());
        let mut phi =
            DMatrix::from_fn(n, n, |i, j| modal.modal_mass()[(i, j)] + mp * (t[i] * t[j]));
        if params.centrifugal_stiffening {
            phi -= modal.centrifugal_stiffness() + modal.slope_gram() * (mp * l);
        }
        let mut link = Self {
            n,
            j_total: params.hub_inertia + modal.inertia() + mp * l * l + jp,
            phi,
            coupling: (0..n)
                .map(|i| modal.modal_first_moment()[i] + mp * l * t[i] + jp * s[i])
                .collect(),
            m22: modal.loaded_modal_mass(mp, jp),
            stiffness: modal.modal_stiffness().clone(),
            damping: modal.modal_damping(mp, jp),
            grav_first: modal.first_moment() + mp * l,
            grav_modal: (0..n)
                .map(|i| modal.modal_integral()[i] + mp * t[i])
                .collect(),
            second_order: second_order_terms(&modal, &params)?,
            modal,
            params,
            fast: None,
            extras: JointExtras::new(1, &[(String::new(), JointDrive::NONE, HUB)], 0)?,
        };
        // The fast path holds while the modal block is constant; terms that make it state
        // dependent leave `fast` at `None` (the dense path).
        link.fast = link.fast_link(0.0);
        require_spd_at_rest(
            &link,
            "explicit modal data needs modal_first_moment consistent with inertia and modal_mass",
        )?;
        Ok(link)
    }

    /// The fast path's constants with `reflected` (kg m^2) added to the hub inertia, or
    /// `None` where it does not apply (second-order terms, a singular modal block).
    fn fast_link(&self, reflected: f64) -> Option<FastLink> {
        if self.second_order.is_some() {
            return None;
        }
        FastLink::new(&LinkTerms {
            j_total: self.j_total + reflected,
            phi: &self.phi,
            coupling: &self.coupling,
            m22: &self.m22,
            stiffness: &self.stiffness,
            damping: &self.damping,
            grav_first: self.grav_first,
            grav_modal: &self.grav_modal,
            hub_friction: self.params.hub_friction,
            gravity: self.params.gravity,
        })
    }

    /// The link with a drive on its hub (motor behind a gear, rotor inertia, Coulomb and
    /// Stribeck friction, stops, DC motor with voltage input, input limits and delay; see
    /// [`joint_extras`]). Every drive term acts on the hub alone, so the fast path stays
    /// exact: the rotor's `n^2 J_m` joins its constant `J_T`, and the gain, friction, stop
    /// and back-EMF torques join the hub torque it is given. The SIMD lanes, which run the
    /// plain hub (`B = e_1`, no drive torque), are left for a driven link. A drive that adds
    /// nothing leaves the model as it was, bit for bit.
    pub fn with_hub_drive(mut self, drive: JointDrive, delay: usize) -> Result<Self, ParamError> {
        self.extras = JointExtras::new(1, &[(String::new(), drive, HUB)], delay)?;
        if !self.extras.is_none() {
            self.fast = self.fast_link(self.extras.reflected_inertia_at(0));
        }
        Ok(self)
    }

    /// The motor windings whose currents are states (none without inductance).
    pub fn windings(&self) -> &Windings {
        self.extras.windings()
    }

    /// Checks that the configuration `q (nq,)` has a real kinematics: with
    /// `exact_kinematics` every beam slope must stay below 1 (`|w'| < 1`); the error names
    /// the state (`name`: `"q"`, or `"x"` for a state whose first `nq` entries are `q`), the
    /// slope, where it is and the limit. Always `Ok` otherwise.
    pub fn check_configuration(&self, q: &[f64], name: &str) -> Result<(), ParamError> {
        let Some(so) = &self.second_order else {
            return Ok(());
        };
        match so.exact_slope_violation(&q[1..self.nq()], self.modal.tip_slope()) {
            None => Ok(()),
            Some((x, slope)) => Err(ParamError::new(
                format!("{name}[1..{}]", self.nq()),
                format!(
                    "{:?} (beam slope w' = {slope} at x = {x} m)",
                    &q[1..self.nq()]
                ),
                "modal coordinates with |w'| < 1 along the beam (exact_kinematics: the exact \
                 inextensible kinematics has no real value at |w'| >= 1)",
            )),
        }
    }

    /// The hub's drive terms.
    pub fn extras(&self) -> &JointExtras {
        &self.extras
    }

    /// The link's modal data.
    pub fn modal(&self) -> &ModalData {
        &self.modal
    }

    /// The parameters.
    pub fn params(&self) -> &FlexibleLinkParams {
        &self.params
    }

    /// Number of modes `n` (`nq = n + 1`).
    pub fn n_modes(&self) -> usize {
        self.n
    }

    /// Total rigid inertia about the hub `J_T = J_h + int rho x^2 + m_p L^2 + J_p` (kg m^2).
    pub fn rigid_inertia(&self) -> f64 {
        self.j_total
    }

    /// The constants of the fast forward dynamics (constant modal block), or `None` when the
    /// model takes the dense path. The SIMD batch path (`rollout::lanes_flexible`) runs
    /// exactly these.
    pub fn fast_path(&self) -> Option<&FastLink> {
        self.fast.as_ref()
    }

    /// `qdd = M^-1 (B u - h)` by the dense path: `M` and `h` assembled in full and solved by
    /// Cholesky ([`solve_spd_in_place`]). Serves models whose modal block is not constant, and
    /// is the reference the fast path is tested against. `data` as in
    /// [`Mechanism::forward_dynamics`].
    pub fn forward_dynamics_dense<T: Real>(
        &self,
        data: &mut FlexibleLinkData<T>,
        q: &[T],
        qd: &[T],
        u: &[T],
        qdd: &mut [T],
    ) -> Result<(), ModelError> {
        self.fill_mass(q, &mut data.mass);
        self.fill_bias(q, qd, &mut data.rhs);
        if let Some(so) = &self.second_order {
            so.add_mass(q, &mut data.mass);
            so.add_bias(q, qd, self.params.gravity, &mut data.rhs);
        }
        self.extras.add_mass(&mut data.mass);
        self.extras.add_bias(q, qd, &mut data.rhs);
        for (o, h) in qdd.iter_mut().zip(&data.rhs) {
            *o = -*h;
        }
        // The gain is exactly 1 without a gear or motor: `1 * u` is `u`, bit for bit.
        self.extras.add_inputs(u, qdd);
        solve_spd_in_place(&mut data.mass, qdd)
    }

    /// `k` points `(x, y)` (m) of the deformed link in the base frame, equally spaced in the
    /// undeformed coordinate from the hub (`k >= 2`) to the tip; `q` is `(nq,)`. For plots.
    /// With `second_order` every point also moves along the link by the model's shortening
    /// `u(x)`, so the drawn tip is the `tip_position` output and the centreline keeps its
    /// length to second order.
    pub fn deformed_shape(&self, q: &[f64], k: usize) -> Vec<[f64; 2]> {
        let (th, delta) = (q[0], &q[1..]);
        let (s, c) = th.sin_cos();
        let l = self.modal.length();
        let k = k.max(2);
        let along: Vec<f64> = (0..k).map(|j| l * j as f64 / (k - 1) as f64).collect();
        let shortening = match &self.second_order {
            Some(so) if so.is_exact() => exact_shortening_along(&self.modal, delta, &along),
            Some(_) => shortening_along(&self.modal, delta, &along),
            None => vec![0.0; k],
        };
        along
            .iter()
            .zip(&shortening)
            .map(|(&x, &u)| {
                let w = self.modal.deflection_at(x, delta);
                let x = x + u;
                [x * s + w * c, -x * c + w * s]
            })
            .collect()
    }

    fn fill_mass<T: Real>(&self, q: &[T], out: &mut DMatrix<T>) {
        let n = self.n;
        let delta = &q[1..];
        let mut m11 = T::c(self.j_total);
        for i in 0..n {
            for j in 0..n {
                m11 += delta[i] * T::c(self.phi[(i, j)]) * delta[j];
            }
        }
        out[(0, 0)] = m11;
        for i in 0..n {
            out[(0, i + 1)] = T::c(self.coupling[i]);
            out[(i + 1, 0)] = T::c(self.coupling[i]);
            for j in 0..n {
                out[(i + 1, j + 1)] = T::c(self.m22[(i, j)]);
            }
        }
    }

    fn fill_bias<T: Real>(&self, q: &[T], qd: &[T], out: &mut [T]) {
        let n = self.n;
        let (th, delta) = (q[0], &q[1..]);
        let (thd, deltad) = (qd[0], &qd[1..]);
        let [gx, gy] = self.params.gravity;
        let (g, gx) = (T::c(-gy), T::c(gx));
        let (s, c) = (th.sin(), th.cos());
        let mut a_delta = T::zero();
        let mut coriolis = T::zero();
        for i in 0..n {
            a_delta += T::c(self.grav_modal[i]) * delta[i];
            let mut phi_delta = T::zero();
            let mut k_delta = T::zero();
            for j in 0..n {
                phi_delta += T::c(self.phi[(i, j)]) * delta[j];
                k_delta += T::c(self.stiffness[(i, j)]) * delta[j];
            }
            coriolis += phi_delta * deltad[i];
            out[i + 1] = k_delta + T::c(self.damping[i]) * deltad[i] - thd * thd * phi_delta
                + g * T::c(self.grav_modal[i]) * s
                - gx * T::c(self.grav_modal[i]) * c;
        }
        out[0] = T::c(2.0) * thd * coriolis
            + g * (T::c(self.grav_first) * s + a_delta * c)
            + T::c(self.params.hub_friction) * thd
            + gx * (a_delta * s - T::c(self.grav_first) * c);
    }
}

impl Mechanism for FlexibleLink {
    type Data<T: Real> = FlexibleLinkData<T>;

    fn extra_states_parameter(&self) -> (&'static str, String) {
        ("inductance", self.windings().inductances())
    }
    winding_states!();
    fn nq(&self) -> usize {
        self.n + 1
    }
    fn nu(&self) -> usize {
        1
    }
    fn n_joints(&self) -> usize {
        1
    }

    fn make_data<T: Real>(&self) -> FlexibleLinkData<T> {
        FlexibleLinkData {
            mass: DMatrix::zeros(self.n + 1, self.n + 1),
            rhs: vec![T::zero(); self.n + 1],
        }
    }

    fn mass_matrix<T: Real>(&self, _data: &mut FlexibleLinkData<T>, q: &[T], out: &mut DMatrix<T>) {
        self.fill_mass(q, out);
        if let Some(so) = &self.second_order {
            so.add_mass(q, out);
        }
        self.extras.add_mass(out);
    }

    fn bias<T: Real>(&self, _data: &mut FlexibleLinkData<T>, q: &[T], qd: &[T], out: &mut [T]) {
        self.fill_bias(q, qd, out);
        if let Some(so) = &self.second_order {
            so.add_bias(q, qd, self.params.gravity, out);
        }
        self.extras.add_bias(q, qd, out);
    }

    fn input_matrix<T: Real>(
        &self,
        _data: &mut FlexibleLinkData<T>,
        _q: &[T],
        out: &mut DMatrix<T>,
    ) {
        self.extras.input_matrix(out);
    }

    fn forward_dynamics<T: Real>(
        &self,
        data: &mut FlexibleLinkData<T>,
        q: &[T],
        qd: &[T],
        u: &[T],
        qdd: &mut [T],
    ) -> Result<(), ModelError> {
        // The modal block `M22` is constant: its solve was done once, in `new`
        // (`flexible_link_fast`), so a step costs O(n^2) with no factorization.
        match &self.fast {
            Some(fast) if self.extras.is_none() => {
                fast.forward_dynamics(&mut data.rhs, q, qd, u[0], qdd)
            }
            Some(fast) => {
                // The drive's torques all act on the hub: they join the hub torque.
                let (mut hub, mut drive) = ([T::zero()], [T::zero()]);
                self.extras.add_inputs(u, &mut hub);
                self.extras.add_bias(q, qd, &mut drive);
                fast.forward_dynamics(&mut data.rhs, q, qd, hub[0] - drive[0], qdd)
            }
            None => self.forward_dynamics_dense(data, q, qd, u, qdd),
        }
    }

    fn as_flexible_link(&self) -> Option<&FlexibleLink> {
        // The SIMD lanes run the plain hub: no drive torque, no input saturation or delay.
        (self.extras.is_none() && self.extras.actuation().is_none()).then_some(self)
    }

    fn actuation(&self) -> Option<&crate::model::actuation::Actuation> {
        self.extras.actuation()
    }

    fn energy<T: Real>(&self, _data: &mut FlexibleLinkData<T>, q: &[T], qd: &[T]) -> Energy<T> {
        let n = self.n;
        let (th, delta) = (q[0], &q[1..]);
        let (thd, deltad) = (qd[0], &qd[1..]);
        let half = T::c(0.5);
        let mut m11 = T::c(self.j_total);
        let mut cross = T::zero();
        let mut flex = T::zero();
        let mut elastic = T::zero();
        let mut a_delta = T::zero();
        for i in 0..n {
            cross += T::c(self.coupling[i]) * deltad[i];
            a_delta += T::c(self.grav_modal[i]) * delta[i];
            for j in 0..n {
                m11 += delta[i] * T::c(self.phi[(i, j)]) * delta[j];
                flex += deltad[i] * T::c(self.m22[(i, j)]) * deltad[j];
                elastic += delta[i] * T::c(self.stiffness[(i, j)]) * delta[j];
            }
        }
        let [gx, gy] = self.params.gravity;
        let (g, gx) = (T::c(-gy), T::c(gx));
        let (s, c) = (th.sin(), th.cos());
        let mut e = Energy {
            kinetic: half * m11 * thd * thd + thd * cross + half * flex,
            potential: half * elastic + g * (a_delta * s - T::c(self.grav_first) * c)
                - gx * (T::c(self.grav_first) * s + a_delta * c),
        };
        if let Some(so) = &self.second_order {
            let (kinetic, potential) = so.energy(q, qd, self.params.gravity);
            e.kinetic += kinetic;
            e.potential += potential;
        }
        self.extras.add_energy(q, qd, &mut e);
        e
    }

    fn dissipated_power<T: Real>(&self, _data: &mut FlexibleLinkData<T>, q: &[T], qd: &[T]) -> T {
        let mut p = T::c(self.params.hub_friction) * qd[0] * qd[0];
        for i in 0..self.n {
            p += T::c(self.damping[i]) * qd[i + 1] * qd[i + 1];
        }
        if !self.extras.is_none() {
            p += self.extras.dissipated_power(q, qd);
        }
        p
    }

    fn output_len(&self, kind: OutputKind) -> Option<usize> {
        match kind {
            OutputKind::Joint | OutputKind::Point(_) => Some(1),
            OutputKind::TipPosition => Some(2),
        }
    }

    fn output<T: Real>(
        &self,
        _data: &mut FlexibleLinkData<T>,
        kind: OutputKind,
        q: &[T],
        out: &mut [T],
    ) {
        let th = q[0];
        let mut w_tip = T::zero();
        for i in 0..self.n {
            w_tip += T::c(self.modal.tip_deflection()[i]) * q[i + 1];
        }
        let l = T::c(self.modal.length());
        // The tip's position along the link shortens with the second-order terms.
        let l_tip = match &self.second_order {
            Some(so) => l + so.tip_shortening(&q[1..]),
            None => l,
        };
        match kind {
            OutputKind::Joint => out[0] = th,
            OutputKind::Point(alpha) => out[0] = th + T::c(alpha) * w_tip / l,
            OutputKind::TipPosition => {
                let (s, c) = (th.sin(), th.cos());
                out[0] = l_tip * s + w_tip * c;
                out[1] = -l_tip * c + w_tip * s;
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Parameters described once (see `crate::schema`).

const fn scalar(
    name: &'static str,
    unit: &'static str,
    doc: &'static str,
    default: Fixed,
) -> Param {
    Param {
        name,
        unit,
        doc,
        ty: match default {
            Fixed::Bool(_) => Type::Bool,
            _ => Type::Real,
        },
        bound: match default {
            Fixed::Bool(_) => Bound::None,
            _ => Bound::NonNegative,
        },
        default: DefaultRule::Value(default),
    }
}

const FLEXIBLE_LINK_OWN_PARAMS: [Param; 15] =
    {
        let [length, linear_density, flexural_rigidity, modes, boundary, damping_ratio, modal] =
            beam_params(3, "clamped_mass", "required unless modal is given");
        [
        length,
        linear_density,
        flexural_rigidity,
        scalar("hub_inertia", "kg m^2", "hub inertia about the joint axis", Fixed::Real(0.0)),
        scalar("tip_mass", "kg", "tip payload mass", Fixed::Real(0.0)),
        scalar(
            "tip_inertia",
            "kg m^2",
            "rotary inertia of the tip payload about its centre, turning with the tip tangent",
            Fixed::Real(0.0),
        ),
        modes,
        damping_ratio,
        Param {
            name: "gravity",
            unit: "m/s^2",
            doc: "gravity vector in the plane. Default (0, 0): the classic one-link flexible arm \
                  (Cannon and Schmitz 1984; De Luca and Siciliano) moves in a horizontal plane, \
                  and the model neglects the axial foreshortening through which gravity would \
                  stiffen or soften a vertical link, so a vertical link under gravity is only \
                  approximate here",
            ty: Type::Vector2,
            bound: Bound::Finite,
            default: DefaultRule::Value(Fixed::Vector2([0.0, 0.0])),
        },
        boundary,
        scalar(
            "centrifugal_stiffening",
            "",
            "keep the centrifugal stiffening of the rotating beam (on: physically right; turn \
             it off only to compare with the classical linear models, Cannon-Schmitz, De Luca \
             and Siciliano, or with planar_chain, which omit it)",
            Fixed::Bool(true),
        ),
        scalar("hub_friction", "N m s/rad", "hub viscous friction", Fixed::Real(0.0)),
        modal,
        scalar(
            "second_order",
            "",
            "keep the second-order foreshortening of the beam and of the tip payload in the \
             kinetic energy and gravity's potential (needs centrifugal_stiffening and a uniform \
             beam; for tip slopes up to about 0.5 rad, docs/large_deflection.md)",
            Fixed::Bool(false),
        ),
        scalar(
            "exact_kinematics",
            "",
            "with second_order: the exact inextensible shortening sqrt(1 - w'^2) - 1 and \
             curvature w'' / sqrt(1 - w'^2) instead of their second-order truncation (slopes \
             up to 90 degrees; docs/large_deflection.md)",
            Fixed::Bool(false),
        ),
    ]
    };

/// The link's own parameters, then its hub drive's ([`joint_extras`]).
const FLEXIBLE_LINK_PARAMS: [Param; 33] = joint_extras::concat(
    joint_extras::concat::<15, 15, 30>(FLEXIBLE_LINK_OWN_PARAMS, joint_extras::joint_params()),
    joint_extras::model_params(),
);

/// The hub: joint and motor coordinate 0, driven by the only input.
const HUB: Placement = Placement {
    joint: 0,
    motor: 0,
    input: Some(0),
};

fn classic() -> Params {
    Params::new()
        .with("length", Value::Real(1.0))
        .with("linear_density", Value::Real(1.0))
        .with("flexural_rigidity", Value::Real(10.0))
        .with("hub_inertia", Value::Real(0.1))
        .with("tip_mass", Value::Real(0.1))
        .with("modes", Value::Integer(3))
        .with("damping_ratio", Value::Real(0.01))
}

/// The single flexible link on an actuated hub.
pub static FLEXIBLE_LINK: Schema = Schema {
    kind: "flexible_link",
    title: "FlexibleLink",
    doc: "one flexible link (Euler-Bernoulli, assumed modes) on an actuated hub",
    params: &FLEXIBLE_LINK_PARAMS,
    presets: &[Preset {
        name: "classic",
        doc: "1 m of 1 kg/m with EI = 10 N m^2 on a 0.1 kg m^2 hub, 0.1 kg payload, three \
              clamped-mass modes with 1 % damping, horizontal",
        params: || {
            FLEXIBLE_LINK
                .resolve(&classic(), "")
                .expect("the classic preset is valid")
        },
    }],
    input_names: &["hub torque"],
};

impl FlexibleLink {
    /// Builds the link from a map resolved by [`FLEXIBLE_LINK`].
    pub fn from_params(p: &Params) -> Result<Self, ParamError> {
        let (tip_mass, tip_inertia) = (p.real("tip_mass")?, p.real("tip_inertia")?);
        let modal = modal_data_from_params(p, "", tip_mass, tip_inertia)?;
        let (smoothing, voltage, delay) = joint_extras::model_settings(p)?;
        let drive = JointDrive::from_params(p, smoothing, voltage)?;
        Self::new(
            modal,
            FlexibleLinkParams {
                hub_inertia: p.real("hub_inertia")?,
                tip_mass,
                tip_inertia,
                gravity: p.vector2("gravity")?,
                hub_friction: p.real("hub_friction")?,
                centrifugal_stiffening: p.boolean("centrifugal_stiffening")?,
                second_order: p.boolean("second_order")?,
                exact_kinematics: p.boolean("exact_kinematics")?,
            },
        )?
        .with_hub_drive(drive, delay)
    }
}

/// The second-order terms the parameters ask for (`None` when `second_order` is off).
fn second_order_terms(
    modal: &ModalData,
    params: &FlexibleLinkParams,
) -> Result<Option<SecondOrder>, ParamError> {
    if !params.second_order {
        if params.exact_kinematics {
            return Err(ParamError::new(
                "exact_kinematics",
                "true with second_order = false",
                "second_order = true (the exact kinematics replace its truncation)",
            ));
        }
        return Ok(None);
    }
    if !params.centrifugal_stiffening {
        return Err(ParamError::new(
            "second_order",
            "true with centrifugal_stiffening = false",
            "centrifugal_stiffening = true (the second-order terms extend it)",
        ));
    }
    let terms = SecondOrder::new(modal, params.tip_mass)?;
    Ok(Some(if params.exact_kinematics {
        terms.with_exact_kinematics(modal.length())
    } else {
        terms
    }))
}
