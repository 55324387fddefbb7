//! Computed torque, exactly as the seed writes it, built on the rigid model.
//!
//! ```text
//! u = M11(q, 0) (qdd_r + Kd (qd_r - qd) + Kp (q_r - q)) + f1(q, qd) + h1(q, 0)
//! ```
//!
//! `M11(q, 0)` is the joint/joint block of the mass matrix and `f1 + h1` the joint rows of the
//! bias, both evaluated at zero deflection and zero deflection rate (`delta = 0`,
//! `delta' = 0`) on the measured joint coordinates only. On a rigid, fully actuated arm this
//! is the model itself and the error `e = q_r - q` obeys `e'' + Kd e' + Kp e = 0` exactly
//! (up to the zero-order hold of the sampled control). On a flexible arm it is the rigid design,
//! blind to the modes: the modes are excited by the torque it applies (control spillover) and,
//! if joint measurements carried flexure, fed back (observation spillover).
//!
//! The law gives joint torques; behind a gear `n` (or a DC motor driven by its voltage, gain
//! `n K_t / R`) the input is that torque divided by the input gain (`linalg::actuated_inputs`),
//! so the rotor inertia, gear and back-EMF are compensated through `M` and `h`.

// Index loops read as the matrix algebra they implement.
#![allow(clippy::needless_range_loop)]

use super::linalg::{actuated_inputs, check_len, gain_matrix, ModelWork};
use super::reference::Reference;
use super::{Controller, ControllerInstance};
use crate::error::ParamError;
use crate::model::Mechanism;
use nalgebra::DMatrix;

/// Computed-torque tracking of all joints; needs every joint actuated (`nu = n_joints`).
#[derive(Debug, Clone)]
pub struct ComputedTorque<M: Mechanism> {
    model: M,
    reference: Reference,
    kp: DMatrix<f64>,
    kd: DMatrix<f64>,
    /// Joint driven by input `k`.
    act: Vec<usize>,
    /// Joint torque per unit of input `k` (gear, motor constant; 1 for direct drive).
    gain: Vec<f64>,
}

impl<M: Mechanism> ComputedTorque<M> {
    /// `reference` over the `n_joints` joints; `kp` (1/s^2) and `kd` (1/s) as the diagonal
    /// `(n_joints,)` or a row-major `(n_joints, n_joints)` matrix.
    pub fn new(
        model: M,
        reference: Reference,
        kp: Vec<f64>,
        kd: Vec<f64>,
    ) -> Result<Self, ParamError> {
        let nj = model.n_joints();
        let (act, gain) = actuated_inputs(&model)?;
        if act.len() != nj {
            return Err(ParamError::new(
                "model",
                format!("{} of {nj} joints actuated", act.len()),
                "every joint actuated (computed torque is for fully actuated arms)",
            ));
        }
        check_len("reference", reference.n(), nj, "one joint per model joint")?;
        let kp = gain_matrix("kp", &kp, nj)?;
        let kd = gain_matrix("kd", &kd, nj)?;
        Ok(Self {
            model,
            reference,
            kp,
            kd,
            act,
            gain,
        })
    }
}

struct CtInstance<'a, M: Mechanism> {
    c: &'a ComputedTorque<M>,
    ws: ModelWork<M>,
    q_rigid: Vec<f64>,
    qd_rigid: Vec<f64>,
    qr: Vec<f64>,
    qdr: Vec<f64>,
    qddr: Vec<f64>,
    v: Vec<f64>,
}

impl<M: Mechanism> ControllerInstance for CtInstance<'_, M> {
    fn reset(&mut self, _rollout: usize, _x0: &[f64]) {}
    fn control(&mut self, _k: usize, t: f64, x: &[f64], u: &mut [f64]) {
        let c = self.c;
        let nq = c.model.nq();
        let nj = c.model.n_joints();
        let (q, qd) = x.split_at(nq);
        // Joint coordinates only; deflections and their rates set to zero.
        self.q_rigid[..nj].copy_from_slice(&q[..nj]);
        self.qd_rigid[..nj].copy_from_slice(&qd[..nj]);
        self.ws.eval(&c.model, &self.q_rigid, &self.qd_rigid);
        c.reference
            .eval(t, &mut self.qr, &mut self.qdr, &mut self.qddr);
        for i in 0..nj {
            let mut a = self.qddr[i];
            for j in 0..nj {
                a += c.kd[(i, j)] * (self.qdr[j] - qd[j]) + c.kp[(i, j)] * (self.qr[j] - q[j]);
            }
            self.v[i] = a;
        }
        for (k, out) in u.iter_mut().enumerate() {
            let i = c.act[k];
            let mut tau = self.ws.bias[i];
            for j in 0..nj {
                tau += self.ws.mass[(i, j)] * self.v[j];
            }
            *out = tau / c.gain[k];
        }
    }
}

impl<M: Mechanism> Controller for ComputedTorque<M> {
    fn nx(&self) -> usize {
        self.model.nx()
    }
    fn nu(&self) -> usize {
        self.model.nu()
    }
    fn instance(&self) -> Box<dyn ControllerInstance + '_> {
        let nj = self.model.n_joints();
        let nq = self.model.nq();
        Box::new(CtInstance {
            c: self,
            ws: ModelWork::new(&self.model),
            q_rigid: vec![0.0; nq],
            qd_rigid: vec![0.0; nq],
            qr: vec![0.0; nj],
            qdr: vec![0.0; nj],
            qddr: vec![0.0; nj],
            v: vec![0.0; nj],
        })
    }
}

use super::registry::{Built, KindSpec, ParamSpec, ParamType, Params};

/// Registry description of [`ComputedTorque`].
pub const COMPUTED_TORQUE: KindSpec = KindSpec {
    name: "computed_torque",
    doc: "The seed's computed torque on the rigid model (modal coordinates set to 0); every \
          joint actuated.",
    needs_model: true,
    params: &[
        ParamSpec::new("reference", ParamType::Reference, "rad", "over all joints"),
        ParamSpec::new(
            "kp",
            ParamType::Gain,
            "1/s^2",
            "proportional gain: number, (n,) or (n, n)",
        ),
        ParamSpec::new(
            "kd",
            ParamType::Gain,
            "1/s",
            "derivative gain: number, (n,) or (n, n)",
        ),
    ],
};

/// Builds [`COMPUTED_TORQUE`] for `model`.
pub fn build_computed_torque<M: Mechanism + Clone + 'static>(
    model: &M,
    p: &Params,
) -> Result<Built, ParamError> {
    let n = model.n_joints();
    Ok(Built::new(ComputedTorque::new(
        model.clone(),
        p.reference("reference")?,
        p.gain("kp", n)?,
        p.gain("kd", n)?,
    )?))
}
