//! Collocated joint PD with optional gravity compensation, and the joint PD with tip-deflection
//! feedback of a flexible link (a state feedback whose gain is designed here).

use super::linalg::{actuated_coordinates, check_len, check_non_negative_all, ModelWork};
use super::reference::Reference;
use super::{Controller, ControllerInstance};
use crate::error::ParamError;
use crate::model::Mechanism;

/// `u_k = Kp_k (q_r,k - q_a(k)) + Kd_k (qd_r,k - qd_a(k)) [+ h(q, 0)_a(k)]` for each input `k`,
/// where `a(k)` is the joint input `k` drives (from the model's `B`).
///
/// The gravity torque `h(q, 0)` is the model's bias at zero velocity restricted to the
/// actuated joints: gravity on a rigid arm; on a flexible arm evaluated at the full `q`
/// (joint angles and modal coordinates), whose joint rows carry gravity (and no stiffness for
/// clamped modes). Works on any [`Mechanism`] with joint torque inputs.
#[derive(Debug, Clone)]
pub struct JointPd<M: Mechanism> {
    model: M,
    reference: Reference,
    kp: Vec<f64>,
    kd: Vec<f64>,
    gravity_compensation: bool,
    act: Vec<usize>,
}

impl<M: Mechanism> JointPd<M> {
    /// `reference` has `n = nu` joints (the actuated ones, in input order); `kp` (N m/rad) and
    /// `kd` (N m s/rad) are `(nu,)`, finite, `>= 0`.
    pub fn new(
        model: M,
        reference: Reference,
        kp: Vec<f64>,
        kd: Vec<f64>,
        gravity_compensation: bool,
    ) -> Result<Self, ParamError> {
        let nu = model.nu();
        let act = actuated_coordinates(&model)?;
        check_len("reference", reference.n(), nu, "one joint per input")?;
        check_len("kp", kp.len(), nu, "shape (nu,)")?;
        check_len("kd", kd.len(), nu, "shape (nu,)")?;
        check_non_negative_all("kp", &kp)?;
        check_non_negative_all("kd", &kd)?;
        Ok(Self {
            model,
            reference,
            kp,
            kd,
            gravity_compensation,
            act,
        })
    }
}

struct PdInstance<'a, M: Mechanism> {
    c: &'a JointPd<M>,
    ws: ModelWork<M>,
    zeros: Vec<f64>,
    qr: Vec<f64>,
    qdr: Vec<f64>,
    qddr: Vec<f64>,
}

impl<M: Mechanism> ControllerInstance for PdInstance<'_, M> {
    fn reset(&mut self, _rollout: usize, _x0: &[f64]) {}
    fn control(&mut self, _k: usize, t: f64, x: &[f64], u: &mut [f64]) {
        let c = self.c;
        let nq = c.model.nq();
        let (q, qd) = x.split_at(nq);
        c.reference
            .eval(t, &mut self.qr, &mut self.qdr, &mut self.qddr);
        if c.gravity_compensation {
            c.model
                .bias(&mut self.ws.data, q, &self.zeros, &mut self.ws.bias);
        }
        for (k, out) in u.iter_mut().enumerate() {
            let j = c.act[k];
            let mut v = c.kp[k] * (self.qr[k] - q[j]) + c.kd[k] * (self.qdr[k] - qd[j]);
            if c.gravity_compensation {
                v += self.ws.bias[j];
            }
            *out = v;
        }
    }
}

impl<M: Mechanism> Controller for JointPd<M> {
    fn nx(&self) -> usize {
        self.model.nx()
    }
    fn nu(&self) -> usize {
        self.model.nu()
    }
    fn instance(&self) -> Box<dyn ControllerInstance + '_> {
        let n = self.model.nu();
        Box::new(PdInstance {
            c: self,
            ws: ModelWork::new(&self.model),
            zeros: vec![0.0; self.model.nq()],
            qr: vec![0.0; n],
            qdr: vec![0.0; n],
            qddr: vec![0.0; n],
        })
    }
}

use super::registry::{
    Bound, Built, KindSpec, ParamDefault, ParamSpec, ParamType, Params, U_MAX, U_MIN,
};
use super::StateFeedback;
use crate::linearize::output_jacobian;
use crate::model::OutputKind;

/// Registry description of [`JointPd`].
pub const JOINT_PD: KindSpec = KindSpec {
    name: "joint_pd",
    doc: "Collocated joint PD, one loop per input on the joint it drives, optional gravity \
          compensation h(q, 0).",
    needs_model: true,
    params: &[
        ParamSpec::new(
            "reference",
            ParamType::Reference,
            "rad",
            "over the nu actuated joints, in input order",
        ),
        ParamSpec::new(
            "kp",
            ParamType::PerInput,
            "N m/rad",
            "proportional gain, >= 0",
        ),
        ParamSpec::new(
            "kd",
            ParamType::PerInput,
            "N m s/rad",
            "derivative gain, >= 0",
        ),
        ParamSpec::new(
            "gravity_compensation",
            ParamType::Bool,
            "",
            "add the bias h(q, 0) on the actuated joints",
        )
        .default(ParamDefault::Bool(false)),
    ],
};

/// Builds [`JOINT_PD`] for `model`.
pub fn build_joint_pd<M: Mechanism + Clone + 'static>(
    model: &M,
    p: &Params,
) -> Result<Built, ParamError> {
    let nu = model.nu();
    Ok(Built::new(JointPd::new(
        model.clone(),
        p.reference("reference")?,
        p.per_input("kp", nu, 0.0)?,
        p.per_input("kd", nu, 0.0)?,
        p.flag("gravity_compensation")?,
    )?))
}

/// Registry description of the joint PD with tip-deflection ("strain") feedback, built as the
/// [`StateFeedback`](super::StateFeedback) it is exactly (see [`strain_feedback_gain`]).
pub const JOINT_PD_STRAIN_FEEDBACK: KindSpec = KindSpec {
    name: "joint_pd_strain_feedback",
    doc: "Joint PD with tip-deflection feedback on a single actuated flexible link, to a set \
          point: u = kp (theta_r - theta) - kd theta' - ks d - ksd d', d = w(L) / L the tip \
          deflection angle; run as the state feedback it is.",
    needs_model: true,
    params: &[
        ParamSpec::new(
            "setpoint",
            ParamType::Real,
            "rad",
            "joint angle set point theta_r",
        )
        .bound(Bound::Finite),
        ParamSpec::new("kp", ParamType::Real, "N m/rad", "proportional gain").bound(Bound::Finite),
        ParamSpec::new("kd", ParamType::Real, "N m s/rad", "derivative gain").bound(Bound::Finite),
        ParamSpec::new("ks", ParamType::Real, "N m/rad", "tip-deflection gain")
            .default(ParamDefault::Real(0.0))
            .bound(Bound::Finite),
        ParamSpec::new(
            "ksd",
            ParamType::Real,
            "N m s/rad",
            "tip-deflection rate gain",
        )
        .default(ParamDefault::Real(0.0))
        .bound(Bound::Finite),
        U_MAX,
        U_MIN,
    ],
};

/// The gain `K (nx,)` of `u = -K (x - x_r)` equal to the strain-feedback PD on `model`:
/// `K = ks d + ksd d_rate`, plus `kp` on the joint angle and `kd` on its rate, where
/// `d (nx,)` is the row of `tip_angle` minus `joint` in the output Jacobians at rest (the tip
/// deflection angle is linear in the modal coordinates) and `d_rate` the same row on the
/// velocities. `model` must be a single actuated flexible link (`n_joints = nu = 1`,
/// `nq >= 2`); gains that make `K` overflow are refused.
pub fn strain_feedback_gain<M: Mechanism>(
    model: &M,
    [kp, kd, ks, ksd]: [f64; 4],
) -> Result<Vec<f64>, ParamError> {
    let (nq, nx) = (model.nq(), model.nx());
    let unfit = || {
        ParamError::new(
            "model",
            format!(
                "n_joints = {}, nu = {}, nq = {nq}",
                model.n_joints(),
                model.nu()
            ),
            "a single actuated flexible link (n_joints = nu = 1, nq >= 2) for \
             joint_pd_strain_feedback",
        )
    };
    if model.nu() != 1 || model.n_joints() != 1 || nq < 2 {
        return Err(unfit());
    }
    let rest = vec![0.0; nx];
    let tip = output_jacobian(model, OutputKind::TIP_ANGLE, &rest).ok_or_else(unfit)?;
    let joint = output_jacobian(model, OutputKind::Joint, &rest).ok_or_else(unfit)?;
    let d: Vec<f64> = (0..nx).map(|j| tip[(0, j)] - joint[(0, j)]).collect();
    // The same operations in the same order as the Python design it replaces (`ks d + ksd
    // d_rate`, then `kp` and `kd` added), so the gain is bit-identical.
    let mut k: Vec<f64> = (0..nx)
        .map(|i| {
            let d_rate = if i >= nq { d[i - nq] } else { 0.0 };
            ks * d[i] + ksd * d_rate
        })
        .collect();
    k[0] += kp;
    k[nq] += kd;
    if k.iter().any(|v| !v.is_finite()) {
        return Err(ParamError::new(
            "kp, kd, ks, ksd",
            format!("{kp:?}, {kd:?}, {ks:?}, {ksd:?}"),
            "gains for which the state-feedback gain K is finite on this model (it overflows)",
        ));
    }
    Ok(k)
}

/// Builds [`JOINT_PD_STRAIN_FEEDBACK`] for `model`.
pub fn build_joint_pd_strain_feedback<M: Mechanism>(
    model: &M,
    p: &Params,
) -> Result<Built, ParamError> {
    let gains = [p.real("kp")?, p.real("kd")?, p.real("ks")?, p.real("ksd")?];
    let gain = strain_feedback_gain(model, gains)?;
    let nx = model.nx();
    let mut x_ref = vec![0.0; nx];
    x_ref[0] = p.real("setpoint")?;
    let (u_min, u_max) = p.input_limits(1)?;
    Ok(Built::new(StateFeedback::new(
        nx,
        1,
        gain,
        x_ref,
        vec![0.0],
        u_min,
        u_max,
        vec![false; nx],
    )?))
}
