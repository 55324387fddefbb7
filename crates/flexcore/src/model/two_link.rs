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
//! Transmissions (`gear`, `rotor_inertia`, see [`Transmission`]): joint `j`'s motor acts
//! through a gear of ratio `n_j`, so the joint torque is `n_j u` and the rotor's inertia
//! `J_j` appears on the joint as `n_j^2 J_j` (added to `M_jj`, as MuJoCo's `armature`). With
//! the defaults (`n = 1`, `J = 0`) the arm is exactly the closed form above and keeps the SIMD
//! batch path.
//!
//! Joint friction beyond `b`: Coulomb and Stribeck per joint (`coulomb`, `stribeck`,
//! `stribeck_velocity`, `friction_smoothing`; [`JointFriction`]), added to `h` and to the
//! dissipated power. Without it (the default) nothing is evaluated and the SIMD path is kept.
//! Joint stops (`limit_lower`, `limit_upper`, `limit_stiffness`, `limit_damping`;
//! [`JointLimit`]) likewise: one-sided spring-dampers in `h`, their spring in `V`.
//! `input_type = "voltage"` makes each input a DC motor's winding voltage ([`DcMotor`]:
//! `B` entry `n K_t / R`, back-EMF friction `n^2 K_t K_e / R` in `h`). With a winding
//! `inductance` `L > 0` the actuated joints' motor currents are states after the velocities,
//! `x = [q, qdot, i]` (one current per input, in input order):
//!
//! ```text
//! L di/dt = V - R i - K_e n qdot,      tau = n K_t i
//! ```
//!
//! The mechanical methods (`input_matrix`, `forward_dynamics`) then take the currents as their
//! input (`B` entry `n K_t`, N m/A; no back-EMF term in `h`: it acts through the winding), and
//! [`Mechanism::state_derivative`] feeds them from the state. `L = 0` (the default) is the
//! algebraic current above, bit for bit.
//!
//! This closed form is the fast path for two-link rollouts (fixed-size arithmetic, two
//! `sin_cos`, a 2x2 solve) and an independent check of the general planar chain.

use crate::error::{
    require_finite, require_non_negative, require_positive, ModelError, ParamError,
};
use crate::model::actuation::Actuation;
use crate::model::friction::JointFriction;
use crate::model::limits::JointLimit;
use crate::model::motor::{winding_states, DcMotor, Winding, Windings};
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

    /// Drake's `AcrobotPlant` defaults (`AcrobotParams`): Spong's 1995 arm with joint damping
    /// `b1 = b2 = 0.1 N m s/rad` and `g = 9.81 m/s^2`.
    pub fn drake_acrobot() -> Self {
        Self {
            b1: 0.1,
            b2: 0.1,
            gravity: [0.0, -9.81],
            ..Self::spong1995()
        }
    }

    /// dm_control's `acrobot.xml`: capsule links of unit mass and length (centres of mass
    /// mid-link, the capsules' inertias about them), joint damping 0.05, `g = 9.81`. Its motor
    /// has gear 2: use with [`Transmission::DM_CONTROL`].
    pub fn dm_control_acrobot() -> Self {
        Self {
            m1: 1.0,
            m2: 1.0,
            l1: 1.0,
            l2: 1.0,
            lc1: 0.5,
            lc2: 0.5,
            i1: 0.0955703,
            i2: 0.0953037,
            b1: 0.05,
            b2: 0.05,
            gravity: [0.0, -9.81],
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

/// Gear ratio and rotor inertia of each joint's motor (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transmission {
    /// Gear ratio `n` per joint: joint torque `n u` (used on actuated joints).
    pub gear: [f64; 2],
    /// Rotor inertia `J_m` per joint (kg m^2, motor side): `n^2 J_m` is added to `M_jj`.
    pub rotor_inertia: [f64; 2],
}

impl Transmission {
    /// dm_control's acrobot motor: gear 2 on the actuated joint(s), no rotor inertia.
    pub const DM_CONTROL: Self = Self {
        gear: [2.0, 2.0],
        rotor_inertia: [0.0, 0.0],
    };

    /// Direct drive without rotor inertia: the plain closed form.
    pub const DIRECT: Self = Self {
        gear: [1.0, 1.0],
        rotor_inertia: [0.0, 0.0],
    };

    /// The reflected inertia `n_j^2 J_j` per joint (kg m^2).
    pub fn reflected_inertia(&self) -> [f64; 2] {
        [0, 1].map(|j| self.gear[j] * self.gear[j] * self.rotor_inertia[j])
    }

    fn validate(&self) -> Result<(), ParamError> {
        for j in 0..2 {
            require_positive(&format!("gear[{j}]"), self.gear[j])?;
            require_non_negative(&format!("rotor_inertia[{j}]"), self.rotor_inertia[j])?;
            require_finite(
                &format!("gear[{j}]^2 rotor_inertia[{j}]"),
                self.reflected_inertia()[j],
            )?;
        }
        Ok(())
    }
}

/// The rigid two-link arm, validated and ready to simulate.
#[derive(Debug, Clone, PartialEq)]
pub struct TwoLinkArm {
    params: TwoLinkParams,
    transmission: Transmission,
    /// `n_j^2 J_j`, added to the diagonal of `M` (0 with [`Transmission::DIRECT`]).
    reflected: [f64; 2],
    friction: [JointFriction; 2],
    /// Whether either joint has Coulomb or Stribeck friction (one check per evaluation).
    has_friction: bool,
    limits: [JointLimit; 2],
    /// Whether either joint has a stop (one check per evaluation).
    has_limits: bool,
    /// Joint torque per unit input: the gear (torque input) or `n K_t / R` (voltage input).
    input_gain: [f64; 2],
    /// The motors, with voltage input.
    motors: Option<[DcMotor; 2]>,
    /// `n^2 K_t K_e / R` per joint (0 with torque input or inductance).
    emf_damping: [f64; 2],
    /// Winding inductance `L` per joint (H), as given (for messages).
    inductance: [f64; 2],
    /// The actuated joints' windings when their currents are states (`L > 0`), else none.
    windings: Windings,
    /// For each joint, the index of its input, if actuated.
    input_of_joint: [Option<usize>; 2],
    nu: usize,
    /// Input saturation and delay (engine-side; `None` by default).
    actuation: Option<Actuation>,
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
            transmission: Transmission::DIRECT,
            reflected: [0.0, 0.0],
            friction: [JointFriction::NONE; 2],
            has_friction: false,
            limits: [JointLimit::NONE; 2],
            has_limits: false,
            input_gain: [1.0, 1.0],
            motors: None,
            emf_damping: [0.0, 0.0],
            inductance: [0.0, 0.0],
            windings: Windings::default(),
            actuation: None,
        })
    }

    /// The arm whose actuated joint `j`'s input is clamped to `[lower[j], upper[j]]` (input
    /// units: N m, or V with voltage input; an unactuated joint's entries are ignored) and
    /// applied `delay` control periods after it is commanded (see [`Actuation`]). No bound
    /// and no delay leaves the arm as it was (and on the SIMD batch path).
    pub fn with_actuation(
        mut self,
        lower: [f64; 2],
        upper: [f64; 2],
        delay: usize,
    ) -> Result<Self, ParamError> {
        let joints: Vec<usize> = (0..2)
            .filter(|&j| self.input_of_joint[j].is_some())
            .collect();
        let a = Actuation {
            lower: joints.iter().map(|&j| lower[j]).collect(),
            upper: joints.iter().map(|&j| upper[j]).collect(),
            delay,
        };
        let names: Vec<(String, String)> = joints
            .iter()
            .map(|j| (format!("input_min[{j}]"), format!("input_max[{j}]")))
            .collect();
        a.validate(&names)?;
        // The delay line holds `delay` commands per rollout: keep it a delay, not a memory
        // request (10^6 periods is over 15 minutes at 1 kHz).
        if delay > MAX_INPUT_DELAY {
            return Err(ParamError::new(
                "input_delay",
                delay,
                format!("at most {MAX_INPUT_DELAY} control periods"),
            ));
        }
        self.actuation = (!a.is_none()).then_some(a);
        Ok(self)
    }

    /// Voltage inputs: each actuated joint's input is its DC motor's voltage (V), behind the
    /// arm's gear (see [`DcMotor`]). Call after [`with_transmission`](Self::with_transmission).
    pub fn with_motors(mut self, motors: [DcMotor; 2]) -> Result<Self, ParamError> {
        for (j, m) in motors.iter().enumerate() {
            m.validate(j)?;
        }
        let n = self.transmission.gear;
        self.input_gain = [0, 1].map(|j| motors[j].input_gain(n[j]));
        self.emf_damping = [0, 1].map(|j| motors[j].back_emf_damping(n[j]));
        self.motors = Some(motors);
        Ok(self)
    }

    /// Winding inductances `L_j` (H) of the motors: with `L > 0` on the actuated joints their
    /// currents become states (see the module docs). Call after
    /// [`with_motors`](Self::with_motors); all zero leaves the arm as it was. Every actuated
    /// joint's motor has a current state, or none: a mix is refused, as is an inductance with
    /// torque input. An unactuated joint's entry is ignored.
    pub fn with_inductance(mut self, inductance: [f64; 2]) -> Result<Self, ParamError> {
        for (j, &l) in inductance.iter().enumerate() {
            require_non_negative(&format!("inductance[{j}]"), l)?;
        }
        let actuated: Vec<usize> = (0..2)
            .filter(|&j| self.input_of_joint[j].is_some())
            .collect();
        let Some(&first) = actuated.iter().find(|&&j| inductance[j] > 0.0) else {
            return Ok(self);
        };
        let Some(motors) = self.motors else {
            return Err(ParamError::new(
                format!("inductance[{first}]"),
                inductance[first],
                "0 with input_type = 'torque' (it is a DC motor's: set input_type = 'voltage')",
            ));
        };
        if let Some(&j) = actuated.iter().find(|&&j| inductance[j] == 0.0) {
            return Err(ParamError::new(
                format!("inductance[{j}]"),
                0.0,
                format!(
                    "> 0 like inductance[{first}] (every actuated joint's motor current is a \
                     state, or none)"
                ),
            ));
        }
        let n = self.transmission.gear;
        // The mechanics sees the current: joint torque n K_t i; the back-EMF acts through the
        // winding's equation instead of as a damping in `h`. An unactuated joint's motor keeps
        // its algebraic (shorted-winding) back-EMF damping, as without inductance.
        let windings = actuated
            .iter()
            .map(|&j| Winding {
                motor: motors[j],
                gear: n[j],
                inductance: inductance[j],
                coordinate: j,
                joint: j,
            })
            .collect();
        self.windings = Windings::new(windings);
        for &j in &actuated {
            self.input_gain[j] = n[j] * motors[j].torque_constant;
            self.emf_damping[j] = 0.0;
        }
        self.inductance = inductance;
        Ok(self)
    }

    /// The winding inductances (H), if the motor currents are states.
    pub fn inductance(&self) -> Option<[f64; 2]> {
        (!self.windings.is_empty()).then_some(self.inductance)
    }

    /// The motor windings whose currents are states (none without inductance).
    pub fn windings(&self) -> &Windings {
        &self.windings
    }

    /// The DC motors, if the inputs are voltages.
    pub fn motors(&self) -> Option<&[DcMotor; 2]> {
        self.motors.as_ref()
    }

    /// The arm with stops at its joints (see [`JointLimit`]).
    pub fn with_limits(mut self, limits: [JointLimit; 2]) -> Result<Self, ParamError> {
        for (j, l) in limits.iter().enumerate() {
            l.validate(j)?;
        }
        self.has_limits = limits.iter().any(|l| !l.is_none());
        self.limits = limits;
        Ok(self)
    }

    pub fn limits(&self) -> &[JointLimit; 2] {
        &self.limits
    }

    /// The arm with Coulomb and Stribeck friction at its joints (see [`JointFriction`]).
    pub fn with_friction(mut self, friction: [JointFriction; 2]) -> Result<Self, ParamError> {
        for (j, f) in friction.iter().enumerate() {
            f.validate(j)?;
        }
        self.has_friction = friction.iter().any(|f| !f.is_none());
        self.friction = friction;
        Ok(self)
    }

    pub fn friction(&self) -> &[JointFriction; 2] {
        &self.friction
    }

    /// The arm with motors behind gears (see [`Transmission`]); `ParamError` names an invalid
    /// `gear[j]` or `rotor_inertia[j]`.
    pub fn with_transmission(mut self, t: Transmission) -> Result<Self, ParamError> {
        t.validate()?;
        self.reflected = t.reflected_inertia();
        self.input_gain = t.gear;
        self.transmission = t;
        Ok(self)
    }

    pub fn params(&self) -> &TwoLinkParams {
        &self.params
    }

    pub fn transmission(&self) -> &Transmission {
        &self.transmission
    }

    /// The joint torque of input `u` on `joint` (N m): `n_joint u`.
    #[inline(always)]
    fn joint_torque<T: Real>(&self, joint: usize, u: &[T]) -> T {
        match self.input_of_joint[joint] {
            Some(k) => T::c(self.input_gain[joint]) * u[k],
            None => T::zero(),
        }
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
        // `+ 0.0` without a transmission leaves the sums bit for bit as the SIMD path has them.
        (
            T::c(self.a1) + a2c + a2c + T::c(self.reflected[0]),
            T::c(self.a3) + a2c,
            T::c(self.a3) + T::c(self.reflected[1]),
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
        if self.has_friction {
            (
                h1 + self.friction[0].torque(w1),
                h2 + self.friction[1].torque(w2),
            )
        } else {
            (h1, h2)
        }
    }

    /// `h` with the stop torques, if the arm has stops.
    #[inline(always)]
    fn with_stops<T: Real>(&self, q: &[T], qd: &[T], h1: T, h2: T) -> (T, T) {
        let (h1, h2) = if self.motors.is_some() {
            (
                h1 + T::c(self.emf_damping[0]) * qd[0],
                h2 + T::c(self.emf_damping[1]) * qd[1],
            )
        } else {
            (h1, h2)
        };
        if self.has_limits {
            (
                h1 + self.limits[0].torque(q[0], qd[0]),
                h2 + self.limits[1].torque(q[1], qd[1]),
            )
        } else {
            (h1, h2)
        }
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
        // The SIMD lanes implement the direct-drive closed form without friction only.
        let plain = self.transmission == Transmission::DIRECT && self.motors.is_none();
        let engine_plain = self.actuation.is_none();
        (plain && engine_plain && !self.has_friction && !self.has_limits).then_some(self)
    }

    fn actuation(&self) -> Option<&Actuation> {
        self.actuation.as_ref()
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
    fn extra_states_parameter(&self) -> (&'static str, String) {
        ("inductance", format!("{:?}", self.inductance))
    }
    winding_states!();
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
        let (h1, h2) = self.with_stops(q, qd, h1, h2);
        out[0] = h1;
        out[1] = h2;
    }

    fn input_matrix<T: Real>(&self, _data: &mut (), _q: &[T], out: &mut DMatrix<T>) {
        out.fill(T::zero());
        for (joint, input) in self.input_of_joint.iter().enumerate() {
            if let Some(k) = input {
                out[(joint, *k)] = T::c(self.input_gain[joint]);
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
        let (h1, h2) = self.with_stops(q, qd, h1, h2);
        let tau1 = self.joint_torque(0, u);
        let tau2 = self.joint_torque(1, u);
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
        let mut potential =
            -T::c(self.g1) * (gx * s1 - gy * c1) - T::c(self.g2) * (gx * s12 - gy * c12);
        if self.has_limits {
            potential += self.limits[0].energy(q[0]) + self.limits[1].energy(q[1]);
        }
        Energy { kinetic, potential }
    }

    fn dissipated_power<T: Real>(&self, _data: &mut (), q: &[T], qd: &[T]) -> T {
        let mut p = T::c(self.params.b1) * qd[0] * qd[0] + T::c(self.params.b2) * qd[1] * qd[1];
        if self.has_friction {
            p += qd[0] * self.friction[0].torque(qd[0]) + qd[1] * self.friction[1].torque(qd[1]);
        }
        if self.motors.is_some() {
            p += T::c(self.emf_damping[0]) * qd[0] * qd[0]
                + T::c(self.emf_damping[1]) * qd[1] * qd[1];
        }
        if self.has_limits {
            p += self.limits[0].dissipated_power(q[0], qd[0])
                + self.limits[1].dissipated_power(q[1], qd[1]);
        }
        p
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
const fn two_link_params(actuated: &'static [bool], bound: Bound) -> [Param; 30] {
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
        Param {
            name: "gear",
            unit: "",
            doc: "gear ratio n of each joint's motor: joint torque n u (actuated joints)",
            ty: Type::Vector2,
            bound: Bound::Positive,
            default: V(Fixed::Vector2([1.0, 1.0])),
        },
        Param {
            name: "rotor_inertia",
            unit: "kg m^2",
            doc: "rotor inertia J_m of each joint's motor (motor side); n^2 J_m is added to the \
                  joint's diagonal of M (MuJoCo's armature)",
            ty: Type::Vector2,
            bound: Bound::NonNegative,
            default: V(Fixed::Vector2([0.0, 0.0])),
        },
        Param {
            name: "coulomb",
            unit: "N m",
            doc: "Coulomb friction level F_c of each joint (smoothed: (F_c + F_s exp(-(v/v_s)^2)) \
                  tanh(v/friction_smoothing))",
            ty: Type::Vector2,
            bound: Bound::NonNegative,
            default: V(Fixed::Vector2([0.0, 0.0])),
        },
        Param {
            name: "stribeck",
            unit: "N m",
            doc: "static friction F_s of each joint above its Coulomb level (breakaway F_c + F_s)",
            ty: Type::Vector2,
            bound: Bound::NonNegative,
            default: V(Fixed::Vector2([0.0, 0.0])),
        },
        Param {
            name: "stribeck_velocity",
            unit: "rad/s",
            doc: "Stribeck velocity v_s of each joint (static friction fades over it)",
            ty: Type::Vector2,
            bound: Bound::Positive,
            default: V(Fixed::Vector2([0.1, 0.1])),
        },
        Param::real(
            "friction_smoothing",
            "rad/s",
            "velocity scale of the tanh that regularises the Coulomb and Stribeck sign (a joint \
             below breakaway creeps at about this speed)",
            Bound::Positive,
            V(Fixed::Real(1e-3)),
        ),
        Param {
            name: "limit_lower",
            unit: "rad",
            doc: "lower stop of each joint angle (-inf: none); a one-sided spring-damper beyond it",
            ty: Type::Vector2,
            bound: Bound::None,
            default: V(Fixed::Vector2([f64::NEG_INFINITY, f64::NEG_INFINITY])),
        },
        Param {
            name: "limit_upper",
            unit: "rad",
            doc: "upper stop of each joint angle (inf: none)",
            ty: Type::Vector2,
            bound: Bound::None,
            default: V(Fixed::Vector2([f64::INFINITY, f64::INFINITY])),
        },
        Param {
            name: "limit_stiffness",
            unit: "N m/rad",
            doc: "stiffness k of each joint's stops (penetration at most v sqrt(J / k))",
            ty: Type::Vector2,
            bound: Bound::NonNegative,
            default: V(Fixed::Vector2([1e4, 1e4])),
        },
        Param {
            name: "limit_damping",
            unit: "N m s/rad",
            doc: "damping c of each joint's stops (push only: the stop never pulls)",
            ty: Type::Vector2,
            bound: Bound::NonNegative,
            default: V(Fixed::Vector2([0.0, 0.0])),
        },
        Param {
            name: "input_type",
            unit: "",
            doc: "what the inputs are: 'torque' (motor torque, N m) or 'voltage' (a DC motor's \
                  winding voltage, V, through torque_constant, back_emf, resistance and gear)",
            ty: Type::Choice(&["torque", "voltage"]),
            bound: Bound::None,
            default: V(Fixed::Choice("torque")),
        },
        Param {
            name: "torque_constant",
            unit: "N m/A",
            doc: "torque constant K_t of each joint's DC motor (input_type = 'voltage')",
            ty: Type::Vector2,
            bound: Bound::Positive,
            default: V(Fixed::Vector2([0.1, 0.1])),
        },
        Param {
            name: "back_emf",
            unit: "V s/rad",
            doc: "back-EMF constant K_e of each joint's DC motor (K_t in SI units)",
            ty: Type::Vector2,
            bound: Bound::NonNegative,
            default: V(Fixed::Vector2([0.1, 0.1])),
        },
        Param {
            name: "resistance",
            unit: "ohm",
            doc: "winding resistance R of each joint's DC motor",
            ty: Type::Vector2,
            bound: Bound::Positive,
            default: V(Fixed::Vector2([1.0, 1.0])),
        },
        Param {
            name: "inductance",
            unit: "H",
            doc: "winding inductance L of each joint's DC motor (input_type = 'voltage'); L > 0 \
                  makes the actuated joints' motor currents states after the velocities, \
                  x = [q, qdot, i], with L di/dt = V - R i - K_e n qdot; 0: algebraic current",
            ty: Type::Vector2,
            bound: Bound::NonNegative,
            default: V(Fixed::Vector2([0.0, 0.0])),
        },
        Param {
            name: "input_min",
            unit: "N m or V",
            doc: "lower limit of each actuated joint's input (its units: N m, V with voltage \
                  input; -inf: none); the engine clamps and records the applied input",
            ty: Type::Vector2,
            bound: Bound::None,
            default: V(Fixed::Vector2([f64::NEG_INFINITY, f64::NEG_INFINITY])),
        },
        Param {
            name: "input_max",
            unit: "N m or V",
            doc: "upper limit of each actuated joint's input (inf: none)",
            ty: Type::Vector2,
            bound: Bound::None,
            default: V(Fixed::Vector2([f64::INFINITY, f64::INFINITY])),
        },
        Param {
            name: "input_delay",
            unit: "control periods",
            doc: "pure input delay: the input applied in control period k is the one commanded \
                  in period k - input_delay (zero before), in whole control periods",
            ty: Type::Integer,
            bound: Bound::NonNegative,
            default: V(Fixed::Integer(0)),
        },
    ]
}

fn with_actuation(mut p: TwoLinkParams, actuated: [bool; 2]) -> Params {
    p.actuated = actuated;
    p.to_params()
}

fn with_transmission(p: Params, t: Transmission) -> Params {
    p.with("gear", Value::Vector2(t.gear))
        .with("rotor_inertia", Value::Vector2(t.rotor_inertia))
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
            Preset {
                name: "drake",
                doc: "Drake's AcrobotPlant defaults (Spong's 1995 arm with b1 = b2 = 0.1 N m s/rad, \
                      g = 9.81 m/s^2)",
                params: || with_actuation(TwoLinkParams::drake_acrobot(), $actuated),
            },
            Preset {
                name: "dm_control",
                doc: "dm_control's acrobot (capsule links: m = 1, l = 1, lc = 0.5, \
                      I1 = 0.0955703, I2 = 0.0953037, b = 0.05, g = 9.81) with its motor's \
                      gear 2 (its control u in [-1, 1] is this arm's input)",
                params: || {
                    with_transmission(
                        with_actuation(TwoLinkParams::dm_control_acrobot(), $actuated),
                        Transmission::DM_CONTROL,
                    )
                },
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
    input_names: &["shoulder torque", "elbow torque"],
};

/// The two-link arm actuated at the elbow only.
pub static ACROBOT: Schema = Schema {
    kind: "acrobot",
    title: "Acrobot",
    doc: "two-link arm actuated at the elbow only",
    params: &two_link_params(ELBOW, Bound::Fixed),
    presets: two_link_presets!([false, true]),
    input_names: &["shoulder torque", "elbow torque"],
};

/// The two-link arm actuated at the shoulder only.
pub static PENDUBOT: Schema = Schema {
    kind: "pendubot",
    title: "Pendubot",
    doc: "two-link arm actuated at the shoulder only",
    params: &two_link_params(SHOULDER, Bound::Fixed),
    presets: two_link_presets!([true, false]),
    input_names: &["shoulder torque", "elbow torque"],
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

/// The largest `input_delay` (control periods).
pub const MAX_INPUT_DELAY: usize = 1_000_000;

/// `input_delay` as a count of control periods (the schema has checked `>= 0`).
fn input_delay(p: &Params) -> Result<usize, ParamError> {
    let d = p.integer("input_delay")?;
    usize::try_from(d).map_err(|_| ParamError::new("input_delay", d, "an integer >= 0"))
}

impl TwoLinkArm {
    /// Builds the arm from a map resolved by one of the two-link schemas.
    pub fn from_params(p: &Params) -> Result<Self, ParamError> {
        let (fc, fs, vs) = (
            p.vector2("coulomb")?,
            p.vector2("stribeck")?,
            p.vector2("stribeck_velocity")?,
        );
        let eps = p.real("friction_smoothing")?;
        let friction = [0, 1].map(|j| JointFriction {
            coulomb: fc[j],
            stribeck: fs[j],
            stribeck_velocity: vs[j],
            smoothing: eps,
        });
        let arm = Self::new(TwoLinkParams::from_params(p)?)?
            .with_transmission(Transmission {
                gear: p.vector2("gear")?,
                rotor_inertia: p.vector2("rotor_inertia")?,
            })?
            .with_friction(friction)?
            .with_limits({
                let (lo, hi) = (p.vector2("limit_lower")?, p.vector2("limit_upper")?);
                let (k, c) = (p.vector2("limit_stiffness")?, p.vector2("limit_damping")?);
                [0, 1].map(|j| JointLimit {
                    lower: lo[j],
                    upper: hi[j],
                    stiffness: k[j],
                    damping: c[j],
                })
            })?
            .with_actuation(
                p.vector2("input_min")?,
                p.vector2("input_max")?,
                input_delay(p)?,
            )?;
        let inductance = p.vector2("inductance")?;
        if p.choice("input_type")? == "torque" {
            return arm.with_inductance(inductance);
        }
        let (kt, ke, r) = (
            p.vector2("torque_constant")?,
            p.vector2("back_emf")?,
            p.vector2("resistance")?,
        );
        arm.with_motors([0, 1].map(|j| DcMotor {
            torque_constant: kt[j],
            back_emf: ke[j],
            resistance: r[j],
        }))?
        .with_inductance(inductance)
    }
}
