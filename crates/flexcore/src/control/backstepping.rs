//! Backstepping: (a) the seed's sketch for the Acrobot, implemented faithfully, and (b) full
//! backstepping where it is valid, the single-link flexible-joint arm in strict-feedback form.
//!
//! # (a) The seed's design ([`SeedBackstepping`])
//!
//! The seed's equilibrium `theta = 0` is our upright `theta = (pi, 0)` (docs/design.md, slip 1), so
//! its errors are, with angle errors wrapped to `[-pi, pi)`:
//!
//! ```text
//! e1 = theta1 - pi              alpha1 = k1 e1
//! e2 = e1' + alpha1 = theta1' + k1 e1
//! alpha2 = k2 e2 + d(alpha1)/dt = k2 e2 + k1 theta1'
//! e3 = theta2                   alpha3 = -k3 e3
//! e4 = theta2' - alpha3 = theta2' + k3 e3
//! tau = k4 e4 + dynamic compensation
//! ```
//!
//! The seed computes `alpha1`, `alpha2` for link 1 but its final law does not use them (link 1
//! has no actuator); they are exposed by [`SeedBackstepping::virtual_controls`] for logging.
//! The "dynamic compensation" is the collocated PFL law that imposes a commanded acceleration
//! on joint 2, `tau = Mbar22 v + hbar2` (slip 4: the seed's `-M^-1 (C + G)` is an acceleration).
//! The commanded acceleration is the backstepping step for the `(e3, e4)` subsystem:
//! `e3' = e4 - k3 e3`, `e4' = theta2'' + k3 theta2'`; with
//! `v = -k3 theta2' - e3 - k4 e4` the subsystem obeys `e4' = -e3 - k4 e4`, and
//! `V34 = (e3^2 + e4^2)/2` has `V34' = -k3 e3^2 - k4 e4^2`. Sign convention: we write errors as
//! actual minus target (as the seed's `e1 = theta1`), so the restoring term is `-k4 e4` inside
//! `v`; the seed's `+k4 e4` matches its computed-torque convention `e = q_r - q`.
//!
//! What it does (docs/design.md, slip 5): this is PD on link 2 over feedback linearization. Link 2
//! converges; link 1 is left to its zero dynamics for the output `theta2`, with `theta2 = 0`
//! frozen: `M11(0) theta1'' + G1(theta1, 0) = 0`, for the seed's arm
//! `20 phi1'' - 160 sin phi1 = 0` about the upright, unstable with rate `sqrt(8) = 2.83 /s`.
//! (The seed's `12 th2'' - 80 th2 = 0`, rate `2.58 /s`, is the zero dynamics of the *other*
//! output, `theta1`: what non-collocated PFL holding `theta1 = pi` leaves to link 2.)
//! The logged `V = (e1^2 + e2^2 + e3^2 + e4^2)/2` ([`SeedBackstepping::lyapunov`]) therefore
//! grows: it is not a Lyapunov function of this closed loop.
//!
//! # (b) The flexible-joint arm ([`FlexibleJointBackstepping`])
//!
//! Spong (1987), "Modeling and control of elastic joint robots", J. Dyn. Sys. Meas. Control
//! 109(4): a link (inertia `I` about the joint, gravity torque `m g l sin q1`, `q1` from the
//! downward vertical) driven through a torsional spring `k` by a motor (rotor inertia `J`,
//! angle `q2`, torque `u`):
//!
//! ```text
//! I q1'' + m g l sin q1 + k (q1 - q2) = 0,     J q2'' - k (q1 - q2) = u.
//! ```
//!
//! With `x1 = q1, x2 = q1', x3 = q2, x4 = q2'` (in flexarm's state vector
//! `x = [q1, q2, q1', q2']`: `x1 = x[0], x2 = x[2], x3 = x[1], x4 = x[3]`), `a = m g l / I`,
//! `b = k / I`, the system is in strict-feedback form:
//! `x1' = x2, x2' = -a sin x1 - b (x1 - x3), x3' = x4, x4' = (k/J)(x1 - x3) + u/J`, each state
//! entering the previous equation affinely with a non-vanishing coefficient (`1, b, 1, 1/J`).
//! For a set point `q1 = r`:
//!
//! ```text
//! z1 = x1 - r
//! z2 = x2 - alpha1,  alpha1 = -c1 z1
//! z3 = x3 - alpha2,  alpha2 = x1 + (a sin x1 - c1 x2 - z1 - c2 z2) / b
//! z4 = x4 - alpha3,  alpha3 = alpha2' - b z2 - c3 z3
//! u  = -k (x1 - x3) + J (alpha3' - z3 - c4 z4)
//! ```
//!
//! where `alpha2' = (d alpha2/d x1) x2 + (d alpha2/d x2) x2'` is explicit and `alpha3'` is the
//! derivative of `alpha3(x1, x2, x3)` along the vector field, computed exactly with one
//! forward-mode dual-number pass (no allocation).
//!
//! **Proof sketch.** Substituting, the closed loop in `z` coordinates is
//! `z1' = -c1 z1 + z2`, `z2' = -z1 - c2 z2 + b z3`, `z3' = -b z2 - c3 z3 + z4`,
//! `z4' = -z3 - c4 z4`: a skew-symmetric coupling plus `-diag(c)`. With
//! `V = (z1^2 + z2^2 + z3^2 + z4^2)/2` the cross terms cancel pairwise and
//! `V' = -(c1 z1^2 + c2 z2^2 + c3 z3^2 + c4 z4^2) <= -2 min(c) V`, so `z -> 0` exponentially
//! and globally (the map `x -> z` is a global diffeomorphism: each `z_i` is `x_i` minus a
//! smooth function of the previous states), hence `x -> (r, 0, r + (m g l / k) sin r, 0)`.

use super::pfl::{PflWork, Split};
use super::{wrap_angle, ControlFault, Controller, ControllerInstance};
use crate::error::{require_finite, require_non_negative, require_positive, ParamError};
use crate::model::Mechanism;
use crate::scalar::Real;
use num_dual::Dual64;
use std::f64::consts::PI;

/// The seed's backstepping sketch on an Acrobot (see module docs, part (a)).
#[derive(Debug, Clone)]
pub struct SeedBackstepping<M: Mechanism> {
    model: M,
    split: Split,
    k: [f64; 4],
}

impl<M: Mechanism> SeedBackstepping<M> {
    /// Gains `k1..k4 > 0` (1/s each); the model must be a two-link arm actuated at the elbow
    /// only (`nq = 2`, input on coordinate 1).
    pub fn new(model: M, k1: f64, k2: f64, k3: f64, k4: f64) -> Result<Self, ParamError> {
        let split = Split::of(&model)?;
        if model.nq() != 2 || split.act != [1] {
            return Err(ParamError::new(
                "model",
                format!("nq = {}, actuated coordinates {:?}", model.nq(), split.act),
                "an Acrobot: two coordinates, the elbow (coordinate 1) actuated",
            ));
        }
        require_positive("k1", k1)?;
        require_positive("k2", k2)?;
        require_positive("k3", k3)?;
        require_positive("k4", k4)?;
        Ok(Self {
            model,
            split,
            k: [k1, k2, k3, k4],
        })
    }

    /// `[e1, e2, e3, e4]` at `x = [theta1, theta2, theta1', theta2']`.
    pub fn errors(&self, x: &[f64]) -> [f64; 4] {
        let [k1, _, k3, _] = self.k;
        let e1 = wrap_angle(x[0] - PI);
        let e3 = wrap_angle(x[1]);
        [e1, x[2] + k1 * e1, e3, x[3] + k3 * e3]
    }

    /// `[alpha1, alpha2, alpha3]` as the seed defines them.
    pub fn virtual_controls(&self, x: &[f64]) -> [f64; 3] {
        let [k1, k2, k3, _] = self.k;
        let e = self.errors(x);
        [k1 * e[0], k2 * e[1] + k1 * x[2], -k3 * e[2]]
    }

    /// `V = (e1^2 + e2^2 + e3^2 + e4^2) / 2`.
    pub fn lyapunov(&self, x: &[f64]) -> f64 {
        self.errors(x).iter().map(|e| 0.5 * e * e).sum()
    }

    /// Commanded elbow acceleration `v = -k3 theta2' - e3 - k4 e4` (rad/s^2).
    pub fn commanded_acceleration(&self, x: &[f64]) -> f64 {
        let e = self.errors(x);
        -self.k[2] * x[3] - e[2] - self.k[3] * e[3]
    }
}

struct SeedInstance<'a, M: Mechanism> {
    c: &'a SeedBackstepping<M>,
    work: PflWork<M>,
    v: [f64; 1],
    fault: Option<ControlFault>,
}

impl<M: Mechanism> ControllerInstance for SeedInstance<'_, M> {
    fn reset(&mut self, _rollout: usize, _x0: &[f64]) {
        self.fault = None;
    }
    fn control(&mut self, k: usize, t: f64, x: &[f64], u: &mut [f64]) {
        let c = self.c;
        self.v[0] = c.commanded_acceleration(x);
        let (q, qd) = x.split_at(2);
        if let Err(e) = self.work.collocated(&c.model, &c.split, q, qd, &self.v, u) {
            u[0] = f64::NAN;
            self.fault.get_or_insert(ControlFault { k, t, error: e });
        }
    }
    fn fault(&self) -> Option<ControlFault> {
        self.fault
    }
}

impl<M: Mechanism> Controller for SeedBackstepping<M> {
    fn nx(&self) -> usize {
        4
    }
    fn nu(&self) -> usize {
        1
    }
    fn instance(&self) -> Box<dyn ControllerInstance + '_> {
        Box::new(SeedInstance {
            c: self,
            work: PflWork::new(&self.model, &self.split),
            v: [0.0],
            fault: None,
        })
    }
}

/// Parameters of Spong's single-link flexible-joint arm (SI units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlexibleJointParams {
    /// Link inertia about the joint `I` (kg m^2).
    pub link_inertia: f64,
    /// Motor rotor inertia `J` (kg m^2).
    pub motor_inertia: f64,
    /// Joint stiffness `k` (N m/rad).
    pub stiffness: f64,
    /// Gravity torque amplitude `m g l` (N m); 0 in a horizontal plane.
    pub mgl: f64,
}

/// Full 4-step backstepping for the flexible-joint arm (see module docs, part (b)).
/// State `x = [q1 (link), q2 (motor), q1', q2']`, input the motor torque (N m).
#[derive(Debug, Clone)]
pub struct FlexibleJointBackstepping {
    p: FlexibleJointParams,
    c: [f64; 4],
    r: f64,
}

impl FlexibleJointBackstepping {
    /// `gains = [c1, c2, c3, c4]`, each `> 0` (1/s); `q1_ref` the link set point (rad).
    pub fn new(
        params: FlexibleJointParams,
        gains: [f64; 4],
        q1_ref: f64,
    ) -> Result<Self, ParamError> {
        require_positive("link_inertia", params.link_inertia)?;
        require_positive("motor_inertia", params.motor_inertia)?;
        require_positive("stiffness", params.stiffness)?;
        require_non_negative("mgl", params.mgl)?;
        for (i, g) in gains.iter().enumerate() {
            require_positive(&format!("gains[{i}]"), *g)?;
        }
        require_finite("q1_ref", q1_ref)?;
        Ok(Self {
            p: params,
            c: gains,
            r: q1_ref,
        })
    }

    /// The closed loop's equilibrium `x = [r, r + (m g l / k) sin r, 0, 0]`.
    pub fn equilibrium(&self) -> [f64; 4] {
        [
            self.r,
            self.r + self.p.mgl / self.p.stiffness * self.r.sin(),
            0.0,
            0.0,
        ]
    }

    /// `(z1, z2, z3, alpha3)` as functions of `(x1, x2, x3)`, over any scalar.
    fn stages<T: Real>(&self, x1: T, x2: T, x3: T) -> (T, T, T, T) {
        let [c1, c2, c3, _] = self.c.map(T::c);
        let a = T::c(self.p.mgl / self.p.link_inertia);
        let b = T::c(self.p.stiffness / self.p.link_inertia);
        let (s1, co1) = x1.sin_cos();
        let z1 = x1 - T::c(self.r);
        let z2 = x2 + c1 * z1;
        let alpha2 = x1 + (a * s1 - c1 * x2 - z1 - c2 * z2) / b;
        let z3 = x3 - alpha2;
        let f2 = -a * s1 - b * (x1 - x3);
        let d1 = T::one() + (a * co1 - T::one() - c1 * c2) / b;
        let d2 = -(c1 + c2) / b;
        let alpha2_dot = d1 * x2 + d2 * f2;
        let alpha3 = alpha2_dot - b * z2 - c3 * z3;
        (z1, z2, z3, alpha3)
    }

    /// `[z1, z2, z3, z4]` at `x = [q1, q2, q1', q2']`.
    pub fn z(&self, x: &[f64]) -> [f64; 4] {
        let (z1, z2, z3, alpha3) = self.stages(x[0], x[2], x[1]);
        [z1, z2, z3, x[3] - alpha3]
    }

    /// `V = sum z_i^2 / 2`.
    pub fn lyapunov(&self, x: &[f64]) -> f64 {
        self.z(x).iter().map(|z| 0.5 * z * z).sum()
    }

    /// `V' = -sum c_i z_i^2` under the continuous-time law.
    pub fn lyapunov_rate(&self, x: &[f64]) -> f64 {
        let z = self.z(x);
        -(0..4).map(|i| self.c[i] * z[i] * z[i]).sum::<f64>()
    }

    /// The control law `u(x)` (N m).
    pub fn torque(&self, x: &[f64]) -> f64 {
        let (x1, x2, x3, x4) = (x[0], x[2], x[1], x[3]);
        let a = self.p.mgl / self.p.link_inertia;
        let b = self.p.stiffness / self.p.link_inertia;
        let f2 = -a * x1.sin() - b * (x1 - x3);
        let (_, _, z3, alpha3) = self.stages(x1, x2, x3);
        // alpha3' along the flow: one dual pass with tangent (x1', x2', x3') = (x2, f2, x4).
        let (_, _, _, d) = self.stages(
            Dual64::new(x1, x2),
            Dual64::new(x2, f2),
            Dual64::new(x3, x4),
        );
        let alpha3_dot = d.eps;
        let z4 = x4 - alpha3;
        -self.p.stiffness * (x1 - x3) + self.p.motor_inertia * (alpha3_dot - z3 - self.c[3] * z4)
    }
}

struct FlexJointInstance<'a>(&'a FlexibleJointBackstepping);

impl ControllerInstance for FlexJointInstance<'_> {
    fn reset(&mut self, _rollout: usize, _x0: &[f64]) {}
    fn control(&mut self, _k: usize, _t: f64, x: &[f64], u: &mut [f64]) {
        u[0] = self.0.torque(x);
    }
}

impl Controller for FlexibleJointBackstepping {
    fn nx(&self) -> usize {
        4
    }
    fn nu(&self) -> usize {
        1
    }
    fn instance(&self) -> Box<dyn ControllerInstance + '_> {
        Box::new(FlexJointInstance(self))
    }
}

use super::registry::{Bound, Built, KindSpec, ParamDefault, ParamSpec, ParamType, Params};
use crate::model::flexible_joint::FlexibleJointArm;
use std::sync::Arc;

/// Registry description of [`SeedBackstepping`].
pub const SEED_BACKSTEPPING: KindSpec = KindSpec {
    name: "seed_backstepping",
    doc: "The seed's backstepping sketch for the Acrobot, as written (regulates theta2 only; \
          cannot balance). Carries lyapunov and errors [e1, e2, e3, e4].",
    needs_model: true,
    params: &[
        ParamSpec::new("k1", ParamType::Real, "1/s", "e2 = theta1' + k1 e1")
            .default(ParamDefault::Real(1.0))
            .bound(Bound::Above(0.0)),
        ParamSpec::new(
            "k2",
            ParamType::Real,
            "1/s",
            "link-1 step gain (unused: link 1 has no actuator)",
        )
        .default(ParamDefault::Real(1.0))
        .bound(Bound::Above(0.0)),
        ParamSpec::new("k3", ParamType::Real, "1/s", "e4 = theta2' + k3 e3")
            .default(ParamDefault::Real(10.0))
            .bound(Bound::Above(0.0)),
        ParamSpec::new("k4", ParamType::Real, "1/s", "tau = k4 e4 + compensation")
            .default(ParamDefault::Real(10.0))
            .bound(Bound::Above(0.0)),
    ],
};

/// Builds [`SEED_BACKSTEPPING`] for `model`.
pub fn build_seed_backstepping<M: Mechanism + Clone + 'static>(
    model: &M,
    p: &Params,
) -> Result<Built, ParamError> {
    let c = Arc::new(SeedBackstepping::new(
        model.clone(),
        p.real("k1")?,
        p.real("k2")?,
        p.real("k3")?,
        p.real("k4")?,
    )?);
    let (cv, ce) = (c.clone(), c.clone());
    Ok(Built {
        controller: c,
        lyapunov: Some(Arc::new(move |x| cv.lyapunov(x))),
        errors: Some((4, Arc::new(move |x| ce.errors(x).to_vec()))),
    })
}

/// Registry description of [`FlexibleJointBackstepping`].
pub const FLEXIBLE_JOINT_BACKSTEPPING: KindSpec = KindSpec {
    name: "flexible_joint_backstepping",
    doc: "Full backstepping for Spong's single-link flexible-joint arm; global exponential \
          convergence. Carries lyapunov and errors z.",
    needs_model: false,
    params: &[
        ParamSpec::new("link_inertia", ParamType::Real, "kg m^2", "link inertia I")
            .bound(Bound::Above(0.0)),
        ParamSpec::new(
            "motor_inertia",
            ParamType::Real,
            "kg m^2",
            "motor rotor inertia J",
        )
        .bound(Bound::Above(0.0)),
        ParamSpec::new("stiffness", ParamType::Real, "N m/rad", "joint stiffness k")
            .bound(Bound::Above(0.0)),
        ParamSpec::new(
            "mgl",
            ParamType::Real,
            "N m",
            "gravity torque amplitude m g l",
        )
        .bound(Bound::AtLeast(0.0)),
        ParamSpec::new(
            "gains",
            ParamType::Vector,
            "1/s",
            "(c1, c2, c3, c4), each > 0",
        )
        .bound(Bound::Above(0.0)),
        ParamSpec::new("q1_ref", ParamType::Real, "rad", "link set point")
            .default(ParamDefault::Real(0.0))
            .bound(Bound::Finite),
    ],
};

/// The plant [`FLEXIBLE_JOINT_BACKSTEPPING`] is designed for, checked when the law meets its
/// model (`control::build_for`): a single-link [`FlexibleJointArm`], state `[q1, q2, q1', q2']`.
/// Another model of the same sizes (an Acrobot) has another state, so the family is checked.
pub fn check_flexible_joint_model<M: Mechanism + 'static>(model: &M) -> Result<(), ParamError> {
    let is_arm = (model as &dyn std::any::Any).is::<FlexibleJointArm>();
    if is_arm && model.nx() == 4 && model.nu() == 1 {
        return Ok(());
    }
    let path = std::any::type_name::<M>();
    let path = path.split('<').next().unwrap_or(path);
    let name = path.rsplit("::").next().unwrap_or(path);
    Err(ParamError::new(
        "flexible_joint_backstepping.model",
        format!("a {name} with nx = {}, nu = {}", model.nx(), model.nu()),
        "a single-link FlexibleJointArm (nx = 4, nu = 1)",
    ))
}

/// Builds [`FLEXIBLE_JOINT_BACKSTEPPING`].
pub fn build_flexible_joint_backstepping(p: &Params) -> Result<Built, ParamError> {
    let g = p.vector("gains")?;
    let gains: [f64; 4] = g.as_slice().try_into().map_err(|_| {
        ParamError::new(
            "gains",
            format!("{} entries", g.len()),
            "4 entries (c1, c2, c3, c4)",
        )
    })?;
    let params = FlexibleJointParams {
        link_inertia: p.real("link_inertia")?,
        motor_inertia: p.real("motor_inertia")?,
        stiffness: p.real("stiffness")?,
        mgl: p.real("mgl")?,
    };
    let c = Arc::new(FlexibleJointBackstepping::new(
        params,
        gains,
        p.real("q1_ref")?,
    )?);
    let (cv, ce) = (c.clone(), c.clone());
    Ok(Built {
        controller: c,
        lyapunov: Some(Arc::new(move |x| cv.lyapunov(x))),
        errors: Some((4, Arc::new(move |x| ce.z(x).to_vec()))),
    })
}
