//! A general planar chain of rigid and flexible links (assumed modes, De Luca-Siciliano
//! kinematics), any pattern of actuated and passive joints.
//!
//! # Kinematics
//!
//! Link `i` (0-based here) has its joint at `p_i` (`p_0 = 0`) and the absolute angle `phi_i` of
//! its undeformed axis, measured from -y counterclockwise, with unit vectors
//! `e1 = (sin phi, -cos phi)` (along the link) and `e2 = (cos phi, sin phi)` (normal). Its point
//! `x` is at `r_i(x) = p_i + x e1 + w_i(x) e2`, `w_i = sum_k phi_ik(x) delta_ik` (rigid: `w = 0`).
//! Following De Luca and Siciliano (1991) the next link is clamped to the deformed tip, so
//!
//! ```text
//! phi_0 = theta_0,   phi_{i+1} = phi_i + theta_{i+1} + w_i'(L_i),   p_{i+1} = p_i + L_i e1 + w_i(L_i) e2.
//! ```
//!
//! Every `phi_i` is a *linear* function of `q` with constant coefficients
//! (`phi_i = sum_{j<=i} theta_j + sum_{j<i} phi_j'(L_j)^T delta_j`). Coordinates
//! `q = [theta_0..theta_{n-1}, delta_0, delta_1, ...]` (`docs/design.md`).
//!
//! # Dynamics (Lagrange, in the Kane/d'Alembert form)
//!
//! For a scleronomic system of particles `r(q)` the Lagrange equations are
//! `sum int rho (dr/dq_j) . rddot = Q_j`. With `rddot = J qdd + Jdot qdot` this gives
//! `M = sum int rho J^T J` and the velocity terms `h_C = sum int rho J^T (Jdot qdot)`: this equals
//! the Christoffel-symbol form `(dM/dq qdot) qdot - 1/2 d(qdot^T M qdot)/dq` exactly, without
//! differentiating `M`. Gravity is included by giving the base the acceleration `-g` (as in the
//! recursive Newton-Euler algorithm): `h = sum int rho J^T (a_vp - g)`.
//!
//! Because `phi_i` is linear in `q` and `w` linear in `delta`, the velocity-product acceleration
//! (the acceleration with `qdd = 0`) of point `x` of link `i` is
//!
//! ```text
//! a_vp(x) = A_i - phidot_i^2 (x e1 + w e2) - 2 phidot_i wdot e1,
//! A_0 = -g,   A_{i+1} = A_i - phidot_i^2 (L e1 + w(L) e2) - 2 phidot_i wdot(L) e1,
//! ```
//!
//! and `dr/dq = J_p,i + J_phi,i (-w e1 + x e2) + sum_k (d delta_k/dq) phi_k e2`, with `J_p,i`
//! (`2 x nq`) the Jacobian of `p_i` (recursion `J_p,i+1 = J_p,i + (-w(L) e1 + L e2) J_phi,i +
//! e2 phi(L)^T J_delta,i`) and `J_phi,i` the constant row of `phi_i`. Integrating over the link
//! with the [`ModalData`](crate::beam::ModalData) integrals (`m`, `S = int rho x`,
//! `I = int rho x^2`, `a = int rho phi`, `c = int rho x phi`, `M_b = int rho phi phi^T`):
//!
//! ```text
//! M += m J_p^T J_p + J_p^T g J_phi + J_phi^T g^T J_p + (I + delta^T M_b delta) J_phi^T J_phi
//!    + J_p^T e2 a^T J_d + J_d^T a e2^T J_p + J_phi^T c^T J_d + J_d^T c J_phi + J_d^T M_b J_d,
//!      g = -(a.delta) e1 + S e2;
//! h += J_p^T F + J_phi^T N + J_d^T Q,
//!      F = m A - phidot^2 (S e1 + (a.delta) e2) - 2 phidot (a.deltadot) e1,
//!      N = -(a.delta)(e1.A) + S (e2.A) + 2 phidot delta^T M_b deltadot,
//!      Q = a (e2.A) - phidot^2 M_b delta.
//! ```
//!
//! A rigid link is the same with no modes, `S = m lc`, `I = I_c + m lc^2`. The tip payload is a
//! point mass at `p_{i+1}` (`M += m_p J_p,i+1^T J_p,i+1`, `h += m_p J_p,i+1^T A_{i+1}`) and a
//! rotary inertia turning with `phi_i + w_i'(L)` (linear in `q`: `M += J_p J_psi^T J_psi`, no
//! velocity terms); the joint inertia turns with `phi_i`. Finally `h` gets the link stiffness
//! `K delta`, the modal damping `D deltadot` ([`ModalData::modal_damping`](crate::beam::ModalData::modal_damping)
//! with the link's own payload) and the joint friction `b thetadot`.
//!
//! # Implementation
//!
//! The simulation path is `fast` (`planar_chain_fast.rs`): the constant blocks of `M` computed
//! once, the loops over each link's nonzero Jacobian columns only, payloads folded into the next
//! body, flat storage and a flat Cholesky solve. The term-by-term assembly above is kept as
//! [`PlanarChain::mass_matrix_reference`], [`PlanarChain::bias_reference`] and
//! [`PlanarChain::forward_dynamics_reference`], the second implementation the fast one is
//! tested against (equal to rounding).
//!
//! # Centrifugal stiffening (option, default off)
//!
//! As in [`flexible_link`](super::flexible_link), the leading effect of the axial
//! foreshortening of a spinning beam adds `-1/2 phidot_i^2 delta_i^T P_i delta_i` to `T`, with
//! `P_i = K_c + (m_p L + m_b L + S_b) G` (`K_c` = `centrifugal_stiffness`, `G` = `slope_gram`,
//! `m_p` the link's payload, `m_b`, `S_b` the mass and first moment about the tip of the links
//! beyond, straight): the axial pull of everything outboard turning at the rate of the link's
//! base frame. Since `phi_i` is linear in `q` this only replaces `M_b` by `M_b - P_i` in the
//! `phidot^2` terms above (`delta^T M_b delta` in `M`, `N` and `Q`), not in `J_d^T M_b J_d`; the
//! energy `T + V` with that `T` is conserved exactly. For one link it is the single link's
//! stiffening. It is off by default: in a chain the links beyond turn at their own rates (the
//! pull above is their straight, locked share), their inertial and gravity loads along the link
//! are left out, and no chain has been compared with a geometrically exact reference; with it
//! `M` can lose definiteness at large modal amplitudes, as for the single link.

// Index loops over small matrices mirror the formulas above; iterator chains would hide them.
#![allow(clippy::needless_range_loop)]

#[path = "planar_chain_fast.rs"]
mod fast;
#[path = "planar_chain_reference.rs"]
mod reference;

use super::chain_link::{DistalLoad, Link, LinkBody, LINK};
use super::joint_extras::{self, JointDrive, JointExtras, Placement};
use super::motor::{winding_states, Windings};
use crate::error::{require_finite, ModelError, ParamError};
use crate::model::spd::require_spd_at_rest;
use crate::model::{Energy, Mechanism, OutputKind};
use crate::scalar::Real;
use crate::schema::{Bound, DefaultRule, Fixed, Param, Params, Schema, Type};
pub(crate) use fast::lanes::{solve_spd_lanes, ChainLanes, LANE_NON_FINITE, LANE_NOT_SPD, LANE_OK};
pub(crate) use fast::ChainKernel;
use fast::KernelWork;
use nalgebra::DMatrix;

/// Per-link constants, computed once.
#[derive(Debug, Clone)]
struct Body {
    length: f64,
    mass: f64,
    first_moment: f64,
    inertia: f64,
    n: usize,
    offset: usize,
    a: Vec<f64>,
    c: Vec<f64>,
    mb: DMatrix<f64>,
    /// `M_b - P`: the modal mass in the `phidot^2` terms, `P` the geometric stiffening per unit
    /// `phidot^2` (zero unless centrifugal stiffening is on).
    mb_spin: DMatrix<f64>,
    k: DMatrix<f64>,
    damping: Vec<f64>,
    tip: Vec<f64>,
    slope: Vec<f64>,
    joint_inertia: f64,
    tip_mass: f64,
    tip_inertia: f64,
    friction: f64,
}

/// A planar chain of `n` links. `q = [n joint angles, modal coordinates link by link]`; one
/// input per actuated joint, in joint order.
#[derive(Debug, Clone)]
pub struct PlanarChain {
    links: Vec<Link>,
    bodies: Vec<Body>,
    gravity: [f64; 2],
    nq: usize,
    /// `(n_links, nq)`: row `i` is the constant gradient of `phi_i`.
    jphi: DMatrix<f64>,
    /// Joint index of each input.
    inputs: Vec<usize>,
    /// The constants of the hot path.
    kernel: ChainKernel,
    centrifugal_stiffening: bool,
    /// The joints' drives: motors, gears, friction, stops ([`JointExtras`]; none by default),
    /// added around the kernel's assembly.
    extras: JointExtras,
}

/// Workspace of a [`PlanarChain`] (no allocation after [`Mechanism::make_data`]).
#[derive(Debug, Clone)]
pub struct PlanarChainData<T> {
    work: KernelWork<T>,
    mass: DMatrix<T>,
    rhs: Vec<T>,
}

impl PlanarChain {
    /// Builds the chain. `gravity` is the gravity vector (m/s^2), e.g. `[0.0, -9.81]`; all link
    /// parameters are checked (errors name `links[i].field`).
    pub fn new(links: Vec<Link>, gravity: [f64; 2]) -> Result<Self, ParamError> {
        Self::build(links, gravity, false)
    }

    /// As [`PlanarChain::new`], with centrifugal stiffening of the flexible links (see the
    /// module docs): link `i`'s modes are stiffened by its own centrifugal load and the pull
    /// of its payload and of the links beyond it, straight, turning at `phidot_i`.
    pub fn with_centrifugal_stiffening(
        links: Vec<Link>,
        gravity: [f64; 2],
    ) -> Result<Self, ParamError> {
        Self::build(links, gravity, true)
    }

    fn build(
        links: Vec<Link>,
        gravity: [f64; 2],
        centrifugal_stiffening: bool,
    ) -> Result<Self, ParamError> {
        if links.is_empty() {
            return Err(ParamError::new("links", "[]", "at least one link"));
        }
        require_finite("gravity[0]", gravity[0])?;
        require_finite("gravity[1]", gravity[1])?;
        let n_links = links.len();
        // The load beyond each link's tip (its payload excluded), the arm straight.
        let mut beyond = vec![DistalLoad::NONE; n_links];
        for i in (0..n_links.saturating_sub(1)).rev() {
            beyond[i] = DistalLoad::at_base_of(&links[i + 1], beyond[i + 1]);
        }
        let mut offset = n_links;
        let mut bodies = Vec::with_capacity(n_links);
        for (i, link) in links.iter().enumerate() {
            link.validate(&format!("links[{i}]"))?;
            let (mp, jp) = (link.tip_mass, link.tip_inertia);
            let body = match &link.body {
                LinkBody::Rigid {
                    mass,
                    length,
                    com,
                    inertia,
                } => Body {
                    length: *length,
                    mass: *mass,
                    first_moment: mass * com,
                    inertia: inertia + mass * com * com,
                    n: 0,
                    offset,
                    a: vec![],
                    c: vec![],
                    mb: DMatrix::zeros(0, 0),
                    mb_spin: DMatrix::zeros(0, 0),
                    k: DMatrix::zeros(0, 0),
                    damping: vec![],
                    tip: vec![],
                    slope: vec![],
                    joint_inertia: link.joint_inertia,
                    tip_mass: mp,
                    tip_inertia: jp,
                    friction: link.joint_friction,
                },
                LinkBody::Flexible(m) => Body {
                    length: m.length(),
                    mass: m.mass(),
                    first_moment: m.first_moment(),
                    inertia: m.inertia(),
                    n: m.n_modes(),
                    offset,
                    a: m.modal_integral().to_vec(),
                    c: m.modal_first_moment().to_vec(),
                    mb: m.modal_mass().clone(),
                    mb_spin: if centrifugal_stiffening {
                        let pull = (mp + beyond[i].mass) * m.length() + beyond[i].first_moment;
                        m.modal_mass() - m.centrifugal_stiffness() - m.slope_gram() * pull
                    } else {
                        m.modal_mass().clone()
                    },
                    k: m.modal_stiffness().clone(),
                    damping: m.modal_damping(mp, jp),
                    tip: m.tip_deflection().to_vec(),
                    slope: m.tip_slope().to_vec(),
                    joint_inertia: link.joint_inertia,
                    tip_mass: mp,
                    tip_inertia: jp,
                    friction: link.joint_friction,
                },
            };
            offset += body.n;
            bodies.push(body);
        }
        let nq = offset;
        let mut jphi = DMatrix::zeros(n_links, nq);
        for i in 0..n_links {
            if i > 0 {
                for col in 0..nq {
                    jphi[(i, col)] = jphi[(i - 1, col)];
                }
                let prev = &bodies[i - 1];
                for k in 0..prev.n {
                    jphi[(i, prev.offset + k)] += prev.slope[k];
                }
            }
            jphi[(i, i)] = 1.0;
        }
        let inputs: Vec<usize> = (0..n_links).filter(|&i| links[i].actuated).collect();
        let kernel = ChainKernel::new(&bodies, &jphi, gravity, nq);
        let extras = JointExtras::new(inputs.len(), &Self::drives(n_links, &inputs, &[]), 0)?;
        let chain = Self {
            links,
            bodies,
            gravity,
            nq,
            jphi,
            inputs,
            kernel,
            centrifugal_stiffening,
            extras,
        };
        require_spd_at_rest(
            &chain,
            "every joint needs inertia about its axis: a rigid link with com = 0 and inertia = 0 \
             needs joint_inertia, a payload inertia or links beyond it; explicit modal data needs \
             modal_first_moment consistent with inertia and modal_mass",
        )?;
        Ok(chain)
    }

    /// The chain with a drive per joint (`drives[i]` for joint `i`, prefix `links[i].` in
    /// errors: motor behind a gear, rotor inertia, Coulomb and Stribeck friction, stops, DC
    /// motor with voltage input, input limits) and `delay` control periods of input delay
    /// ([`joint_extras`]), added around the kernel's assembly. Drives that add nothing leave
    /// the chain as it was, bit for bit.
    pub fn with_drives(mut self, drives: &[JointDrive], delay: usize) -> Result<Self, ParamError> {
        if drives.len() != self.links.len() {
            return Err(ParamError::new(
                "drives",
                format!("{} drives", drives.len()),
                format!("one per joint ({})", self.links.len()),
            ));
        }
        let joints = Self::drives(self.links.len(), &self.inputs, drives);
        self.extras = JointExtras::new(self.inputs.len(), &joints, delay)?;
        Ok(self)
    }

    /// `(prefix, drive, placement)` of each of the `n` joints; `drives` empty for none.
    fn drives(
        n: usize,
        inputs: &[usize],
        drives: &[JointDrive],
    ) -> Vec<(String, JointDrive, Placement)> {
        (0..n)
            .map(|i| {
                (
                    format!("links[{i}]."),
                    drives.get(i).copied().unwrap_or(JointDrive::NONE),
                    Placement {
                        joint: i,
                        motor: i,
                        input: inputs.iter().position(|&j| j == i),
                    },
                )
            })
            .collect()
    }

    /// The motor windings whose currents are states (none without inductance).
    pub fn windings(&self) -> &Windings {
        self.extras.windings()
    }

    /// The joints' drive terms.
    pub fn extras(&self) -> &JointExtras {
        &self.extras
    }

    /// The links.
    pub fn links(&self) -> &[Link] {
        &self.links
    }

    /// Number of links.
    pub fn n_links(&self) -> usize {
        self.links.len()
    }

    /// Gravity vector (m/s^2).
    pub fn gravity(&self) -> [f64; 2] {
        self.gravity
    }

    /// Whether the flexible links have centrifugal stiffening.
    pub fn centrifugal_stiffening(&self) -> bool {
        self.centrifugal_stiffening
    }

    /// Index in `q` of link `i`'s first modal coordinate.
    pub fn modal_offset(&self, i: usize) -> usize {
        self.bodies[i].offset
    }

    /// Joint index of each input (actuated joints in order).
    pub fn actuated_joints(&self) -> &[usize] {
        &self.inputs
    }

    /// The mass matrix `(nq, nq)` and the bias `h(q, qdot)` `(nq,)` in one pass (the two
    /// [`Mechanism`] calls share the kinematics).
    pub fn mass_and_bias<T: Real>(
        &self,
        data: &mut PlanarChainData<T>,
        q: &[T],
        qd: &[T],
        mass: &mut DMatrix<T>,
        bias: &mut [T],
    ) {
        self.kernel.assemble(
            &mut data.work,
            q,
            Some(qd),
            Some(mass.as_mut_slice()),
            Some(bias),
        );
    }

    /// Solves `mass x = rhs` in place, `mass` `(nq, nq)` of a chain (overwritten), `rhs`
    /// `(nq,)`: the results and errors of
    /// [`solve_spd_in_place`](crate::model::spd::solve_spd_in_place), bit for bit, on the flat
    /// storage (the flexible-joint arm's link block uses it too).
    pub fn solve_mass<T: Real>(mass: &mut DMatrix<T>, rhs: &mut [T]) -> Result<(), ModelError> {
        fast::solve_spd_flat(mass.as_mut_slice(), rhs)
    }

    /// The assembly the forward dynamics runs, for the batch engine's SIMD lanes
    /// (`rollout::lanes_chain`): `None` when the forward dynamics adds terms around it, and
    /// the lanes then do not apply.
    pub(crate) fn lane_kernel(&self) -> Option<&ChainKernel> {
        // The lanes run the kernel alone: no drive term, no input saturation or delay.
        (self.extras.is_none() && self.extras.actuation().is_none()).then_some(&self.kernel)
    }

    /// Absolute angle `phi_i` of link `i`'s base frame (rad).
    fn link_angle<T: Real>(&self, q: &[T], i: usize) -> T {
        let mut phi = T::zero();
        for col in 0..self.nq {
            let g = self.jphi[(i, col)];
            if g != 0.0 {
                phi += T::c(g) * q[col];
            }
        }
        phi
    }

    fn tip_deflection<T: Real>(&self, i: usize, q: &[T]) -> T {
        let b = &self.bodies[i];
        let mut w = T::zero();
        for k in 0..b.n {
            w += T::c(b.tip[k]) * q[b.offset + k];
        }
        w
    }

    /// Walks the chain: calls `visit(i, p_i, phi_i)` for every link and returns the chain tip
    /// `p_n` (m).
    fn joint_positions<T: Real>(&self, q: &[T], mut visit: impl FnMut(usize, [T; 2], T)) -> [T; 2] {
        let mut p = [T::zero(), T::zero()];
        for i in 0..self.bodies.len() {
            let phi = self.link_angle(q, i);
            visit(i, p, phi);
            let (s, c) = (phi.sin(), phi.cos());
            let w = self.tip_deflection(i, q);
            let l = T::c(self.bodies[i].length);
            p = [p[0] + l * s + w * c, p[1] - l * c + w * s];
        }
        p
    }

    /// Points `(x, y)` (m) of every deformed link in the base frame, `k >= 2` per link equally
    /// spaced in the undeformed coordinate from joint to tip; `q` is `(nq,)`. For plots.
    pub fn deformed_shape(&self, q: &[f64], k: usize) -> Vec<Vec<[f64; 2]>> {
        let k = k.max(2);
        let mut out = Vec::with_capacity(self.bodies.len());
        self.joint_positions(q, |i, p, phi| {
            let b = &self.bodies[i];
            let (s, c) = phi.sin_cos();
            let delta = &q[b.offset..b.offset + b.n];
            let pts = (0..k)
                .map(|j| {
                    let x = b.length * j as f64 / (k - 1) as f64;
                    let w = match &self.links[i].body {
                        LinkBody::Flexible(m) => m.deflection_at(x, delta),
                        LinkBody::Rigid { .. } => 0.0,
                    };
                    [p[0] + x * s + w * c, p[1] - x * c + w * s]
                })
                .collect();
            out.push(pts);
        });
        out
    }
}

impl Mechanism for PlanarChain {
    type Data<T: Real> = PlanarChainData<T>;

    fn as_planar_chain(&self) -> Option<&PlanarChain> {
        Some(self)
    }

    fn extra_states_parameter(&self) -> (&'static str, String) {
        ("inductance", self.windings().inductances())
    }
    winding_states!();
    fn nq(&self) -> usize {
        self.nq
    }
    fn nu(&self) -> usize {
        self.inputs.len()
    }
    fn n_joints(&self) -> usize {
        self.bodies.len()
    }

    fn make_data<T: Real>(&self) -> PlanarChainData<T> {
        PlanarChainData {
            work: self.kernel.make_work(),
            mass: DMatrix::zeros(self.nq, self.nq),
            rhs: vec![T::zero(); self.nq],
        }
    }

    fn mass_matrix<T: Real>(&self, data: &mut PlanarChainData<T>, q: &[T], out: &mut DMatrix<T>) {
        self.kernel
            .assemble(&mut data.work, q, None, Some(out.as_mut_slice()), None);
        self.extras.add_mass(out);
    }

    fn bias<T: Real>(&self, data: &mut PlanarChainData<T>, q: &[T], qd: &[T], out: &mut [T]) {
        self.kernel
            .assemble(&mut data.work, q, Some(qd), None, Some(out));
        self.extras.add_bias(q, qd, out);
    }

    fn actuation(&self) -> Option<&crate::model::actuation::Actuation> {
        self.extras.actuation()
    }

    fn input_matrix<T: Real>(
        &self,
        _data: &mut PlanarChainData<T>,
        _q: &[T],
        out: &mut DMatrix<T>,
    ) {
        self.extras.input_matrix(out);
    }

    fn forward_dynamics<T: Real>(
        &self,
        data: &mut PlanarChainData<T>,
        q: &[T],
        qd: &[T],
        u: &[T],
        qdd: &mut [T],
    ) -> Result<(), ModelError> {
        let PlanarChainData { work, mass, rhs } = data;
        self.kernel.assemble(
            work,
            q,
            Some(qd),
            Some(mass.as_mut_slice()),
            Some(rhs.as_mut_slice()),
        );
        self.extras.add_mass(mass);
        self.extras.add_bias(q, qd, rhs);
        for (o, h) in qdd.iter_mut().zip(rhs.iter()) {
            *o = -*h;
        }
        // The gains are exactly 1 without gears or motors: `1 * u` is `u`, bit for bit.
        self.extras.add_inputs(u, qdd);
        fast::solve_spd_flat(mass.as_mut_slice(), qdd)
    }

    fn energy<T: Real>(&self, data: &mut PlanarChainData<T>, q: &[T], qd: &[T]) -> Energy<T> {
        let PlanarChainData { work, mass, .. } = data;
        self.kernel
            .assemble(work, q, None, Some(mass.as_mut_slice()), None);
        let half = T::c(0.5);
        let mut kinetic = T::zero();
        for r in 0..self.nq {
            for col in 0..self.nq {
                kinetic += qd[r] * mass[(r, col)] * qd[col];
            }
        }
        kinetic *= half;
        // Potential: -g . (m p_i + R sigma_i) - m_p g . p_{i+1} + 1/2 delta^T K delta.
        let g = [T::c(self.gravity[0]), T::c(self.gravity[1])];
        let mut potential = T::zero();
        let tip = self.joint_positions(q, |i, p, phi| {
            let b = &self.bodies[i];
            let (s, c) = (phi.sin(), phi.cos());
            let mut a_delta = T::zero();
            let mut elastic = T::zero();
            for k in 0..b.n {
                a_delta += T::c(b.a[k]) * q[b.offset + k];
                for l in 0..b.n {
                    elastic += q[b.offset + k] * T::c(b.k[(k, l)]) * q[b.offset + l];
                }
            }
            let sm = T::c(b.first_moment);
            let com = [
                T::c(b.mass) * p[0] + sm * s + a_delta * c,
                T::c(b.mass) * p[1] - sm * c + a_delta * s,
            ];
            potential += half * elastic - (g[0] * com[0] + g[1] * com[1]);
            if i > 0 {
                let mp = T::c(self.bodies[i - 1].tip_mass);
                potential -= mp * (g[0] * p[0] + g[1] * p[1]);
            }
        });
        let mp = T::c(self.bodies[self.bodies.len() - 1].tip_mass);
        potential -= mp * (g[0] * tip[0] + g[1] * tip[1]);
        let mut e = Energy { kinetic, potential };
        self.extras.add_energy(q, qd, &mut e);
        e
    }

    fn dissipated_power<T: Real>(&self, _data: &mut PlanarChainData<T>, q: &[T], qd: &[T]) -> T {
        let mut p = T::zero();
        for (i, b) in self.bodies.iter().enumerate() {
            p += T::c(b.friction) * qd[i] * qd[i];
            for k in 0..b.n {
                p += T::c(b.damping[k]) * qd[b.offset + k] * qd[b.offset + k];
            }
        }
        if !self.extras.is_none() {
            p += self.extras.dissipated_power(q, qd);
        }
        p
    }

    fn output_len(&self, kind: OutputKind) -> Option<usize> {
        match kind {
            OutputKind::Joint | OutputKind::Point(_) => Some(self.bodies.len()),
            OutputKind::TipPosition => Some(2),
        }
    }

    fn output<T: Real>(
        &self,
        _data: &mut PlanarChainData<T>,
        kind: OutputKind,
        q: &[T],
        out: &mut [T],
    ) {
        match kind {
            OutputKind::Joint => out.copy_from_slice(&q[..self.bodies.len()]),
            OutputKind::Point(alpha) => {
                for i in 0..self.bodies.len() {
                    out[i] = q[i] + T::c(alpha / self.bodies[i].length) * self.tip_deflection(i, q);
                }
            }
            OutputKind::TipPosition => {
                let p = self.joint_positions(q, |_, _, _| {});
                out[0] = p[0];
                out[1] = p[1];
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Parameters described once (see `crate::schema`).

/// The gravity vector of the chain models, default `(0, -9.81)` (`docs/design.md`).
pub(crate) const CHAIN_GRAVITY: Param = Param {
    name: "gravity",
    unit: "m/s^2",
    doc: "gravity vector in the plane; (0, -9.81) on Earth, (0, 0) horizontal",
    ty: Type::Vector2,
    bound: Bound::Finite,
    default: DefaultRule::Value(Fixed::Vector2([0.0, -9.81])),
};

/// The model-level drive parameters of the chain models ([`joint_extras::model_params`]).
pub(crate) const CHAIN_DRIVE: [Param; 3] = joint_extras::model_params();

/// The drive of every joint of a map resolved by a schema with `links` tables holding
/// [`joint_extras::joint_params`] and the model-level [`CHAIN_DRIVE`]:
/// `(drives, input_delay)`.
pub(crate) fn drives_from_params(p: &Params) -> Result<(Vec<JointDrive>, usize), ParamError> {
    let (smoothing, voltage, delay) = joint_extras::model_settings(p)?;
    let drives = p
        .tables("links")?
        .iter()
        .map(|t| JointDrive::from_params(t, smoothing, voltage))
        .collect::<Result<Vec<_>, _>>()?;
    Ok((drives, delay))
}

/// The chain of rigid and flexible links.
pub static PLANAR_CHAIN: Schema = Schema {
    kind: "planar_chain",
    title: "PlanarChain",
    doc: "a planar chain of rigid and flexible links (assumed modes per link), any pattern of \
          actuated and passive joints",
    params: &[
        Param {
            name: "links",
            unit: "",
            doc: "the links from the base out, each with its joint and tip payload",
            ty: Type::Tables(&LINK),
            bound: Bound::None,
            default: DefaultRule::Required,
        },
        CHAIN_GRAVITY,
        Param {
            name: "centrifugal_stiffening",
            unit: "",
            doc: "stiffen each flexible link by the centrifugal pull of its own mass, its payload \
                  and the links beyond it, straight, turning with the link's base (off: not \
                  validated for chains; the single flexible_link has it on)",
            ty: Type::Bool,
            bound: Bound::None,
            default: DefaultRule::Value(Fixed::Bool(false)),
        },
        CHAIN_DRIVE[0],
        CHAIN_DRIVE[1],
        CHAIN_DRIVE[2],
    ],
    presets: &[],
    input_names: &["joint {joint} torque"],
};

/// The links of a map resolved by a schema with a `links` table list. Built from the tip
/// inwards: each link's `clamped_mass` shapes carry the whole distal load (see
/// [`DistalLoad`]).
pub(crate) fn links_from_params(p: &Params) -> Result<Vec<Link>, ParamError> {
    let tables = p.tables("links")?;
    let mut links = Vec::with_capacity(tables.len());
    let mut beyond = DistalLoad::NONE;
    for (i, t) in tables.iter().enumerate().rev() {
        let link = Link::from_params_with(t, &format!("links[{i}]."), beyond)?;
        beyond = DistalLoad::at_base_of(&link, beyond);
        links.push(link);
    }
    links.reverse();
    Ok(links)
}

impl PlanarChain {
    /// Builds the chain from a map resolved by [`PLANAR_CHAIN`].
    pub fn from_params(p: &Params) -> Result<Self, ParamError> {
        let (drives, delay) = drives_from_params(p)?;
        Self::build(
            links_from_params(p)?,
            p.vector2("gravity")?,
            p.boolean("centrifugal_stiffening")?,
        )?
        .with_drives(&drives, delay)
    }
}
