//! Partial feedback linearization (Spong 1994, "Partial feedback linearization of
//! underactuated mechanical systems", IROS).
//!
//! Split the coordinates into the actuated joints `a` (driven by the inputs, from `B`) and the
//! passive coordinates `p` (unactuated joints and, on a flexible arm, every modal coordinate):
//!
//! ```text
//! M_aa qdd_a + M_ap qdd_p + h_a = tau
//! M_pa qdd_a + M_pp qdd_p + h_p = 0
//! ```
//!
//! * **Collocated** ([`CollocatedPfl`]): eliminating `qdd_p` gives
//!   `Mbar qdd_a + hbar = tau` with `Mbar = M_aa - M_ap M_pp^-1 M_pa`,
//!   `hbar = h_a - M_ap M_pp^-1 h_p`; `tau = Mbar v + hbar` imposes `qdd_a = v` exactly, for
//!   any `v`. Always possible (`M_pp` is SPD). This is the "dynamic compensation" the seed
//!   writes as `-M^-1 (C + G)`: that expression is an acceleration, not a torque (docs/design.md,
//!   slip 4); the torque that imposes an acceleration under underactuation is this one.
//! * **Non-collocated** ([`NonCollocatedPfl`]): commanding `qdd_p = v_p` requires solving the
//!   passive rows for `qdd_a = -M_pa^-1 (M_pp v_p + h_p)`, so `M_pa` must be square and
//!   invertible (Spong's strong inertial coupling); then `tau = M_aa qdd_a + M_ap v_p + h_a`.
//!
//! Geared or voltage-driven arms: the torque is divided by each input's gain (gear `n`, or a
//! DC motor's `n K_t / R`; `linalg::actuated_inputs`), the rotor inertia and back-EMF being
//! part of `M` and `h`, so `qdd_a = v` (or `qdd_p = v_p`) holds exactly as on direct drive.
//!
//! Both use an outer PD loop `v = qdd_r + Kd (qd_r - qd) + Kp (q_r - q)` on the linearized
//! coordinates.

// Index loops read as the matrix algebra they implement.
#![allow(clippy::needless_range_loop)]

use super::linalg::{actuated_inputs, check_len, gain_matrix, ModelWork};
use super::reference::Reference;
use super::{ControlFault, Controller, ControllerInstance};
use crate::error::{require_non_negative, ModelError, ParamError};
use crate::linalg::{cholesky_in_place, cholesky_solve, lu_in_place, lu_solve};
use crate::model::Mechanism;
use nalgebra::DMatrix;

/// Actuated/passive index split of a model (shared, immutable).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Split {
    /// Coordinate driven by input `k`.
    pub act: Vec<usize>,
    /// Every other coordinate, ascending.
    pub pas: Vec<usize>,
    /// Joint torque per unit of input `k` (1 direct drive, the gear, a motor's `n K_t / R`).
    pub gain: Vec<f64>,
}

impl Split {
    pub fn of<M: Mechanism>(model: &M) -> Result<Self, ParamError> {
        let (act, gain) = actuated_inputs(model)?;
        let pas = (0..model.nq()).filter(|i| !act.contains(i)).collect();
        Ok(Self { act, pas, gain })
    }
}

/// Per-instance buffers of the PFL computations.
pub(crate) struct PflWork<M: Mechanism> {
    pub ws: ModelWork<M>,
    /// `M_pp` factor (collocated) `(np, np)`.
    mpp: DMatrix<f64>,
    /// `M_pp^-1 M_pa` `(np, na)`.
    x: DMatrix<f64>,
    /// `M_pp^-1 h_p`, then scratch `(np,)`.
    y: Vec<f64>,
    col: Vec<f64>,
    /// `M_pa` LU factor (non-collocated) `(na, na)`, its pivots and a right-hand side.
    mpa: DMatrix<f64>,
    piv: Vec<usize>,
    rhs: Vec<f64>,
}

impl<M: Mechanism> PflWork<M> {
    pub fn new(model: &M, split: &Split) -> Self {
        let (na, np) = (split.act.len(), split.pas.len());
        Self {
            ws: ModelWork::new(model),
            mpp: DMatrix::zeros(np, np),
            x: DMatrix::zeros(np, na),
            y: vec![0.0; np],
            col: vec![0.0; np],
            mpa: DMatrix::zeros(na, na),
            piv: vec![0; na],
            rhs: vec![0.0; na],
        }
    }

    /// Collocated PFL: the input `u = (Mbar v + hbar) / gain` `(na,)` at `(q, qd)` (the joint
    /// torque over the input gain), imposing `qdd_a = v`.
    pub fn collocated(
        &mut self,
        model: &M,
        split: &Split,
        q: &[f64],
        qd: &[f64],
        v: &[f64],
        tau: &mut [f64],
    ) -> Result<(), ModelError> {
        self.ws.eval(model, q, qd);
        let (act, pas) = (&split.act, &split.pas);
        let np = pas.len();
        let m = &self.ws.mass;
        let h = &self.ws.bias;
        if np > 0 {
            for (i, &pi) in pas.iter().enumerate() {
                for (j, &pj) in pas.iter().enumerate() {
                    self.mpp[(i, j)] = m[(pi, pj)];
                }
            }
            if cholesky_in_place(&mut self.mpp).is_err() {
                return Err(ModelError::MassMatrixNotPositiveDefinite);
            }
            for (j, &aj) in act.iter().enumerate() {
                for (i, &pi) in pas.iter().enumerate() {
                    self.col[i] = m[(pi, aj)];
                }
                cholesky_solve(&self.mpp, &mut self.col);
                for i in 0..np {
                    self.x[(i, j)] = self.col[i];
                }
            }
            for (i, &pi) in pas.iter().enumerate() {
                self.y[i] = h[pi];
            }
            cholesky_solve(&self.mpp, &mut self.y);
        }
        for (r, &ar) in act.iter().enumerate() {
            let mut hbar = h[ar];
            for (k, &pk) in pas.iter().enumerate() {
                hbar -= m[(ar, pk)] * self.y[k];
            }
            let mut acc = hbar;
            for (j, &aj) in act.iter().enumerate() {
                let mut mbar = m[(ar, aj)];
                for (k, &pk) in pas.iter().enumerate() {
                    mbar -= m[(ar, pk)] * self.x[(k, j)];
                }
                acc += mbar * v[j];
            }
            tau[r] = acc / split.gain[r];
        }
        Ok(())
    }

    /// Non-collocated PFL: the input `u` (joint torque over the input gain) imposing
    /// `qdd_p = v_p` (`np = na` required). Returns
    /// `Ok(det M_pa)`; when `|det M_pa| < det_min` returns `Err(SingularCoupling)` and leaves
    /// `tau` untouched.
    #[allow(clippy::too_many_arguments)]
    pub fn non_collocated(
        &mut self,
        model: &M,
        split: &Split,
        q: &[f64],
        qd: &[f64],
        vp: &[f64],
        det_min: f64,
        tau: &mut [f64],
    ) -> Result<f64, ModelError> {
        self.ws.eval(model, q, qd);
        let (act, pas) = (&split.act, &split.pas);
        let m = &self.ws.mass;
        let h = &self.ws.bias;
        for (i, &pi) in pas.iter().enumerate() {
            for (j, &aj) in act.iter().enumerate() {
                self.mpa[(i, j)] = m[(pi, aj)];
            }
        }
        let det =
            lu_in_place(&mut self.mpa, &mut self.piv).map_err(|_| ModelError::SingularCoupling)?;
        if det.is_nan() || det.abs() < det_min {
            return Err(ModelError::SingularCoupling);
        }
        // qdd_a = -M_pa^-1 (M_pp v_p + h_p)
        for (i, &pi) in pas.iter().enumerate() {
            let mut s = h[pi];
            for (j, &pj) in pas.iter().enumerate() {
                s += m[(pi, pj)] * vp[j];
            }
            self.rhs[i] = -s;
        }
        lu_solve(&self.mpa, &self.piv, &mut self.rhs);
        for (r, &ar) in act.iter().enumerate() {
            let mut acc = h[ar];
            for (j, &aj) in act.iter().enumerate() {
                acc += m[(ar, aj)] * self.rhs[j];
            }
            for (j, &pj) in pas.iter().enumerate() {
                acc += m[(ar, pj)] * vp[j];
            }
            tau[r] = acc / split.gain[r];
        }
        Ok(det)
    }
}

/// Outer PD loop shared by both PFL controllers.
#[derive(Debug, Clone)]
struct OuterPd {
    reference: Reference,
    kp: DMatrix<f64>,
    kd: DMatrix<f64>,
}

impl OuterPd {
    fn new(reference: Reference, kp: &[f64], kd: &[f64], n: usize) -> Result<Self, ParamError> {
        check_len(
            "reference",
            reference.n(),
            n,
            "one entry per linearized coordinate",
        )?;
        Ok(Self {
            reference,
            kp: gain_matrix("kp", kp, n)?,
            kd: gain_matrix("kd", kd, n)?,
        })
    }

    /// `buf.v = qdd_r + Kd (qd_r - qd_c) + Kp (q_r - q_c)` over coordinates `idx`.
    #[inline]
    fn eval(&self, t: f64, x: &[f64], nq: usize, idx: &[usize], buf: &mut RefBuf) {
        self.reference
            .eval(t, &mut buf.q, &mut buf.qd, &mut buf.qdd);
        for i in 0..idx.len() {
            let mut a = buf.qdd[i];
            for (j, &c) in idx.iter().enumerate() {
                a +=
                    self.kd[(i, j)] * (buf.qd[j] - x[nq + c]) + self.kp[(i, j)] * (buf.q[j] - x[c]);
            }
            buf.v[i] = a;
        }
    }
}

struct RefBuf {
    q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
    v: Vec<f64>,
}

impl RefBuf {
    fn new(n: usize) -> Self {
        Self {
            q: vec![0.0; n],
            qd: vec![0.0; n],
            qdd: vec![0.0; n],
            v: vec![0.0; n],
        }
    }
}

/// Collocated PFL of the actuated joints with an outer PD loop: `qdd_a = v`,
/// `v = qdd_r + Kd (qd_r - qd_a) + Kp (q_r - q_a)`. Works on any joint-torque
/// [`Mechanism`] (rigid or flexible; on a fully actuated rigid arm it is computed torque).
/// A model evaluation failure (mass matrix not positive definite) outputs NaN and records a
/// fault.
#[derive(Debug, Clone)]
pub struct CollocatedPfl<M: Mechanism> {
    model: M,
    split: Split,
    outer: OuterPd,
}

impl<M: Mechanism> CollocatedPfl<M> {
    /// `reference` over the `nu` actuated joints (input order); `kp` (1/s^2), `kd` (1/s) as the
    /// diagonal `(nu,)` or row-major `(nu, nu)`.
    pub fn new(
        model: M,
        reference: Reference,
        kp: Vec<f64>,
        kd: Vec<f64>,
    ) -> Result<Self, ParamError> {
        let split = Split::of(&model)?;
        let outer = OuterPd::new(reference, &kp, &kd, split.act.len())?;
        Ok(Self {
            model,
            split,
            outer,
        })
    }

    /// The commanded acceleration `v` `(nu,)` of the actuated joints at `(t, x)`
    /// (allocates; for analysis and tests).
    pub fn commanded_acceleration(&self, t: f64, x: &[f64]) -> Vec<f64> {
        let n = self.split.act.len();
        let mut buf = RefBuf::new(n);
        self.outer
            .eval(t, x, self.model.nq(), &self.split.act, &mut buf);
        buf.v
    }

    /// Coordinates driven by the inputs (input order).
    pub fn actuated(&self) -> &[usize] {
        &self.split.act
    }
}

struct CollocatedInstance<'a, M: Mechanism> {
    c: &'a CollocatedPfl<M>,
    work: PflWork<M>,
    buf: RefBuf,
    fault: Option<ControlFault>,
}

impl<M: Mechanism> ControllerInstance for CollocatedInstance<'_, M> {
    fn reset(&mut self, _rollout: usize, _x0: &[f64]) {
        self.fault = None;
    }
    fn control(&mut self, k: usize, t: f64, x: &[f64], u: &mut [f64]) {
        let c = self.c;
        let nq = c.model.nq();
        c.outer.eval(t, x, nq, &c.split.act, &mut self.buf);
        let (q, qd) = x.split_at(nq);
        if let Err(e) = self
            .work
            .collocated(&c.model, &c.split, q, qd, &self.buf.v, u)
        {
            u.fill(f64::NAN);
            self.fault.get_or_insert(ControlFault { k, t, error: e });
        }
    }
    fn fault(&self) -> Option<ControlFault> {
        self.fault
    }
}

impl<M: Mechanism> Controller for CollocatedPfl<M> {
    fn nx(&self) -> usize {
        self.model.nx()
    }
    fn nu(&self) -> usize {
        self.model.nu()
    }
    fn instance(&self) -> Box<dyn ControllerInstance + '_> {
        Box::new(CollocatedInstance {
            c: self,
            work: PflWork::new(&self.model, &self.split),
            buf: RefBuf::new(self.split.act.len()),
            fault: None,
        })
    }
}

/// What a non-collocated PFL instance does where `|det M_pa|` is below its threshold.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SingularPolicy {
    /// Output `u = 0` for that control period and record a
    /// [`ControlFault`] (`ModelError::SingularCoupling`) readable through
    /// [`ControllerInstance::fault`]; the rollout continues.
    #[default]
    ZeroAndReport,
    /// Output `u = NaN` (and record the fault): the batch engine stops the rollout and flags it
    /// `non_finite` at that step, so the condition is visible in a batch's status array.
    Nan,
}

/// Non-collocated PFL of the passive coordinates with an outer PD loop: `qdd_p = v_p`,
/// `v_p = qdd_r + Kd (qd_r - qd_p) + Kp (q_r - q_p)`. Needs as many passive coordinates as
/// inputs (e.g. the Acrobot's shoulder, the Pendubot's elbow) and `M_pa` invertible at the
/// state: where `|det M_pa| < det_min` the [`SingularPolicy`] applies.
#[derive(Debug, Clone)]
pub struct NonCollocatedPfl<M: Mechanism> {
    model: M,
    split: Split,
    outer: OuterPd,
    det_min: f64,
    policy: SingularPolicy,
}

impl<M: Mechanism> NonCollocatedPfl<M> {
    /// `reference` over the passive coordinates (ascending index order); `kp`, `kd` as the
    /// diagonal or row-major square matrix; `det_min >= 0` is the threshold on `|det M_pa|`
    /// (units of `M_pa`'s entries to the power `nu`, kg m^2 for a two-link arm).
    pub fn new(
        model: M,
        reference: Reference,
        kp: Vec<f64>,
        kd: Vec<f64>,
        det_min: f64,
        policy: SingularPolicy,
    ) -> Result<Self, ParamError> {
        let split = Split::of(&model)?;
        if split.pas.len() != split.act.len() {
            return Err(ParamError::new(
                "model",
                format!(
                    "{} passive coordinates, {} inputs",
                    split.pas.len(),
                    split.act.len()
                ),
                "as many passive coordinates as inputs (square coupling M_pa)",
            ));
        }
        require_non_negative("det_min", det_min)?;
        let outer = OuterPd::new(reference, &kp, &kd, split.pas.len())?;
        Ok(Self {
            model,
            split,
            outer,
            det_min,
            policy,
        })
    }

    /// The commanded passive acceleration `v_p` at `(t, x)` (allocates; for analysis).
    pub fn commanded_acceleration(&self, t: f64, x: &[f64]) -> Vec<f64> {
        let mut buf = RefBuf::new(self.split.pas.len());
        self.outer
            .eval(t, x, self.model.nq(), &self.split.pas, &mut buf);
        buf.v
    }

    /// Passive coordinates (ascending).
    pub fn passive(&self) -> &[usize] {
        &self.split.pas
    }
}

struct NonCollocatedInstance<'a, M: Mechanism> {
    c: &'a NonCollocatedPfl<M>,
    work: PflWork<M>,
    buf: RefBuf,
    fault: Option<ControlFault>,
}

impl<M: Mechanism> ControllerInstance for NonCollocatedInstance<'_, M> {
    fn reset(&mut self, _rollout: usize, _x0: &[f64]) {
        self.fault = None;
    }
    fn control(&mut self, k: usize, t: f64, x: &[f64], u: &mut [f64]) {
        let c = self.c;
        let nq = c.model.nq();
        c.outer.eval(t, x, nq, &c.split.pas, &mut self.buf);
        let (q, qd) = x.split_at(nq);
        if let Err(e) =
            self.work
                .non_collocated(&c.model, &c.split, q, qd, &self.buf.v, c.det_min, u)
        {
            u.fill(match c.policy {
                SingularPolicy::ZeroAndReport => 0.0,
                SingularPolicy::Nan => f64::NAN,
            });
            self.fault.get_or_insert(ControlFault { k, t, error: e });
        }
    }
    fn fault(&self) -> Option<ControlFault> {
        self.fault
    }
}

impl<M: Mechanism> Controller for NonCollocatedPfl<M> {
    fn nx(&self) -> usize {
        self.model.nx()
    }
    fn nu(&self) -> usize {
        self.model.nu()
    }
    fn instance(&self) -> Box<dyn ControllerInstance + '_> {
        Box::new(NonCollocatedInstance {
            c: self,
            work: PflWork::new(&self.model, &self.split),
            buf: RefBuf::new(self.split.pas.len()),
            fault: None,
        })
    }
}

use super::registry::{Bound, Built, KindSpec, ParamDefault, ParamSpec, ParamType, Params};

/// Registry description of [`CollocatedPfl`].
pub const COLLOCATED_PFL: KindSpec = KindSpec {
    name: "collocated_pfl",
    doc: "Collocated partial feedback linearization (Spong 1994) with an outer PD loop on the \
          actuated joints.",
    needs_model: true,
    params: &[
        ParamSpec::new(
            "reference",
            ParamType::Reference,
            "rad",
            "over the actuated joints, in input order",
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

/// Builds [`COLLOCATED_PFL`] for `model`.
pub fn build_collocated_pfl<M: Mechanism + Clone + 'static>(
    model: &M,
    p: &Params,
) -> Result<Built, ParamError> {
    let n = model.nu();
    Ok(Built::new(CollocatedPfl::new(
        model.clone(),
        p.reference("reference")?,
        p.gain("kp", n)?,
        p.gain("kd", n)?,
    )?))
}

/// Registry description of [`NonCollocatedPfl`].
pub const NON_COLLOCATED_PFL: KindSpec = KindSpec {
    name: "non_collocated_pfl",
    doc: "Non-collocated partial feedback linearization (Spong 1994): an outer PD loop on as \
          many passive coordinates as inputs; needs M_pa invertible.",
    needs_model: true,
    params: &[
        ParamSpec::new(
            "reference",
            ParamType::Reference,
            "rad",
            "over the passive coordinates",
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
        ParamSpec::new(
            "det_min",
            ParamType::Real,
            "kg m^2 (two links)",
            "singularity threshold on |det M_pa|",
        )
        .default(ParamDefault::Real(1e-9))
        .bound(Bound::AtLeast(0.0)),
        ParamSpec::new(
            "singular",
            ParamType::Choice(&["zero", "nan"]),
            "",
            "below det_min: output 0 for the period, or NaN (stops the rollout)",
        )
        .default(ParamDefault::Choice("zero")),
    ],
};

/// Builds [`NON_COLLOCATED_PFL`] for `model`.
pub fn build_non_collocated_pfl<M: Mechanism + Clone + 'static>(
    model: &M,
    p: &Params,
) -> Result<Built, ParamError> {
    let n = model.nu();
    let policy = match p.text("singular")? {
        "nan" => SingularPolicy::Nan,
        _ => SingularPolicy::ZeroAndReport,
    };
    Ok(Built::new(NonCollocatedPfl::new(
        model.clone(),
        p.reference("reference")?,
        p.gain("kp", n)?,
        p.gain("kd", n)?,
        p.real("det_min")?,
        policy,
    )?))
}
