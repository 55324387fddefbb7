//! The rigid two-link planar arm in closed form: Acrobot, Pendubot, or fully actuated.
//!
//! Link `i` has mass `m_i`, length `l_i`, centre of mass at `lc_i` from its joint and rotary
//! inertia `I_i` about its centre of mass. Angles follow the convention of `docs/design.md`:
//! `theta1` from the downward vertical, `theta2` relative to link 1, counterclockwise
//! positive; hanging down is `(0, 0)`, upright `(pi, 0)`. With gravity `g = (g_x, g_y)`:
//!
//! ```text
//! M11 = I1 + I2 + m1 lc1^2 + m2 (l1^2 + lc2^2 + 2 l1 lc2 cos th2)
//! M12 = I2 + m2 (lc2^2 + l1 lc2 cos th2)
//! M22 = I2 + m2 lc2^2
//! c1  = -m2 l1 lc2 sin th2 (2 th1' th2' + th2'^2)        c2 = m2 l1 lc2 sin th2 th1'^2
//! V   = -(m1 lc1 + m2 l1) (g_x sin th1 - g_y cos th1) - m2 lc2 (g_x sin th12 - g_y cos th12)
//! G   = dV/dtheta,   h = c + G + diag(b) theta'
//! ```
//!
//! For `g = (0, -g)` this is `G1 = (m1 lc1 + m2 l1) g sin th1 + m2 lc2 g sin th12`,
//! `G2 = m2 lc2 g sin th12`. The seed text's example (point masses `m = 8 kg` at the link ends,
//! `l1 = 0.5`, `l2 = 1`, `g = 10`) gives `M = [[12 + 8 cos th2, 8 + 4 cos th2], [8 + 4 cos th2, 8]]`
//! and `C = [-4 th2' (2 th1' + th2') sin th2, 4 th1'^2 sin th2]`, as printed there. Its gravity
//! vector `G = [-80 (sin th1 + sin th12), -80 sin th12]` holds for angles measured from the
//! upright (seed slip 1): with `phi = theta - (pi, 0)` our `G` equals it, so the seed's
//! equilibrium `theta = 0` is our upright `theta = (pi, 0)`.
//!
//! This closed form is the fast path for two-link rollouts (fixed-size arithmetic, two
//! `sin_cos`, a 2x2 solve) and an independent check of the general planar chain.

use crate::error::{
    require_finite, require_non_negative, require_positive, ModelError, ParamError,
};
use crate::model::{Energy, Mechanism, OutputKind};
use crate::scalar::Real;
use crate::schema::{Bound, DefaultRule, Fixed, Param, Params, Preset, Schema, Type, Value};
use nalgebra::DMatrix;

/// Parameters of the rigid two-link arm (SI units).
#[derive(Debug, Clone, PartialEq)]
pub struct TwoLinkParams {
    /// Link masses (kg).
    pub m1: f64,
    pub m2: f64,
    /// Link lengths (m).
    pub l1: f64,
    pub l2: f64,
    /// Distances from each joint to its link's centre of mass (m).
    pub lc1: f64,
    pub lc2: f64,
    /// Rotary inertias about the centres of mass (kg m^2).
    pub i1: f64,
    pub i2: f64,
    /// Joint viscous friction (N m s / rad).
    pub b1: f64,
    pub b2: f64,
    /// Gravity vector in the plane (m/s^2); `(0, -9.81)` on Earth, `(0, 0)` horizontal.
    pub gravity: [f64; 2],
    /// Which joints have a motor: Acrobot `[false, true]`, Pendubot `[true, false]`.
    pub actuated: [bool; 2],
}

impl TwoLinkParams {
    /// The seed text's example: point masses of 8 kg at the link ends, `l1 = 0.5 m`,
    /// `l2 = 1 m`, `g = 10 m/s^2`, actuated at the elbow (Acrobot).
    pub fn seed() -> Self {
        Self {
            m1: 8.0,
            m2: 8.0,
            l1: 0.5,
            l2: 1.0,
            lc1: 0.5,
            lc2: 1.0,
            i1: 0.0,
            i2: 0.0,
            b1: 0.0,
            b2: 0.0,
            gravity: [0.0, -10.0],
            actuated: [false, true],
        }
    }

    /// Spong (1995), "The swing up control problem for the Acrobot".
    pub fn spong1995() -> Self {
        Self {
            m1: 1.0,
            m2: 1.0,
            l1: 1.0,
            l2: 2.0,
            lc1: 0.5,
            lc2: 1.0,
            i1: 0.083,
            i2: 0.33,
            b1: 0.0,
            b2: 0.0,
            gravity: [0.0, -9.8],
            actuated: [false, true],
        }
    }

    /// gymnasium's `Acrobot-v1` with `book_or_nips = "book"` (unit masses and lengths, centres
    /// of mass at mid-link, `LINK_MOI = 1` about each centre of mass, `g = 9.8`).
    pub fn gymnasium_acrobot() -> Self {
        Self {
            m1: 1.0,
            m2: 1.0,
            l1: 1.0,
            l2: 1.0,
            lc1: 0.5,
            lc2: 0.5,
            i1: 1.0,
            i2: 1.0,
            b1: 0.0,
            b2: 0.0,
            gravity: [0.0, -9.8],
            actuated: [false, true],
        }
    }

    fn validate(&self) -> Result<(), ParamError> {
        require_positive("m1", self.m1)?;
        require_positive("m2", self.m2)?;
        require_positive("l1", self.l1)?;
        require_positive("l2", self.l2)?;
        require_non_negative("lc1", self.lc1)?;
        require_non_negative("lc2", self.lc2)?;
        require_non_negative("I1", self.i1)?;
        require_non_negative("I2", self.i2)?;
        require_non_negative("b1", self.b1)?;
        require_non_negative("b2", self.b2)?;
        require_finite("gravity[0]", self.gravity[0])?;
        require_finite("gravity[1]", self.gravity[1])?;
        if !self.actuated.iter().any(|&a| a) {
            return Err(ParamError::new(
                "actuated",
                "[false, false]",
                "at least one actuated joint",
            ));
        }
        // det M = (I1 + m1 lc1^2) a3 + m2 l1^2 (I2 + m2 lc2^2 sin^2 th2) with a3 = I2 + m2 lc2^2:
        // positive for every theta2 once link 2 has inertia about joint 2 and link 1 or link 2
        // adds inertia about joint 1. Both are checked here so that forward dynamics never
        // meets a singular matrix from valid parameters.
        if self.i2 + self.m2 * self.lc2 * self.lc2 <= 0.0 {
            return Err(ParamError::new(
                "I2 + m2 lc2^2",
                0.0,
                "> 0 (link 2 needs inertia about joint 2)",
            ));
        }
        if self.i1 + self.m1 * self.lc1 * self.lc1 + self.i2 <= 0.0 {
            return Err(ParamError::new(
                "I1 + m1 lc1^2 + I2",
                0.0,
                "> 0 (the arm needs inertia about joint 1 beyond link 2's point mass)",
            ));
        }
        Ok(())
    }
}

/// Constant groupings of [`TwoLinkArm`] (see `constants`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct TwoLinkConstants {
    pub a1: f64,
    pub a2: f64,
    pub a3: f64,
    pub g1: f64,
    pub g2: f64,
    pub b1: f64,
    pub b2: f64,
    pub gx: f64,
    pub gy: f64,
    pub input_of_joint: [Option<usize>; 2],
}

/// The rigid two-link arm, validated and ready to simulate.
#[derive(Debug, Clone, PartialEq)]
pub struct TwoLinkArm {
    params: TwoLinkParams,
    /// For each joint, the index of its input, if actuated.
    input_of_joint: [Option<usize>; 2],
    nu: usize,
    // Constant groupings (Spong's theta_1..theta_5 style), computed once.
    a1: f64, // I1 + I2 + m1 lc1^2 + m2 (l1^2 + lc2^2)
    a2: f64, // m2 l1 lc2
    a3: f64, // I2 + m2 lc2^2
    g1: f64, // m1 lc1 + m2 l1
    g2: f64, // m2 lc2
}

impl TwoLinkArm {
    /// Builds the arm; `ParamError` names the first invalid parameter.
    pub fn new(params: TwoLinkParams) -> Result<Self, ParamError> {
        params.validate()?;
        let mut input_of_joint = [None, None];
        let mut nu = 0;
        for (joint, &act) in params.actuated.iter().enumerate() {
            if act {
                input_of_joint[joint] = Some(nu);
                nu += 1;
            }
        }
        let p = &params;
        Ok(Self {
            a1: p.i1 + p.i2 + p.m1 * p.lc1 * p.lc1 + p.m2 * (p.l1 * p.l1 + p.lc2 * p.lc2),
            a2: p.m2 * p.l1 * p.lc2,
            a3: p.i2 + p.m2 * p.lc2 * p.lc2,
            g1: p.m1 * p.lc1 + p.m2 * p.l1,
            g2: p.m2 * p.lc2,
            input_of_joint,
            nu,
            params,
        })
    }

    pub fn params(&self) -> &TwoLinkParams {
        &self.params
    }

    /// The constants of the closed form, for the SIMD batch path (`rollout::lanes`), which
    /// must reproduce [`Mechanism::forward_dynamics`] operation for operation.
    pub(crate) fn constants(&self) -> TwoLinkConstants {
        TwoLinkConstants {
            a1: self.a1,
            a2: self.a2,
            a3: self.a3,
            g1: self.g1,
            g2: self.g2,
            b1: self.params.b1,
            b2: self.params.b2,
            gx: self.params.gravity[0],
            gy: self.params.gravity[1],
            input_of_joint: self.input_of_joint,
        }
    }

    /// `(M11, M12, M22)` at `theta2`.
    #[inline(always)]
    fn mass_entries<T: Real>(&self, cos2: T) -> (T, T, T) {
        let a2c = T::c(self.a2) * cos2;
        (
            T::c(self.a1) + a2c + a2c,
            T::c(self.a3) + a2c,
            T::c(self.a3),
        )
    }

    /// `h(q, qdot)` from precomputed trigonometric values.
    #[inline(always)]
    fn bias_entries<T: Real>(&self, s1: T, c1: T, s2: T, s12: T, c12: T, qd: &[T]) -> (T, T) {
        let (w1, w2) = (qd[0], qd[1]);
        let a2s = T::c(self.a2) * s2;
        let [gx, gy] = self.params.gravity;
        let (gx, gy) = (T::c(gx), T::c(gy));
        // dV/dth1 and dV/dth2 for V = -g1 (gx s1 - gy c1) - g2 (gx s12 - gy c12).
        let grav12 = -T::c(self.g2) * (gx * c12 + gy * s12);
        let grav1 = -T::c(self.g1) * (gx * c1 + gy * s1) + grav12;
        let h1 = -a2s * (w2 * (w1 + w1 + w2)) + grav1 + T::c(self.params.b1) * w1;
        let h2 = a2s * w1 * w1 + grav12 + T::c(self.params.b2) * w2;
        (h1, h2)
    }

    #[inline(always)]
    fn trig<T: Real>(q: &[T]) -> (T, T, T, T, T, T) {
        let (s1, c1) = q[0].sin_cos_fast();
        let (s2, c2) = q[1].sin_cos_fast();
        // Angle addition instead of a third sin_cos: two trig calls per evaluation.
        let s12 = s1 * c2 + c1 * s2;
        let c12 = c1 * c2 - s1 * s2;
        (s1, c1, s2, c2, s12, c12)
    }
}

impl Mechanism for TwoLinkArm {
    type Data<T: Real> = ();

    fn as_two_link(&self) -> Option<&TwoLinkArm> {
        Some(self)
    }

    fn nq(&self) -> usize {
        2
    }
    fn nu(&self) -> usize {
        self.nu
    }
    fn n_joints(&self) -> usize {
        2
    }
    fn make_data<T: Real>(&self) -> Self::Data<T> {}

    fn mass_matrix<T: Real>(&self, _data: &mut (), q: &[T], out: &mut DMatrix<T>) {
        let (m11, m12, m22) = self.mass_entries(q[1].cos());
        out[(0, 0)] = m11;
        out[(0, 1)] = m12;
        out[(1, 0)] = m12;
        out[(1, 1)] = m22;
    }

    fn bias<T: Real>(&self, _data: &mut (), q: &[T], qd: &[T], out: &mut [T]) {
        let (s1, c1, s2, _c2, s12, c12) = Self::trig(q);
        let (h1, h2) = self.bias_entries(s1, c1, s2, s12, c12, qd);
        out[0] = h1;
        out[1] = h2;
    }

    fn input_matrix<T: Real>(&self, _data: &mut (), _q: &[T], out: &mut DMatrix<T>) {
        out.fill(T::zero());
        for (joint, input) in self.input_of_joint.iter().enumerate() {
            if let Some(k) = input {
                out[(joint, *k)] = T::one();
            }
        }
    }

    #[inline]
    fn forward_dynamics<T: Real>(
        &self,
        _data: &mut (),
        q: &[T],
        qd: &[T],
        u: &[T],
        qdd: &mut [T],
    ) -> Result<(), ModelError> {
        let (s1, c1, s2, c2, s12, c12) = Self::trig(q);
        let (m11, m12, m22) = self.mass_entries(c2);
        let (h1, h2) = self.bias_entries(s1, c1, s2, s12, c12, qd);
        let tau1 = match self.input_of_joint[0] {
            Some(k) => u[k],
            None => T::zero(),
        };
        let tau2 = match self.input_of_joint[1] {
            Some(k) => u[k],
            None => T::zero(),
        };
        let (r1, r2) = (tau1 - h1, tau2 - h2);
        let det = m11 * m22 - m12 * m12;
        // A NaN here comes from an overflowed state (e.g. inside an integrator stage): a
        // numerical blow-up, not an invalid mass matrix.
        if !(det.is_finite() && m11.is_finite()) {
            return Err(ModelError::NonFinite);
        }
        if !(det > T::zero() && m11 > T::zero()) {
            return Err(ModelError::MassMatrixNotPositiveDefinite);
        }
        let inv_det = T::one() / det;
        qdd[0] = (m22 * r1 - m12 * r2) * inv_det;
        qdd[1] = (m11 * r2 - m12 * r1) * inv_det;
        Ok(())
    }

    fn energy<T: Real>(&self, _data: &mut (), q: &[T], qd: &[T]) -> Energy<T> {
        let (s1, c1, _s2, c2, s12, c12) = Self::trig(q);
        let (m11, m12, m22) = self.mass_entries(c2);
        let (w1, w2) = (qd[0], qd[1]);
        let half = T::c(0.5);
        let kinetic = half * (m11 * w1 * w1 + (m12 + m12) * w1 * w2 + m22 * w2 * w2);
        let [gx, gy] = self.params.gravity;
        let (gx, gy) = (T::c(gx), T::c(gy));
        let potential =
            -T::c(self.g1) * (gx * s1 - gy * c1) - T::c(self.g2) * (gx * s12 - gy * c12);
        Energy { kinetic, potential }
    }

    fn dissipated_power<T: Real>(&self, _data: &mut (), _q: &[T], qd: &[T]) -> T {
        T::c(self.params.b1) * qd[0] * qd[0] + T::c(self.params.b2) * qd[1] * qd[1]
    }

    fn output_len(&self, kind: OutputKind) -> Option<usize> {
        match kind {
            OutputKind::Joint | OutputKind::TipPosition | OutputKind::Point(_) => Some(2),
        }
    }

    fn output<T: Real>(&self, _data: &mut (), kind: OutputKind, q: &[T], out: &mut [T]) {
        match kind {
            // Rigid links do not deflect: every point output is the joint angle.
            OutputKind::Joint | OutputKind::Point(_) => {
                out[0] = q[0];
                out[1] = q[1];
            }
            OutputKind::TipPosition => {
                let (s1, c1, _s2, _c2, s12, c12) = Self::trig(q);
                let (l1, l2) = (T::c(self.params.l1), T::c(self.params.l2));
                out[0] = l1 * s1 + l2 * s12;
                out[1] = -(l1 * c1 + l2 * c12);
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Parameters described once (see `crate::schema`).

fn half_length(p: &Params, l: &str) -> Option<Value> {
    p.real(l).ok().map(|l| Value::Real(0.5 * l))
}

/// `m l^2 / 12` as `m * (l * l) / 12`: a huge length gives `inf` (rejected) rather than an
/// overflow, and the Python layer computed it in this order before, so results are unchanged.
fn rod_inertia(p: &Params, m: &str, l: &str) -> Option<Value> {
    let (m, l) = (p.real(m).ok()?, p.real(l).ok()?);
    Some(Value::Real(m * (l * l) / 12.0))
}

const ELBOW: &[bool] = &[false, true];
const SHOULDER: &[bool] = &[true, false];

/// The two-link parameters; `actuated` is free (two_link) or fixed (acrobot, pendubot).
const fn two_link_params(actuated: &'static [bool], bound: Bound) -> [Param; 12] {
    use DefaultRule::{Derived, Value as V};
    [
        Param::real(
            "m1",
            "kg",
            "mass of link 1",
            Bound::Positive,
            V(Fixed::Real(1.0)),
        ),
        Param::real(
            "m2",
            "kg",
            "mass of link 2",
            Bound::Positive,
            V(Fixed::Real(1.0)),
        ),
        Param::real(
            "l1",
            "m",
            "length of link 1",
            Bound::Positive,
            V(Fixed::Real(1.0)),
        ),
        Param::real(
            "l2",
            "m",
            "length of link 2",
            Bound::Positive,
            V(Fixed::Real(1.0)),
        ),
        Param::real(
            "lc1",
            "m",
            "distance from joint 1 to the centre of mass of link 1",
            Bound::NonNegative,
            Derived {
                doc: "l1 / 2 (mid-link)",
                rule: |p| half_length(p, "l1"),
            },
        ),
        Param::real(
            "lc2",
            "m",
            "distance from joint 2 to the centre of mass of link 2",
            Bound::NonNegative,
            Derived {
                doc: "l2 / 2 (mid-link)",
                rule: |p| half_length(p, "l2"),
            },
        ),
        Param::real(
            "I1",
            "kg m^2",
            "rotary inertia of link 1 about its centre of mass",
            Bound::NonNegative,
            Derived {
                doc: "m1 l1^2 / 12 (slender rod)",
                rule: |p| rod_inertia(p, "m1", "l1"),
            },
        ),
        Param::real(
            "I2",
            "kg m^2",
            "rotary inertia of link 2 about its centre of mass",
            Bound::NonNegative,
            Derived {
                doc: "m2 l2^2 / 12 (slender rod)",
                rule: |p| rod_inertia(p, "m2", "l2"),
            },
        ),
        Param::real(
            "b1",
            "N m s/rad",
            "viscous friction of joint 1",
            Bound::NonNegative,
            V(Fixed::Real(0.0)),
        ),
        Param::real(
            "b2",
            "N m s/rad",
            "viscous friction of joint 2",
            Bound::NonNegative,
            V(Fixed::Real(0.0)),
        ),
        Param {
            name: "gravity",
            unit: "m/s^2",
            doc: "gravity vector in the plane; (0, -9.81) on Earth, (0, 0) horizontal",
            ty: Type::Vector2,
            bound: Bound::Finite,
            default: V(Fixed::Vector2([0.0, -9.81])),
        },
        Param {
            name: "actuated",
            unit: "",
            doc: "which joints have a motor: Acrobot [false, true], Pendubot [true, false]",
            ty: Type::BoolList,
            bound,
            default: V(Fixed::Bools(actuated)),
        },
    ]
}

fn with_actuation(mut p: TwoLinkParams, actuated: [bool; 2]) -> Params {
    p.actuated = actuated;
    p.to_params()
}

macro_rules! two_link_presets {
    ($actuated:expr) => {
        &[
            Preset {
                name: "seed",
                doc: "the seed text's example: point masses of 8 kg at the link ends, l1 = 0.5 m, \
                      l2 = 1 m, g = 10 m/s^2 (its equilibrium theta = 0 is our upright (pi, 0))",
                params: || with_actuation(TwoLinkParams::seed(), $actuated),
            },
            Preset {
                name: "spong1995",
                doc: "Spong (1995), The swing up control problem for the Acrobot",
                params: || with_actuation(TwoLinkParams::spong1995(), $actuated),
            },
            Preset {
                name: "gymnasium",
                doc: "gymnasium's Acrobot-v1 \"book\" dynamics (unit masses and lengths, \
                      LINK_MOI = 1)",
                params: || with_actuation(TwoLinkParams::gymnasium_acrobot(), $actuated),
            },
        ]
    };
}

/// The rigid two-link arm, any actuation.
pub static TWO_LINK: Schema = Schema {
    kind: "two_link",
    title: "TwoLinkArm",
    doc: "rigid two-link planar arm in closed form (Acrobot, Pendubot or fully actuated)",
    params: &two_link_params(ELBOW, Bound::None),
    presets: two_link_presets!([false, true]),
};

/// The two-link arm actuated at the elbow only.
pub static ACROBOT: Schema = Schema {
    kind: "acrobot",
    title: "Acrobot",
    doc: "two-link arm actuated at the elbow only",
    params: &two_link_params(ELBOW, Bound::Fixed),
    presets: two_link_presets!([false, true]),
};

/// The two-link arm actuated at the shoulder only.
pub static PENDUBOT: Schema = Schema {
    kind: "pendubot",
    title: "Pendubot",
    doc: "two-link arm actuated at the shoulder only",
    params: &two_link_params(SHOULDER, Bound::Fixed),
    presets: two_link_presets!([true, false]),
};

impl TwoLinkParams {
    /// From a map resolved by [`TWO_LINK`] (or [`ACROBOT`], [`PENDUBOT`]).
    pub fn from_params(p: &Params) -> Result<Self, ParamError> {
        let actuated = p.bools("actuated")?;
        let actuated: [bool; 2] = actuated.try_into().map_err(|_| {
            ParamError::new(
                "actuated",
                format!("{actuated:?}"),
                "two flags, one per joint",
            )
        })?;
        Ok(Self {
            m1: p.real("m1")?,
            m2: p.real("m2")?,
            l1: p.real("l1")?,
            l2: p.real("l2")?,
            lc1: p.real("lc1")?,
            lc2: p.real("lc2")?,
            i1: p.real("I1")?,
            i2: p.real("I2")?,
            b1: p.real("b1")?,
            b2: p.real("b2")?,
            gravity: p.vector2("gravity")?,
            actuated,
        })
    }

    /// The complete parameter map (the inverse of [`from_params`](Self::from_params)).
    pub fn to_params(&self) -> Params {
        Params::new()
            .with("m1", Value::Real(self.m1))
            .with("m2", Value::Real(self.m2))
            .with("l1", Value::Real(self.l1))
            .with("l2", Value::Real(self.l2))
            .with("lc1", Value::Real(self.lc1))
            .with("lc2", Value::Real(self.lc2))
            .with("I1", Value::Real(self.i1))
            .with("I2", Value::Real(self.i2))
            .with("b1", Value::Real(self.b1))
            .with("b2", Value::Real(self.b2))
            .with("gravity", Value::Vector2(self.gravity))
            .with("actuated", Value::Bools(self.actuated.to_vec()))
    }
}

impl TwoLinkArm {
    /// Builds the arm from a map resolved by one of the two-link schemas.
    pub fn from_params(p: &Params) -> Result<Self, ParamError> {
        Self::new(TwoLinkParams::from_params(p)?)
    }
}
