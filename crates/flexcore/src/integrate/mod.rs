//! Time integration of `xdot = f(x)` over one sample interval.
//!
//! Every method advances the state by exactly one sample interval `dt` per call
//! ([`Integrator::advance`]): the fixed-step methods take one step of `dt`, Dormand-Prince takes
//! as many adaptive steps as its error control asks for and lands on the sample time. The
//! control input is held constant over the interval (zero-order hold), so the right-hand side
//! is smooth inside it; integrating interval by interval keeps the adaptive method from
//! stepping across the discontinuities of a sampled controller.
//!
//! Which to choose:
//! * `Rk4` (default): rigid arms and flexible arms with few modes at a step well below the
//!   period of the highest mode (`dt < 0.3 / f_max` is a safe rule for RK4's stability limit
//!   `|lambda| dt < 2.78`).
//! * `Rosenbrock` (RODAS3, linearly implicit, L-stable, order 3, [`rosenbrock`]): flexible
//!   arms whose highest modes are above what the step resolves (RK4 would diverge); stable at
//!   any step, accurate in the slow dynamics, damps the modes the step cannot resolve. Costs
//!   one Jacobian (`nx` dual-number passes) and one LU of `nx x nx` per step: 2-5x an RK4
//!   step for `nx = 4..18` (`benchmarks/rollout_flexible.py`), so it pays off once RK4 would
//!   need a step several times smaller.
//! * `DormandPrince`: reference solutions, energy checks, and when you want a stated accuracy
//!   (`rtol`, `atol`) rather than a step.
//! * `SemiImplicitEuler`: symplectic, first order; cheap long runs where bounded energy error
//!   matters more than accuracy.
//! * `Euler`: teaching and convergence tests only.

mod dopri;
mod explicit;
pub mod rosenbrock;
pub mod tableau;

pub use dopri::DopriOptions;

use crate::error::ModelError;

/// A right-hand side `xdot = f(x)`; the input is already bound (zero-order hold).
pub trait OdeRhs {
    fn eval(&mut self, x: &[f64], xdot: &mut [f64]) -> Result<(), ModelError>;

    /// Writes the Jacobian `df/dx` at `x` into `jac` (`(nx, nx)`, row-major) and returns
    /// `true`, or returns `false` without touching `jac` if this right-hand side has no
    /// Jacobian (the implicit method then uses forward differences). `f` is `f(x)`, already
    /// evaluated by the caller. Only the implicit method calls it.
    fn jacobian(&mut self, _x: &[f64], _f: &[f64], _jac: &mut [f64]) -> Result<bool, ModelError> {
        Ok(false)
    }
}

impl<F: FnMut(&[f64], &mut [f64]) -> Result<(), ModelError>> OdeRhs for F {
    #[inline(always)]
    fn eval(&mut self, x: &[f64], xdot: &mut [f64]) -> Result<(), ModelError> {
        self(x, xdot)
    }
}

/// Which method, with its options.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum IntegratorKind {
    /// Explicit Euler, order 1.
    Euler,
    /// Semi-implicit (symplectic) Euler, order 1: `qd += h qdd(q, qd)`, then `q += h qd`;
    /// states after `[q, qdot]` (motor currents) take an explicit Euler step.
    SemiImplicitEuler,
    /// Classic fourth-order Runge-Kutta.
    Rk4,
    /// Dormand-Prince 5(4) with Hairer's step-size control.
    DormandPrince(DopriOptions),
    /// RODAS3 (linearly implicit Rosenbrock, L-stable, order 3), one step per sample interval.
    Rosenbrock,
}

impl IntegratorKind {
    /// Parses the names used by the Python API and the CLI.
    pub fn from_name(name: &str, options: DopriOptions) -> Option<Self> {
        match name {
            "euler" => Some(Self::Euler),
            "semi_implicit_euler" | "symplectic_euler" => Some(Self::SemiImplicitEuler),
            "rk4" => Some(Self::Rk4),
            "dopri5" | "dormand_prince" | "rk45" => Some(Self::DormandPrince(options)),
            "rosenbrock" | "rodas3" => Some(Self::Rosenbrock),
            _ => None,
        }
    }
}

/// Why a step failed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StepError {
    /// The model could not be evaluated (e.g. mass matrix not positive definite).
    Model(ModelError),
    /// The adaptive step size fell below `1e-14 * dt` (a singularity or a stiff blow-up).
    StepSizeUnderflow,
    /// More than `max_steps` adaptive steps inside one sample interval.
    TooManySteps,
    /// The implicit method's matrix `I / (h gamma) - J` is singular or not finite.
    SingularIterationMatrix,
}

impl From<ModelError> for StepError {
    fn from(e: ModelError) -> Self {
        StepError::Model(e)
    }
}

impl std::fmt::Display for StepError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StepError::Model(e) => write!(f, "{e}"),
            StepError::StepSizeUnderflow => write!(f, "adaptive step size underflow"),
            StepError::TooManySteps => write!(f, "too many adaptive steps in one sample interval"),
            StepError::SingularIterationMatrix => {
                write!(f, "singular iteration matrix in the implicit method")
            }
        }
    }
}

/// An integrator with its buffers, one per worker; allocation happens only in [`Integrator::new`].
#[derive(Debug, Clone)]
pub struct Integrator {
    kind: IntegratorKind,
    nx: usize,
    nq: usize,
    /// Stage derivatives, `stages * nx`.
    stages: Vec<f64>,
    /// Stage state, error estimate, candidate solution: `3 * nx`.
    scratch: Vec<f64>,
    /// Adaptive step memory carried from one sample interval to the next.
    adaptive: dopri::StepMemory,
    /// Jacobian, LU and stage buffers of the implicit method (empty for the others).
    implicit: rosenbrock::Workspace,
}

impl Integrator {
    /// Buffers for a system of `nx` states whose first `nq` are positions and next `nq`
    /// velocities (used by the semi-implicit method); any after `2 nq` are first-order
    /// states (`nx = 2 nq + n_extra` for mechanisms).
    pub fn new(kind: IntegratorKind, nq: usize, nx: usize) -> Self {
        let n_stages = match kind {
            IntegratorKind::Euler | IntegratorKind::SemiImplicitEuler => 1,
            IntegratorKind::Rk4 => 4,
            IntegratorKind::DormandPrince(_) => 7,
            IntegratorKind::Rosenbrock => rosenbrock::STAGES,
        };
        let implicit = match kind {
            IntegratorKind::Rosenbrock => rosenbrock::Workspace::new(nx),
            _ => rosenbrock::Workspace::default(),
        };
        Self {
            kind,
            nx,
            nq,
            stages: vec![0.0; n_stages * nx],
            scratch: vec![0.0; 3 * nx],
            adaptive: dopri::StepMemory::default(),
            implicit,
        }
    }

    /// Whether this method calls [`OdeRhs::jacobian`].
    pub fn needs_jacobian(&self) -> bool {
        matches!(self.kind, IntegratorKind::Rosenbrock)
    }

    pub fn kind(&self) -> IntegratorKind {
        self.kind
    }

    /// Forgets the adaptive step history (call at the start of each rollout, so a rollout's
    /// result never depends on which rollout the worker ran before).
    pub fn reset(&mut self) {
        self.adaptive = dopri::StepMemory::default();
    }

    /// Advances `x` by `dt`. Returns the number of right-hand-side evaluations.
    pub fn advance<F: OdeRhs>(
        &mut self,
        rhs: &mut F,
        x: &mut [f64],
        dt: f64,
    ) -> Result<usize, StepError> {
        debug_assert_eq!(x.len(), self.nx);
        match self.kind {
            IntegratorKind::Euler => {
                explicit::step(
                    &tableau::EULER,
                    rhs,
                    x,
                    dt,
                    &mut self.stages,
                    &mut self.scratch,
                )?;
                Ok(1)
            }
            IntegratorKind::Rk4 => {
                explicit::step(
                    &tableau::RK4,
                    rhs,
                    x,
                    dt,
                    &mut self.stages,
                    &mut self.scratch,
                )?;
                Ok(4)
            }
            IntegratorKind::SemiImplicitEuler => {
                let xdot = &mut self.stages[..self.nx];
                rhs.eval(x, xdot)?;
                let nq = self.nq;
                for i in 0..nq {
                    x[nq + i] += dt * xdot[nq + i];
                }
                for i in 0..nq {
                    x[i] += dt * x[nq + i];
                }
                // First-order states after `[q, qdot]` (motor currents) take an explicit
                // Euler step from the same evaluation: they have no position/velocity pair
                // to split.
                for i in 2 * nq..self.nx {
                    x[i] += dt * xdot[i];
                }
                Ok(1)
            }
            IntegratorKind::DormandPrince(options) => dopri::advance(
                &options,
                &mut self.adaptive,
                rhs,
                x,
                dt,
                &mut self.stages,
                &mut self.scratch,
            ),
            IntegratorKind::Rosenbrock => {
                rosenbrock::step(rhs, x, dt, &mut self.stages, &mut self.implicit)?;
                Ok(3)
            }
        }
    }
}

#[cfg(test)]
mod tests;
