//! Exact Jacobians by forward-mode automatic differentiation (`num_dual::Dual64`).
//!
//! Every model is written over a generic scalar, so evaluating it on dual numbers seeded with
//! a unit direction gives the directional derivative to machine precision: no step size to
//! choose, no truncation error. One pass per column: `nx + nu` passes for `(A, B)`.

use crate::error::ModelError;
use crate::linalg::{cholesky_in_place, cholesky_solve};
use crate::model::{Mechanism, OutputKind};
use nalgebra::DMatrix;
use num_dual::Dual64;

fn seeded(values: &[f64], direction: Option<usize>) -> Vec<Dual64> {
    values
        .iter()
        .enumerate()
        .map(|(i, &v)| Dual64::new(v, if Some(i) == direction { 1.0 } else { 0.0 }))
        .collect()
}

/// `A = df/dx (nx, nx)` and `B = df/du (nx, nu)` of `xdot = f(x, u)` at `(x, u)`, with a
/// fresh workspace (see [`StateJacobians`] for repeated calls).
pub fn state_jacobians<M: Mechanism>(
    model: &M,
    x: &[f64],
    u: &[f64],
) -> Result<(DMatrix<f64>, DMatrix<f64>), ModelError> {
    let (nx, nu) = (model.nx(), model.nu());
    let mut a = DMatrix::zeros(nx, nx);
    let mut b = DMatrix::zeros(nx, nu);
    StateJacobians::new(model).eval(model, x, u, &mut a, &mut b)?;
    Ok((a, b))
}

/// The workspace of [`state_jacobians`]: dual-number copies of `x`, `u` and `xdot` and the
/// model's dual workspace, made once; [`eval`](Self::eval) then allocates nothing.
pub struct StateJacobians<M: Mechanism> {
    data: M::Data<Dual64>,
    x: Vec<Dual64>,
    u: Vec<Dual64>,
    xdot: Vec<Dual64>,
}

impl<M: Mechanism> StateJacobians<M> {
    /// Allocates the workspace for `model` (not for the hot loop).
    pub fn new(model: &M) -> Self {
        let zero = Dual64::from_re(0.0);
        Self {
            data: model.make_data(),
            x: vec![zero; model.nx()],
            u: vec![zero; model.nu()],
            xdot: vec![zero; model.nx()],
        }
    }

    /// Writes `A = df/dx` into `a (nx, nx)` and `B = df/du` into `b (nx, nu)` at `(x, u)`: one
    /// dual-number pass of `state_derivative` per column, `nx + nu` passes.
    pub fn eval(
        &mut self,
        model: &M,
        x: &[f64],
        u: &[f64],
        a: &mut DMatrix<f64>,
        b: &mut DMatrix<f64>,
    ) -> Result<(), ModelError> {
        let (nx, nu) = (model.nx(), model.nu());
        assert_eq!(x.len(), nx, "x has the wrong length");
        assert_eq!(u.len(), nu, "u has the wrong length");
        assert_eq!(a.shape(), (nx, nx), "A has the wrong shape");
        assert_eq!(b.shape(), (nx, nu), "B has the wrong shape");
        for (d, &v) in self.x.iter_mut().zip(x) {
            *d = Dual64::from_re(v);
        }
        for (d, &v) in self.u.iter_mut().zip(u) {
            *d = Dual64::from_re(v);
        }
        for j in 0..nx + nu {
            if j < nx {
                self.x[j].eps = 1.0;
            } else {
                self.u[j - nx].eps = 1.0;
            }
            let r = model.state_derivative(&mut self.data, &self.x, &self.u, &mut self.xdot);
            if j < nx {
                self.x[j].eps = 0.0;
            } else {
                self.u[j - nx].eps = 0.0;
            }
            r?;
            for i in 0..nx {
                if j < nx {
                    a[(i, j)] = self.xdot[i].eps;
                } else {
                    b[(i, j - nx)] = self.xdot[i].eps;
                }
            }
        }
        Ok(())
    }
}

/// Allocation-free exact Jacobian `df/dx (nx, nx)` of `xdot = f(x, u)` for the implicit
/// integrators: a workspace made once per worker, evaluated at every step.
///
/// `f = [qdot, qdd]` with `M(q) qdd + h(q, qdot) = B(q) u`, so
/// `df/dx = [[0, I], [M^-1 d(B u - h - M qdd)/dx]]` (`qdd` held at its value in `f`). One
/// dual-number pass of `h` per column, plus `M` and `B` for the `q` columns; one `f64`
/// Cholesky of `M` for all columns. Exact to rounding, like [`state_jacobians`], at about half
/// its cost (no dual-number solve per column, no mass matrix for the velocity columns); the
/// two differ in the last bits, so each keeps its own callers (integrators here, analysis and
/// gain design there) and their results stay what they were.
///
/// A model with first-order states after `[q, qdot]` (motor currents) takes the general path
/// instead: dual numbers through its whole `state_derivative` ([`StateJacobians`], whose
/// `B` it discards), one pass per column.
pub struct DynamicsJacobian<M: Mechanism> {
    /// The general path, for models with extra states.
    general: Option<(StateJacobians<M>, DMatrix<f64>, DMatrix<f64>)>,
    data: M::Data<Dual64>,
    q: Vec<Dual64>,
    qd: Vec<Dual64>,
    /// `(nq, nq)` dual `M(q)`, `(nq, nu)` dual `B(q)`, `(nq,)` dual `h(q, qdot)`.
    mass: DMatrix<Dual64>,
    input: DMatrix<Dual64>,
    bias: Vec<Dual64>,
    /// `(nq, nq)` `M(q)` and its Cholesky factor in place.
    mass_f64: DMatrix<f64>,
    /// `(nq, nx)`: `d(B u - h - M qdd)/dx`, then `d qdd / dx`.
    rhs: DMatrix<f64>,
}

impl<M: Mechanism> DynamicsJacobian<M> {
    /// Allocates the workspace for `model` (not for the hot loop).
    pub fn new(model: &M) -> Self {
        let (nq, nu, nx) = (model.nq(), model.nu(), model.nx());
        let zero = Dual64::from_re(0.0);
        let general = (model.n_extra() > 0).then(|| {
            (
                StateJacobians::new(model),
                DMatrix::zeros(nx, nx),
                DMatrix::zeros(nx, nu),
            )
        });
        Self {
            general,
            data: model.make_data(),
            q: vec![zero; nq],
            qd: vec![zero; nq],
            mass: DMatrix::from_element(nq, nq, zero),
            input: DMatrix::from_element(nq, nu, zero),
            bias: vec![zero; nq],
            mass_f64: DMatrix::zeros(nq, nq),
            rhs: DMatrix::zeros(nq, 2 * nq),
        }
    }

    /// Writes `df/dx` at `x` (row-major `(nx, nx)`) into `jac`, given `f = f(x, u)` already
    /// evaluated; `data` is the model's `f64` workspace.
    pub fn eval(
        &mut self,
        model: &M,
        data: &mut M::Data<f64>,
        x: &[f64],
        f: &[f64],
        u: &[f64],
        jac: &mut [f64],
    ) -> Result<(), ModelError> {
        let w = self;
        if let Some((general, a, b)) = w.general.as_mut() {
            general.eval(model, x, u, a, b)?;
            let nx = model.nx();
            for i in 0..nx {
                for j in 0..nx {
                    jac[i * nx + j] = a[(i, j)];
                }
            }
            return Ok(());
        }
        let nq = model.nq();
        let nx = 2 * nq;
        let (q, qd) = x.split_at(nq);
        let qdd = &f[nq..];
        for i in 0..nq {
            w.q[i] = Dual64::from_re(q[i]);
            w.qd[i] = Dual64::from_re(qd[i]);
        }
        for j in 0..nx {
            if j < nq {
                w.q[j].eps = 1.0;
            } else {
                w.qd[j - nq].eps = 1.0;
            }
            model.bias(&mut w.data, &w.q, &w.qd, &mut w.bias);
            for i in 0..nq {
                w.rhs[(i, j)] = -w.bias[i].eps;
            }
            if j < nq {
                model.mass_matrix(&mut w.data, &w.q, &mut w.mass);
                model.input_matrix(&mut w.data, &w.q, &mut w.input);
                for i in 0..nq {
                    let mut s = 0.0;
                    for (k, &a) in qdd.iter().enumerate() {
                        s += w.mass[(i, k)].eps * a;
                    }
                    for (k, &uk) in u.iter().enumerate() {
                        s -= w.input[(i, k)].eps * uk;
                    }
                    w.rhs[(i, j)] -= s;
                }
                w.q[j].eps = 0.0;
            } else {
                w.qd[j - nq].eps = 0.0;
            }
        }
        model.mass_matrix(data, q, &mut w.mass_f64);
        cholesky_in_place(&mut w.mass_f64)
            .map_err(|_| ModelError::MassMatrixNotPositiveDefinite)?;
        for j in 0..nx {
            cholesky_solve(&w.mass_f64, &mut w.rhs.as_mut_slice()[j * nq..(j + 1) * nq]);
        }
        for i in 0..nq {
            let row = &mut jac[i * nx..(i + 1) * nx];
            row.fill(0.0);
            row[nq + i] = 1.0;
            for j in 0..nx {
                jac[(nq + i) * nx + j] = w.rhs[(i, j)];
            }
        }
        Ok(())
    }
}

/// `xdot = f(x, u)` in `f64`, with a fresh workspace (not for hot loops).
pub fn state_derivative<M: Mechanism>(
    model: &M,
    x: &[f64],
    u: &[f64],
) -> Result<Vec<f64>, ModelError> {
    let mut data = model.make_data::<f64>();
    let mut xdot = vec![0.0; model.nx()];
    model.state_derivative(&mut data, x, u, &mut xdot)?;
    Ok(xdot)
}

/// `C = dy/dx (ny, nx)` of an output at `x`; `None` if the model lacks the output. Outputs
/// depend on `q` only, so the velocity (and extra-state) columns are zero.
pub fn output_jacobian<M: Mechanism>(
    model: &M,
    kind: OutputKind,
    x: &[f64],
) -> Option<DMatrix<f64>> {
    let ny = model.output_len(kind)?;
    let nq = model.nq();
    let mut data = model.make_data::<Dual64>();
    let mut c = DMatrix::zeros(ny, model.nx());
    let mut y = vec![Dual64::from_re(0.0); ny];
    for j in 0..nq {
        let qs = seeded(&x[..nq], Some(j));
        model.output(&mut data, kind, &qs, &mut y);
        for i in 0..ny {
            c[(i, j)] = y[i].eps;
        }
    }
    Some(c)
}

/// The output value at `x` (f64).
pub fn output_value<M: Mechanism>(model: &M, kind: OutputKind, x: &[f64]) -> Option<Vec<f64>> {
    let ny = model.output_len(kind)?;
    let mut data = model.make_data::<f64>();
    let mut y = vec![0.0; ny];
    model.output(&mut data, kind, &x[..model.nq()], &mut y);
    Some(y)
}

/// Time derivative of the total energy, `dE/dt = grad E . f(x, u)`, exact (dual numbers):
/// used to check the power balance `dE/dt = qdot^T B u - dissipated_power` (with extra
/// states: `E` is [`Mechanism::state_energy`], the input power that of the extra states).
pub fn energy_rate<M: Mechanism>(model: &M, x: &[f64], u: &[f64]) -> Result<f64, ModelError> {
    let xdot = state_derivative(model, x, u)?;
    let xs: Vec<Dual64> = x
        .iter()
        .zip(&xdot)
        .map(|(&v, &d)| Dual64::new(v, d))
        .collect();
    let mut data = model.make_data::<Dual64>();
    let e = model.state_energy(&mut data, &xs);
    Ok(e.total().eps)
}
