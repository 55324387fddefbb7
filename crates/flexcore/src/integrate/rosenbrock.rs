//! A linearly implicit (Rosenbrock) method for stiff flexible modes: RODAS3.
//!
//! Flexible links bring modes whose frequencies grow like the square of the mode number; an
//! explicit method must resolve the highest one (`|lambda| dt < 2.78` for RK4) even when the
//! motion of interest is slow. A Rosenbrock method replaces the nonlinear solve of an implicit
//! Runge-Kutta method by one LU factorization of `W = I / (h gamma) - J` per step, `J` the
//! Jacobian of the right-hand side at the start of the step, and one back-substitution per
//! stage. We use the form of Hairer and Wanner (*Solving ODEs II*, 2nd ed., section IV.7,
//! eq. (7.4'), the transformed variables of `rodas.f`), for an autonomous right-hand side
//! (the input is held over the sample interval, so `df/dt = 0`):
//!
//! ```text
//! W k_i = f(y0 + sum_{j<i} a_ij k_j) + sum_{j<i} (c_ij / h) k_j,     y1 = y0 + sum_i m_i k_i.
//! ```
//!
//! Coefficients: **RODAS3** of Sandu, Verwer, Blom, Spee, Carmichael and Potra, "Benchmarking
//! stiff ODE solvers for atmospheric chemistry problems II: Rosenbrock solvers", *Atmospheric
//! Environment* 31 (1997) 3459-3472 (as tabulated in KPP's `Rodas3`): four stages, order 3,
//! `gamma = 1/2`, stiffly accurate (`y1` is the last stage value plus `k_4`) and **L-stable**
//! (the stability function vanishes at infinity), so unresolved high modes are damped instead
//! of amplified. Stage 2 reuses `f(y0)` (`a_2j = 0`): three evaluations of `f` per step. The
//! order and the stability function are checked by the tests at the end of this file.
//!
//! The method takes one step per sample interval (fixed step, no error control): its use is
//! simulation at control rate with modes above the Nyquist rate, where it keeps the slow
//! (rigid-body and low modal) dynamics accurate to third order in `dt` and damps what the step
//! cannot resolve. For stated accuracy on every mode use Dormand-Prince.
//!
//! The Jacobian comes from the right-hand side ([`OdeRhs::jacobian`]; the rollout engine
//! evaluates the model on dual numbers, exact to rounding); a right-hand side without one gets
//! forward differences. The LU factorization with partial pivoting ([`crate::linalg`]) is done
//! in place in a buffer owned by the integrator: no allocation per step.

use super::{OdeRhs, StepError};
use crate::error::ModelError;
use crate::linalg::{lu_in_place, lu_solve};
use nalgebra::DMatrixViewMut;

/// Number of stages.
pub const STAGES: usize = 4;
const GAMMA: f64 = 0.5;
/// `a_ij`, strictly lower triangular (row `i`, column `j < i`).
const A: [[f64; STAGES]; STAGES] = [
    [0.0, 0.0, 0.0, 0.0],
    [0.0, 0.0, 0.0, 0.0],
    [2.0, 0.0, 0.0, 0.0],
    [2.0, 0.0, 1.0, 0.0],
];
/// `c_ij`, strictly lower triangular.
const C: [[f64; STAGES]; STAGES] = [
    [0.0, 0.0, 0.0, 0.0],
    [4.0, 0.0, 0.0, 0.0],
    [1.0, -1.0, 0.0, 0.0],
    [1.0, -1.0, -8.0 / 3.0, 0.0],
];
/// Solution weights `m_i`.
const M: [f64; STAGES] = [2.0, 0.0, 1.0, 1.0];
/// Whether stage `i` needs a new evaluation of `f` (stage 2 has the same argument as stage 1).
const NEW_F: [bool; STAGES] = [true, false, true, true];

/// Buffers of the method, made once per worker.
#[derive(Debug, Clone, Default)]
pub struct Workspace {
    /// `(nx, nx)` row-major: `J`, then `W` and its LU factors in place.
    matrix: Vec<f64>,
    /// Row permutation of the LU factorization.
    pivots: Vec<usize>,
    /// `(nx,)` stage argument, `f` at it, right-hand side of the solve.
    stage: Vec<f64>,
    f: Vec<f64>,
    rhs: Vec<f64>,
}

impl Workspace {
    pub fn new(nx: usize) -> Self {
        Self {
            matrix: vec![0.0; nx * nx],
            pivots: vec![0; nx],
            stage: vec![0.0; nx],
            f: vec![0.0; nx],
            rhs: vec![0.0; nx],
        }
    }
}

/// Forward-difference Jacobian, row-major, for right-hand sides that do not provide one.
/// Column step `sqrt(eps) max(1, |x_j|)`; `x` is restored on return.
fn finite_difference_jacobian<F: OdeRhs>(
    rhs: &mut F,
    x: &mut [f64],
    f0: &[f64],
    f1: &mut [f64],
    jac: &mut [f64],
) -> Result<(), ModelError> {
    let nx = x.len();
    for j in 0..nx {
        let xj = x[j];
        let h = f64::EPSILON.sqrt() * xj.abs().max(1.0);
        x[j] = xj + h;
        let r = rhs.eval(x, f1);
        x[j] = xj;
        r?;
        for i in 0..nx {
            jac[i * nx + j] = (f1[i] - f0[i]) / h;
        }
    }
    Ok(())
}

/// One RODAS3 step of size `h` in place. `stages` holds `STAGES * nx`.
pub fn step<F: OdeRhs>(
    rhs: &mut F,
    x: &mut [f64],
    h: f64,
    stages: &mut [f64],
    ws: &mut Workspace,
) -> Result<(), StepError> {
    let nx = x.len();
    let Workspace {
        matrix,
        pivots,
        stage,
        f,
        rhs: b,
    } = ws;
    rhs.eval(x, f)?;
    if !rhs.jacobian(x, f, matrix)? {
        // `stage` is free until the first stage: use it as the perturbed derivative.
        finite_difference_jacobian(rhs, x, f, stage, matrix)?;
    }
    // W = I / (h gamma) - J, in place.
    for v in matrix.iter_mut() {
        *v = -*v;
    }
    let diag = 1.0 / (h * GAMMA);
    for i in 0..nx {
        matrix[i * nx + i] += diag;
    }
    // `matrix` is row-major: row stride `nx`, column stride 1.
    let mut w = DMatrixViewMut::from_slice_with_strides_mut(matrix, nx, nx, nx, 1);
    if lu_in_place(&mut w, pivots).is_err() {
        return Err(StepError::SingularIterationMatrix);
    }
    for s in 0..STAGES {
        if s > 0 && NEW_F[s] {
            stage.copy_from_slice(x);
            for j in 0..s {
                let a = A[s][j];
                if a != 0.0 {
                    let k = &stages[j * nx..(j + 1) * nx];
                    for (y, kv) in stage.iter_mut().zip(k) {
                        *y += a * kv;
                    }
                }
            }
            rhs.eval(stage, f)?;
        }
        b.copy_from_slice(f);
        for j in 0..s {
            let c = C[s][j] / h;
            if c != 0.0 {
                let k = &stages[j * nx..(j + 1) * nx];
                for (y, kv) in b.iter_mut().zip(k) {
                    *y += c * kv;
                }
            }
        }
        lu_solve(&w, pivots, b);
        stages[s * nx..(s + 1) * nx].copy_from_slice(b);
    }
    for (s, &m) in M.iter().enumerate() {
        if m != 0.0 {
            let k = &stages[s * nx..(s + 1) * nx];
            for (y, kv) in x.iter_mut().zip(k) {
                *y += m * kv;
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrate::{Integrator, IntegratorKind};

    /// The pendulum `th'' = -sin th` with its exact Jacobian.
    struct Pendulum;
    impl OdeRhs for Pendulum {
        fn eval(&mut self, x: &[f64], xdot: &mut [f64]) -> Result<(), ModelError> {
            xdot[0] = x[1];
            xdot[1] = -x[0].sin();
            Ok(())
        }
        fn jacobian(&mut self, x: &[f64], _f: &[f64], jac: &mut [f64]) -> Result<bool, ModelError> {
            jac.copy_from_slice(&[0.0, 1.0, -x[0].cos(), 0.0]);
            Ok(true)
        }
    }

    fn run<F: OdeRhs>(f: &mut F, x0: [f64; 2], dt: f64, t_end: f64) -> [f64; 2] {
        let mut integ = Integrator::new(IntegratorKind::Rosenbrock, 1, 2);
        let mut x = x0;
        for _ in 0..(t_end / dt).round() as usize {
            integ.advance(f, &mut x, dt).unwrap();
        }
        x
    }

    fn reference(x0: [f64; 2], t_end: f64) -> [f64; 2] {
        let mut integ = Integrator::new(IntegratorKind::Rk4, 1, 2);
        let mut x = x0;
        let mut f = |x: &[f64], xd: &mut [f64]| Pendulum.eval(x, xd);
        let dt = 1e-4;
        for _ in 0..(t_end / dt).round() as usize {
            integ.advance(&mut f, &mut x, dt).unwrap();
        }
        x
    }

    #[test]
    fn third_order_on_a_nonlinear_pendulum() {
        // Large swing (2 rad) so the nonlinearity matters; RK4 at 1e-4 is exact to ~1e-15 here.
        // Halving dt from 0.02 to 0.01 must divide the error by 2^3 (observed order within 0.15
        // of 3: the asymptotic regime is reached at h |lambda| ~ 0.02).
        let x0 = [2.0, 0.0];
        let r = reference(x0, 2.0);
        let err = |dt: f64| {
            let x = run(&mut Pendulum, x0, dt, 2.0);
            ((x[0] - r[0]).powi(2) + (x[1] - r[1]).powi(2)).sqrt()
        };
        let order = (err(0.02) / err(0.01)).log2();
        assert!((order - 3.0).abs() < 0.15, "observed order {order}");
    }

    #[test]
    fn finite_difference_jacobian_fallback_agrees() {
        // A closure has no Jacobian: forward differences (error ~1e-8 relative) change the
        // step by O(h * 1e-8), far below 1e-7 after 200 steps.
        let x0 = [2.0, 0.0];
        let mut closure = |x: &[f64], xd: &mut [f64]| Pendulum.eval(x, xd);
        let a = run(&mut closure, x0, 0.01, 2.0);
        let b = run(&mut Pendulum, x0, 0.01, 2.0);
        assert!((a[0] - b[0]).abs() < 1e-7 && (a[1] - b[1]).abs() < 1e-7);
    }

    #[test]
    fn l_stable_on_stiff_decay_and_fast_oscillation() {
        // Decay rate 1e6 at h = 1: an L-stable method returns R(-1e6) ~ 0 (RK4 would give 4e22).
        let mut decay = |x: &[f64], xd: &mut [f64]| {
            xd[0] = -1e6 * x[0];
            Ok(())
        };
        let mut integ = Integrator::new(IntegratorKind::Rosenbrock, 1, 1);
        let mut x = [1.0];
        integ.advance(&mut decay, &mut x, 1.0).unwrap();
        assert!(x[0].abs() < 1e-5, "R(-1e6) = {}", x[0]);
        // An undamped oscillator at omega = 1e4 with h omega = 20: the amplitude never grows
        // (A-stability: |R(iy)| <= 1) and is damped away (L-stability).
        let w = 1e4;
        let mut osc = move |x: &[f64], xd: &mut [f64]| {
            xd[0] = x[1];
            xd[1] = -w * w * x[0];
            Ok(())
        };
        let mut integ = Integrator::new(IntegratorKind::Rosenbrock, 1, 2);
        let mut x = [1.0, 0.0];
        let energy = |x: &[f64]| (w * x[0]).powi(2) + x[1].powi(2);
        let mut e = energy(&x);
        for _ in 0..20 {
            integ.advance(&mut osc, &mut x, 2e-3).unwrap();
            let e1 = energy(&x);
            assert!(e1 <= e * (1.0 + 1e-12));
            e = e1;
        }
        assert!(e < 1e-6 * w * w);
    }
}
