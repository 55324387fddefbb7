//! Input-output linearization of an output linear in the coordinates, `y = C q` (`C`
//! `(nu, nq)`: the joint angle, the tip angle `theta + w(L)/L`, the reflected tip, the point
//! `theta + alpha w(L)/L` of a small-deflection flexible link).
//!
//! Mechanical outputs have relative degree 2: `y'' = C qdd = C M^-1 (B u - h) = L u - a` with
//! the decoupling matrix `L = C M^-1 B` `(nu, nu)` and `a = C M^-1 h`. The law
//! `u = L^-1 (v + a)` imposes `y'' = v` exactly, with the outer loop
//! `v = y_r'' + kd (y_r' - y') + kp (y_r - y)` on a reference `y_r`. What it leaves free is the
//! zero dynamics of `y` (`flexarm.analysis.zero_dynamics`): bounded for a minimum-phase
//! output (the reflected tip, `point(alpha)` below the critical `alpha`), growing without bound
//! for a non-minimum-phase one (the tip): causal exact inversion of the tip then diverges.
//! Where `L` is singular the instance outputs NaN and records a fault.

// Index loops read as the matrix algebra they implement.
#![allow(clippy::needless_range_loop)]

use super::linalg::{actuated_coordinates, check_len, gain_matrix, matrix, ModelWork};
use super::reference::Reference;
use super::registry::{Built, Dim, KindSpec, ParamSpec, ParamType, Params};
use super::{ControlFault, Controller, ControllerInstance};
use crate::error::{ModelError, ParamError};
use crate::linalg::{cholesky_in_place, cholesky_solve, lu_in_place, lu_solve};
use crate::model::Mechanism;
use nalgebra::DMatrix;

/// `y'' = v` on `y = C q` by input-output linearization (see the module docs).
#[derive(Debug, Clone)]
pub struct OutputLinearization<M: Mechanism> {
    model: M,
    /// `(nu, nq)`.
    c: DMatrix<f64>,
    act: Vec<usize>,
    reference: Reference,
    kp: DMatrix<f64>,
    kd: DMatrix<f64>,
}

impl<M: Mechanism> OutputLinearization<M> {
    /// `c` row-major `(nu, nq)`; `reference` over the `nu` outputs (output units); `kp`
    /// (1/s^2) and `kd` (1/s) the diagonal `(nu,)` or row-major `(nu, nu)`.
    pub fn new(
        model: M,
        c: Vec<f64>,
        reference: Reference,
        kp: Vec<f64>,
        kd: Vec<f64>,
    ) -> Result<Self, ParamError> {
        let (nq, nu) = (model.nq(), model.nu());
        let act = actuated_coordinates(&model)?;
        let c = matrix("C", &c, nu, nq)?;
        check_len("reference", reference.n(), nu, "one entry per output")?;
        Ok(Self {
            model,
            c,
            act,
            reference,
            kp: gain_matrix("kp", &kp, nu)?,
            kd: gain_matrix("kd", &kd, nu)?,
        })
    }
}

struct Work<M: Mechanism> {
    ws: ModelWork<M>,
    chol: DMatrix<f64>,
    col: Vec<f64>,
    lmat: DMatrix<f64>,
    piv: Vec<usize>,
    rhs: Vec<f64>,
    yr: Vec<f64>,
    ydr: Vec<f64>,
    yddr: Vec<f64>,
}

struct Instance<'a, M: Mechanism> {
    c: &'a OutputLinearization<M>,
    w: Work<M>,
    fault: Option<ControlFault>,
}

impl<M: Mechanism> Instance<'_, M> {
    fn law(&mut self, t: f64, x: &[f64], u: &mut [f64]) -> Result<(), ModelError> {
        let c = self.c;
        let (nq, nu) = (c.model.nq(), c.model.nu());
        let w = &mut self.w;
        let (q, qd) = x.split_at(nq);
        w.ws.eval(&c.model, q, qd);
        w.chol.copy_from(&w.ws.mass);
        cholesky_in_place(&mut w.chol).map_err(|_| ModelError::MassMatrixNotPositiveDefinite)?;
        // L = C M^-1 B column by column (B selects the actuated coordinates).
        for (j, &aj) in c.act.iter().enumerate() {
            w.col.fill(0.0);
            w.col[aj] = 1.0;
            cholesky_solve(&w.chol, &mut w.col);
            for i in 0..nu {
                let mut s = 0.0;
                for k in 0..nq {
                    s += c.c[(i, k)] * w.col[k];
                }
                w.lmat[(i, j)] = s;
            }
        }
        w.col.copy_from_slice(&w.ws.bias);
        cholesky_solve(&w.chol, &mut w.col);
        c.reference.eval(t, &mut w.yr, &mut w.ydr, &mut w.yddr);
        for i in 0..nu {
            let mut y = 0.0;
            let mut yd = 0.0;
            let mut a = 0.0;
            for k in 0..nq {
                y += c.c[(i, k)] * q[k];
                yd += c.c[(i, k)] * qd[k];
                a += c.c[(i, k)] * w.col[k];
            }
            // The errors enter through kp, kd rows; accumulate v_i below.
            w.rhs[i] = a;
            w.yr[i] -= y;
            w.ydr[i] -= yd;
        }
        for i in 0..nu {
            let mut v = w.yddr[i];
            for j in 0..nu {
                v += c.kd[(i, j)] * w.ydr[j] + c.kp[(i, j)] * w.yr[j];
            }
            w.rhs[i] += v;
        }
        let det = lu_in_place(&mut w.lmat, &mut w.piv).map_err(|_| ModelError::SingularCoupling)?;
        if !det.is_finite() || det == 0.0 {
            return Err(ModelError::SingularCoupling);
        }
        lu_solve(&w.lmat, &w.piv, &mut w.rhs);
        u.copy_from_slice(&w.rhs);
        Ok(())
    }
}

impl<M: Mechanism> ControllerInstance for Instance<'_, M> {
    fn reset(&mut self, _rollout: usize, _x0: &[f64]) {
        self.fault = None;
    }
    fn control(&mut self, k: usize, t: f64, x: &[f64], u: &mut [f64]) {
        if let Err(error) = self.law(t, x, u) {
            u.fill(f64::NAN);
            self.fault.get_or_insert(ControlFault { k, t, error });
        }
    }
    fn fault(&self) -> Option<ControlFault> {
        self.fault
    }
}

impl<M: Mechanism> Controller for OutputLinearization<M> {
    fn nx(&self) -> usize {
        self.model.nx()
    }
    fn nu(&self) -> usize {
        self.model.nu()
    }
    fn instance(&self) -> Box<dyn ControllerInstance + '_> {
        let (nq, nu) = (self.model.nq(), self.model.nu());
        Box::new(Instance {
            c: self,
            w: Work {
                ws: ModelWork::new(&self.model),
                chol: DMatrix::zeros(nq, nq),
                col: vec![0.0; nq],
                lmat: DMatrix::zeros(nu, nu),
                piv: vec![0; nu],
                rhs: vec![0.0; nu],
                yr: vec![0.0; nu],
                ydr: vec![0.0; nu],
                yddr: vec![0.0; nu],
            },
            fault: None,
        })
    }
}

/// Registry description of [`OutputLinearization`].
pub const OUTPUT_LINEARIZATION: KindSpec = KindSpec {
    name: "output_linearization",
    doc: "Input-output linearization of y = C q: u = (C M^-1 B)^-1 (v + C M^-1 h) imposes \
          y'' = v = y_r'' + kd (y_r' - y') + kp (y_r - y); the zero dynamics of y are left free.",
    needs_model: true,
    params: &[
        ParamSpec::new(
            "C",
            ParamType::Matrix,
            "output units per coordinate unit",
            "output map (nu, nq), e.g. the Jacobian of point:<alpha>",
        )
        .dims(&[Dim::Nu, Dim::Nq]),
        ParamSpec::new(
            "reference",
            ParamType::Reference,
            "output units",
            "y_r over the nu outputs",
        ),
        ParamSpec::new(
            "kp",
            ParamType::Gain,
            "1/s^2",
            "proportional gain: number, (nu,) or (nu, nu)",
        ),
        ParamSpec::new(
            "kd",
            ParamType::Gain,
            "1/s",
            "derivative gain: number, (nu,) or (nu, nu)",
        ),
    ],
};

/// Builds [`OUTPUT_LINEARIZATION`] for `model`.
pub fn build_output_linearization<M: Mechanism + Clone + 'static>(
    model: &M,
    p: &Params,
) -> Result<Built, ParamError> {
    let nu = model.nu();
    // Its shape, (nu, nq), is declared once and checked by `control::build_for`.
    let (c, _) = p.array("C")?;
    Ok(Built::new(OutputLinearization::new(
        model.clone(),
        c.to_vec(),
        p.reference("reference")?,
        p.gain("kp", nu)?,
        p.gain("kd", nu)?,
    )?))
}
