//! Energy-based swing-up of a two-link arm with one actuated joint (Acrobot).
//!
//! The law is the variant in R. Tedrake, *Underactuated Robotics*, ch. 3 "Acrobots, Cart-Poles,
//! and Quadrotors", section "Swing-up control / Energy shaping / Acrobot", which summarises
//! Spong's energy-pumping controllers (Spong 1994 IROS; Spong 1995 IEEE Control Systems
//! Magazine 15(1) "The swing up control problem for the Acrobot"; Spong 1996):
//!
//! ```text
//! E~    = E(x) - E_d,            E_d = E(x_top) (total energy at the upright, at rest)
//! u_bar = qd_p E~                (qd_p: passive joint rate, the Acrobot's shoulder)
//! v     = -k1 q_a - k2 qd_a + k3 u_bar     (q_a: actuated joint angle, wrapped to [-pi, pi))
//! tau   = Mbar v + hbar          (collocated PFL: qdd_a = v exactly)
//! u     = clamp(tau / n, -u_max, u_max)
//! ```
//!
//! `n` is the input's gain (the one nonzero entry of the input matrix column, `B = n e_a`:
//! 1 for a direct drive, the gear, or a DC motor's `n K_t / R` with voltage input), so `u_max`
//! is in the input's units (N m of motor torque, or V).
//!
//! Spong's 1995 paper passes `u_bar` through a saturation (and uses arctan in its pumping
//! variant); Tedrake's form above has none, and neither has this implementation. The PD terms
//! keep the elbow near straight; the `k3` term pumps energy towards the homoclinic orbit
//! through the upright. Nothing here balances: combine with a
//! [`Switching`](super::Switching) to an LQR [`StateFeedback`](super::StateFeedback) catch.
//! The torque limit makes `qdd_a = v` hold only while `|tau| <= u_max`.
//!
//! Tested gains (`tests/control_swing_up.rs`, `TwoLinkParams::spong1995()`): `k1 = 20 /s^2`,
//! `k2 = 5 /s`, `k3 = 10 /(J s)`, `u_max = 20 N m`, caught by LQR (`Q = diag(10, 10, 1, 1)`,
//! `R = 1`, saturated at the same 20 N m) once `x~' P x~ <= 1000` (`P` the Riccati solution,
//! angle errors wrapped): 256 / 256 perturbed hanging starts balanced within 20 s, caught
//! after ~2 s. Larger `k1` (50) with `u_max = 20` did markedly worse (137 / 256 with `k3 = 5`).

use super::linalg::check_len;
use super::pfl::{PflWork, Split};
use super::{wrap_angle, ControlFault, Controller, ControllerInstance};
use crate::error::{require_finite, require_non_negative, require_positive, ParamError};
use crate::model::Mechanism;

/// Energy swing-up for a two-coordinate arm with one input (see module docs).
#[derive(Debug, Clone)]
pub struct EnergySwingUp<M: Mechanism> {
    model: M,
    split: Split,
    k1: f64,
    k2: f64,
    k3: f64,
    u_max: f64,
    e_desired: f64,
}

impl<M: Mechanism> EnergySwingUp<M> {
    /// `q_top` `(2,)`: the configuration whose energy at rest is the target (the upright,
    /// `[pi, 0]`); `k1` (1/s^2) and `k2` (1/s) the elbow PD gains, `k3` the pumping gain
    /// (1/(J s)); `u_max > 0` the torque limit (N m). Needs `nq = 2`, `nu = 1`.
    pub fn new(
        model: M,
        q_top: &[f64],
        k1: f64,
        k2: f64,
        k3: f64,
        u_max: f64,
    ) -> Result<Self, ParamError> {
        if model.nq() != 2 || model.nu() != 1 {
            return Err(ParamError::new(
                "model",
                format!("nq = {}, nu = {}", model.nq(), model.nu()),
                "a two-coordinate arm with one actuated joint (Acrobot or Pendubot)",
            ));
        }
        check_len("q_top", q_top.len(), 2, "shape (2,)")?;
        require_finite("q_top[0]", q_top[0])?;
        require_finite("q_top[1]", q_top[1])?;
        require_non_negative("k1", k1)?;
        require_non_negative("k2", k2)?;
        require_non_negative("k3", k3)?;
        require_positive("u_max", u_max)?;
        let split = Split::of(&model)?;
        let mut data = model.make_data::<f64>();
        let e_desired = model.energy(&mut data, q_top, &[0.0, 0.0]).total();
        Ok(Self {
            model,
            split,
            k1,
            k2,
            k3,
            u_max,
            e_desired,
        })
    }

    /// Target energy `E_d` (J).
    pub fn desired_energy(&self) -> f64 {
        self.e_desired
    }
}

struct SwingUpInstance<'a, M: Mechanism> {
    c: &'a EnergySwingUp<M>,
    work: PflWork<M>,
    v: [f64; 1],
    fault: Option<ControlFault>,
}

impl<M: Mechanism> ControllerInstance for SwingUpInstance<'_, M> {
    fn reset(&mut self, _rollout: usize, _x0: &[f64]) {
        self.fault = None;
    }
    fn control(&mut self, k: usize, t: f64, x: &[f64], u: &mut [f64]) {
        let c = self.c;
        let (q, qd) = x.split_at(2);
        let (a, p) = (c.split.act[0], c.split.pas[0]);
        let e = c.model.energy(&mut self.work.ws.data, q, qd).total() - c.e_desired;
        let u_bar = qd[p] * e;
        self.v[0] = -c.k1 * wrap_angle(q[a]) - c.k2 * qd[a] + c.k3 * u_bar;
        match self.work.collocated(&c.model, &c.split, q, qd, &self.v, u) {
            Ok(()) => u[0] = u[0].clamp(-c.u_max, c.u_max),
            Err(err) => {
                u[0] = f64::NAN;
                self.fault.get_or_insert(ControlFault { k, t, error: err });
            }
        }
    }
    fn fault(&self) -> Option<ControlFault> {
        self.fault
    }
}

impl<M: Mechanism> Controller for EnergySwingUp<M> {
    fn nx(&self) -> usize {
        4
    }
    fn nu(&self) -> usize {
        1
    }
    fn instance(&self) -> Box<dyn ControllerInstance + '_> {
        Box::new(SwingUpInstance {
            c: self,
            work: PflWork::new(&self.model, &self.split),
            v: [0.0],
            fault: None,
        })
    }
}

use super::registry::{Bound, Built, KindSpec, ParamDefault, ParamSpec, ParamType, Params};

/// Registry description of [`EnergySwingUp`].
pub const ENERGY_SWING_UP: KindSpec = KindSpec {
    name: "energy_swing_up",
    doc: "Energy swing-up of the Acrobot (Tedrake's form of Spong's law) with a torque limit; \
          defaults are the gains tested on Spong's Acrobot.",
    needs_model: true,
    params: &[
        ParamSpec::new(
            "q_top",
            ParamType::Vector,
            "rad",
            "the upright joint angles (2,)",
        )
        .default(ParamDefault::Optional),
        ParamSpec::new("k1", ParamType::Real, "1/s^2", "elbow angle gain")
            .default(ParamDefault::Real(20.0))
            .bound(Bound::AtLeast(0.0)),
        ParamSpec::new("k2", ParamType::Real, "1/s", "elbow rate gain")
            .default(ParamDefault::Real(5.0))
            .bound(Bound::AtLeast(0.0)),
        ParamSpec::new("k3", ParamType::Real, "1/(J s)", "energy pumping gain")
            .default(ParamDefault::Real(10.0))
            .bound(Bound::AtLeast(0.0)),
        ParamSpec::new("u_max", ParamType::Real, "N m", "torque limit")
            .default(ParamDefault::Real(20.0))
            .bound(Bound::Above(0.0)),
    ],
};

/// `q_top`, `(pi, 0)` where omitted.
fn q_top(p: &Params) -> Result<Vec<f64>, ParamError> {
    if p.has("q_top") {
        p.vector("q_top")
    } else {
        Ok(vec![std::f64::consts::PI, 0.0])
    }
}

/// Builds [`ENERGY_SWING_UP`] for `model`.
pub fn build_energy_swing_up<M: Mechanism + Clone + 'static>(
    model: &M,
    p: &Params,
) -> Result<Built, ParamError> {
    Ok(Built::new(EnergySwingUp::new(
        model.clone(),
        &q_top(p)?,
        p.real("k1")?,
        p.real("k2")?,
        p.real("k3")?,
        p.real("u_max")?,
    )?))
}
