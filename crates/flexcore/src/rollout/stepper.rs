//! The per-rollout stepping machinery: one model workspace and one integrator, advancing a
//! state under a held input, recording and checking each step.

use super::actuation::Actuator;
use super::{RolloutConfig, RolloutStatus, StatusCode};
use crate::error::ModelError;
use crate::integrate::{Integrator, IntegratorKind, OdeRhs, StepError};
use crate::linearize::DynamicsJacobian;
use crate::model::spd::solve_spd_in_place;
use crate::model::Mechanism;
use nalgebra::DMatrix;
use std::sync::atomic::{AtomicBool, Ordering};

/// A cancel flag that is never set, for [`Stepper::run_steps`].
static NEVER: AtomicBool = AtomicBool::new(false);

/// The per-rollout stepping machinery, shared by the Rust-controller and the lockstep
/// (Python-callback) modes.
pub struct Stepper<'m, M: Mechanism> {
    model: &'m M,
    data: M::Data<f64>,
    integrator: Integrator,
    /// Dual-number workspace for Jacobians, made only for an implicit integrator.
    jacobian: Option<DynamicsJacobian<M>>,
    /// The model's input saturation and delay line (inert without them).
    actuator: Actuator,
    /// The generalized-force disturbance (buffers made once; used only while `forced`).
    force: GeneralizedForce,
    /// Whether the controller gave a generalized force this rollout.
    forced: bool,
}

/// A generalized force `f` `(nq,)` on the coordinates, held over a control period, and the
/// buffers that add `M(q)^-1 f` to the model's accelerations (allocated once).
pub(super) struct GeneralizedForce {
    pub(super) f: Vec<f64>,
    mass: DMatrix<f64>,
    solved: Vec<f64>,
}

impl GeneralizedForce {
    pub(super) fn new(nq: usize) -> Self {
        Self {
            f: vec![0.0; nq],
            mass: DMatrix::zeros(nq, nq),
            solved: vec![0.0; nq],
        }
    }

    /// `qdd += M(q)^-1 f`, the acceleration `M qdd + h = B u + f` adds to the model's own.
    /// A zero force (no disturbance this period) leaves `qdd` as it is, bit for bit.
    #[inline]
    fn add_to<M: Mechanism>(
        &mut self,
        model: &M,
        data: &mut M::Data<f64>,
        q: &[f64],
        qdd: &mut [f64],
    ) -> Result<(), ModelError> {
        if self.f.iter().all(|&v| v == 0.0) {
            return Ok(());
        }
        model.mass_matrix(data, q, &mut self.mass);
        self.solved.copy_from_slice(&self.f);
        solve_spd_in_place(&mut self.mass, &mut self.solved)?;
        for (a, s) in qdd.iter_mut().zip(&self.solved) {
            *a += s;
        }
        Ok(())
    }
}

/// The ODE right-hand side of a model under a held input, with its Jacobian when a dual-number
/// workspace is given.
pub(super) struct ModelRhs<'a, M: Mechanism> {
    pub(super) model: &'a M,
    pub(super) data: &'a mut M::Data<f64>,
    pub(super) u: &'a [f64],
    pub(super) jacobian: Option<&'a mut DynamicsJacobian<M>>,
    /// A generalized force added to the dynamics (`None`: the model's own).
    pub(super) force: Option<&'a mut GeneralizedForce>,
}

impl<M: Mechanism> OdeRhs for ModelRhs<'_, M> {
    #[inline(always)]
    fn eval(&mut self, x: &[f64], xdot: &mut [f64]) -> Result<(), ModelError> {
        self.model.state_derivative(self.data, x, self.u, xdot)?;
        if let Some(force) = self.force.as_deref_mut() {
            let nq = force.f.len();
            force.add_to(self.model, self.data, &x[..nq], &mut xdot[nq..])?;
        }
        Ok(())
    }

    /// The exact Jacobian of [`DynamicsJacobian`], for the implicit integrators.
    /// With a generalized force (`M(q)^-1 f` depends on `q`) the integrator differentiates
    /// numerically instead.
    fn jacobian(&mut self, x: &[f64], f: &[f64], jac: &mut [f64]) -> Result<bool, ModelError> {
        if self.force.is_some() {
            return Ok(false);
        }
        let Some(w) = self.jacobian.as_deref_mut() else {
            return Ok(false);
        };
        w.eval(self.model, self.data, x, f, self.u, jac)?;
        Ok(true)
    }
}

impl<'m, M: Mechanism> Stepper<'m, M> {
    pub fn new(model: &'m M, kind: IntegratorKind) -> Self {
        let nq = model.nq();
        let integrator = Integrator::new(kind, nq, model.nx());
        let jacobian = integrator
            .needs_jacobian()
            .then(|| DynamicsJacobian::new(model));
        Self {
            model,
            data: model.make_data(),
            integrator,
            jacobian,
            actuator: Actuator::new(model),
            force: GeneralizedForce::new(nq),
            forced: false,
        }
    }

    /// Sets the generalized force `f` `(nq,)` added to the dynamics over the coming steps
    /// (`M qdd + h = B u + f`), once per control period, until [`reset`](Self::reset). A
    /// rollout that never sets one runs the model's own dynamics, bit for bit.
    #[inline]
    pub fn set_generalized_force(&mut self, f: &[f64]) {
        self.force.f.copy_from_slice(f);
        self.forced = true;
    }

    /// Rebinds to another model of the same type and sizes (per-rollout parameter sets).
    pub fn set_model(&mut self, model: &'m M) {
        self.model = model;
        self.actuator.rebind(model);
    }

    /// The model this stepper advances.
    pub fn model(&self) -> &'m M {
        self.model
    }

    pub fn reset(&mut self) {
        self.integrator.reset();
        self.actuator.reset();
        self.forced = false;
    }

    /// Turns the controller's command `u` into the input the actuators apply (the model's
    /// delay and saturation, `rollout::actuation`); once per control period, before
    /// [`run_steps`](Self::run_steps), which then records the applied input.
    #[inline]
    pub fn actuate(&mut self, u: &mut [f64]) {
        self.actuator.apply(self.model, u);
    }

    /// Advances `x` from step `from` to step `to` under the constant input `u`, recording at
    /// steps that are multiples of `record_every` (before stepping). On failure returns the
    /// status; `x` then holds the last good state.
    #[allow(clippy::too_many_arguments)]
    pub fn run_steps(
        &mut self,
        cfg: &RolloutConfig,
        x: &mut [f64],
        u: &[f64],
        from: usize,
        to: usize,
        rec_x: &mut [f64],
        rec_u: &mut [f64],
        scratch: &mut [f64],
    ) -> Result<(), RolloutStatus> {
        self.run_steps_cancellable(cfg, x, u, from, to, rec_x, rec_u, scratch, &NEVER)
    }

    /// [`run_steps`](Self::run_steps) that also stops, with status `Cancelled` at the step it
    /// reached, as soon as `cancel` is set: it is polled before every step, so a long control
    /// period (`control_every` of millions of steps) is interrupted within one step.
    #[allow(clippy::too_many_arguments)]
    pub fn run_steps_cancellable(
        &mut self,
        cfg: &RolloutConfig,
        x: &mut [f64],
        u: &[f64],
        from: usize,
        to: usize,
        rec_x: &mut [f64],
        rec_u: &mut [f64],
        scratch: &mut [f64],
        cancel: &AtomicBool,
    ) -> Result<(), RolloutStatus> {
        let nx = x.len();
        let nu = u.len();
        for step in from..to {
            if cancel.load(Ordering::Relaxed) {
                return Err(RolloutStatus {
                    code: StatusCode::Cancelled,
                    step,
                });
            }
            if cfg.record_every != 0 && step % cfg.record_every == 0 {
                let j = step / cfg.record_every;
                rec_x[j * nx..(j + 1) * nx].copy_from_slice(x);
                rec_u[j * nu..(j + 1) * nu].copy_from_slice(u);
            }
            let rhs = ModelRhs {
                model: self.model,
                data: &mut self.data,
                u,
                jacobian: self.jacobian.as_mut(),
                force: if self.forced {
                    Some(&mut self.force)
                } else {
                    None
                },
            };
            advance_interval(rhs, &mut self.integrator, cfg, x, step, scratch)?;
        }
        Ok(())
    }
}

/// Advances `x` over the sample interval `step -> step + 1` with `integrator` and checks the
/// new state (finite, within `state_bound`). On failure returns the status; `x` then holds the
/// last good state. Shared by [`Stepper::run_steps`] and the persistent
/// [`Simulator`](super::Simulator), so both give the same bits.
pub(super) fn advance_interval<M: Mechanism>(
    mut rhs: ModelRhs<'_, M>,
    integrator: &mut Integrator,
    cfg: &RolloutConfig,
    x: &mut [f64],
    step: usize,
    scratch: &mut [f64],
) -> Result<(), RolloutStatus> {
    let nx = x.len();
    scratch[..nx].copy_from_slice(x);
    let result = integrator.advance(&mut rhs, &mut scratch[..nx], cfg.dt);
    let failed_at = step + 1;
    match result {
        Ok(_) => {}
        // An overflow inside a stage (an intermediate state or derivative that is no longer
        // finite) is a numerical blow-up, not an invalid model state.
        Err(StepError::Model(ModelError::NonFinite)) => {
            return Err(RolloutStatus {
                code: StatusCode::NonFinite,
                step: failed_at,
            })
        }
        Err(StepError::Model(_)) => {
            return Err(RolloutStatus {
                code: StatusCode::ModelError,
                step: failed_at,
            })
        }
        Err(_) => {
            return Err(RolloutStatus {
                code: StatusCode::StepFailure,
                step: failed_at,
            })
        }
    }
    let mut code = StatusCode::Ok;
    for &v in scratch[..nx].iter() {
        if !v.is_finite() {
            code = StatusCode::NonFinite;
            break;
        }
        if v.abs() > cfg.state_bound {
            code = StatusCode::Diverged;
        }
    }
    if code != StatusCode::Ok {
        return Err(RolloutStatus {
            code,
            step: failed_at,
        });
    }
    x.copy_from_slice(&scratch[..nx]);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::beam::{BoundaryCondition, UniformBeam};
    use crate::integrate::IntegratorKind;
    use crate::linearize::state_jacobians;
    use crate::model::chain_link::Link;
    use crate::model::flexible_joint::{ElasticJoint, FlexibleJointArm};
    use crate::model::flexible_link::{FlexibleLink, FlexibleLinkParams};
    use crate::model::motor::DcMotor;
    use crate::model::planar_chain::PlanarChain;
    use crate::model::two_link::{TwoLinkArm, TwoLinkParams};

    fn check_jacobian<M: Mechanism>(model: &M, u: &[f64]) {
        let nx = model.nx();
        let mut stepper = Stepper::new(model, IntegratorKind::Rosenbrock);
        let x: Vec<f64> = (0..nx).map(|i| 0.37 * ((i * 7 % 5) as f64) - 0.6).collect();
        let mut jac = vec![0.0; nx * nx];
        let mut rhs = ModelRhs {
            model,
            data: &mut stepper.data,
            u,
            jacobian: stepper.jacobian.as_mut(),
            force: None,
        };
        let mut f = vec![0.0; nx];
        rhs.eval(&x, &mut f).unwrap();
        assert!(rhs.jacobian(&x, &f, &mut jac).unwrap());
        let (a, _) = state_jacobians(model, &x, u).unwrap();
        let scale = a.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        for i in 0..nx {
            for j in 0..nx {
                let d = (jac[i * nx + j] - a[(i, j)]).abs();
                assert!(d <= 1e-13 * scale, "({i}, {j}): {d:e} of {scale:e}");
            }
        }
    }

    #[test]
    fn stepper_jacobian_is_the_exact_linearization() {
        // The implicit method's structured Jacobian (dual numbers of `M`, `h`, `B`, one `f64`
        // solve) equals `linearize::state_jacobians` (dual numbers through the whole forward
        // dynamics) to rounding: 1e-13 relative to the largest entry, for the closed-form link,
        // a flexible two-link chain with a passive joint and the flexible-joint arm.
        let beam = UniformBeam::new(1.0, 1.0, 10.0).unwrap();
        let modal = |n| {
            beam.modal_data(n, BoundaryCondition::ClampedFree, 0.01)
                .unwrap()
        };
        // The linear link: the test state's deflections (up to 0.9 m) make the stiffened
        // linear model's mass matrix indefinite.
        let params = FlexibleLinkParams {
            hub_inertia: 0.1,
            tip_mass: 0.1,
            centrifugal_stiffening: false,
            ..Default::default()
        };
        let link = FlexibleLink::new(modal(3), params).unwrap();
        check_jacobian(&link, &[0.7]);
        let chain = PlanarChain::new(
            vec![
                Link::flexible(modal(2)).with_tip(0.2, 0.01),
                Link::flexible(modal(2)).passive(),
            ],
            [0.0, -9.81],
        )
        .unwrap();
        check_jacobian(&chain, &[0.7]);
        let arm = FlexibleJointArm::single_link(
            1.0,
            1.0,
            0.5,
            0.1,
            [0.0, -9.81],
            ElasticJoint::new(0.1, 50.0),
        )
        .unwrap();
        check_jacobian(&arm, &[0.3]);
        // A model with a state after the velocities (the elbow motor's current) takes the
        // general path: dual numbers through its whole state derivative.
        let motor = DcMotor {
            torque_constant: 0.2,
            back_emf: 0.2,
            resistance: 1.5,
        };
        let inductive = TwoLinkArm::new(TwoLinkParams::spong1995())
            .unwrap()
            .with_motors([motor, motor])
            .unwrap()
            .with_inductance([0.0, 0.01])
            .unwrap();
        check_jacobian(&inductive, &[4.0]);
        // Explicit methods get no dual workspace.
        assert!(Stepper::new(&link, IntegratorKind::Rk4).jacobian.is_none());
    }
}
