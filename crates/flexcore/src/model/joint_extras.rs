//! The per-joint extras of a real drive, added around any model's own assembly: a motor behind
//! a gear with rotor inertia, Coulomb and Stribeck friction, hard stops, a DC motor driven by
//! its voltage, and the actuator's input limits and delay.
//!
//! A model describes each joint's drive by a [`JointDrive`] and says where its terms act by a
//! [`Placement`]: the joint's coordinate (friction, stops) and the coordinate its motor turns
//! (rotor inertia, back-EMF, input). For a chain both are the joint angle; for the
//! flexible-joint arm the motor turns the motor angle, behind the spring. Around the model's
//! `M qdd + h = B u`, [`JointExtras`] adds, per joint with gear `n`:
//!
//! ```text
//! M[m, m]  += n^2 J_m                                        (reflected rotor inertia)
//! h[j]     += tau_f(qdot_j) + tau_stop(q_j, qdot_j)          (friction, stops)
//! h[m]     += (n^2 K_t K_e / R) qdot_m                       (back-EMF, voltage input)
//! B[m, k]   = g_k = n, or n K_t / R with voltage input       (input gain)
//! T        += 1/2 n^2 J_m qdot_m^2,   V += k d^2 / 2         (rotor, stop springs)
//! P_d      += qdot_j tau_f + P_stop + (n^2 K_t K_e / R) qdot_m^2
//! ```
//!
//! with the friction of [`JointFriction`], the stops of [`JointLimit`] and the motor of
//! [`DcMotor`], so `dE/dt = qdot' B u - P_d` keeps holding. Only the terms that are set are
//! stored (short lists of `(coordinate, term)`): a model with none evaluates nothing more, and
//! [`JointExtras::is_none`] tells it to keep its own fast paths, bit for bit.
//!
//! The parameters are described once here ([`joint_params`], [`model_params`]) with the
//! names of the two-link arm's, for every model that takes a per-joint drive.

use crate::error::{require_finite, require_non_negative, require_positive, ParamError};
use crate::model::actuation::Actuation;
use crate::model::friction::JointFriction;
use crate::model::limits::JointLimit;
use crate::model::motor::{DcMotor, Winding, Windings};
use crate::model::two_link::MAX_INPUT_DELAY;
use crate::model::Energy;
use crate::scalar::Real;
use crate::schema::{Bound, DefaultRule, Fixed, Param, Params, Type};
use nalgebra::DMatrix;

/// The drive of one joint (see the module docs). [`JointDrive::NONE`] adds nothing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointDrive {
    /// Gear ratio `n` (> 0): joint torque `n u`, reflected inertia `n^2 J_m`.
    pub gear: f64,
    /// Rotor inertia `J_m` (kg m^2, motor side).
    pub rotor_inertia: f64,
    /// Coulomb and Stribeck friction of the joint.
    pub friction: JointFriction,
    /// Hard stops of the joint.
    pub limit: JointLimit,
    /// The DC motor, with voltage input (`None`: the input is the motor torque).
    pub motor: Option<DcMotor>,
    /// The motor's winding inductance `L` (H; 0: algebraic current, else the current is a
    /// state, [`Winding`]); voltage input only.
    pub inductance: f64,
    /// Coulomb and Stribeck friction on the motor's coordinate (the gearbox side), where it
    /// differs from the joint's (the flexible-joint arm's motor angle).
    pub motor_friction: JointFriction,
    /// Input limits (input units: N m, or V with voltage input; `-inf` / `inf` for none).
    pub input_min: f64,
    pub input_max: f64,
}

impl JointDrive {
    /// Direct drive, no rotor, friction, stops, motor model or input limit.
    pub const NONE: Self = Self {
        gear: 1.0,
        rotor_inertia: 0.0,
        friction: JointFriction::NONE,
        limit: JointLimit::NONE,
        motor: None,
        inductance: 0.0,
        motor_friction: JointFriction::NONE,
        input_min: f64::NEG_INFINITY,
        input_max: f64::INFINITY,
    };

    /// From a table resolved by a schema holding [`joint_params`]; `smoothing` is the
    /// model's `friction_smoothing` (rad/s), `voltage` whether `input_type = "voltage"`.
    pub fn from_params(p: &Params, smoothing: f64, voltage: bool) -> Result<Self, ParamError> {
        Ok(Self {
            gear: p.real("gear")?,
            rotor_inertia: p.real("rotor_inertia")?,
            friction: JointFriction {
                coulomb: p.real("coulomb")?,
                stribeck: p.real("stribeck")?,
                stribeck_velocity: p.real("stribeck_velocity")?,
                smoothing,
            },
            limit: JointLimit {
                lower: p.real("limit_lower")?,
                upper: p.real("limit_upper")?,
                stiffness: p.real("limit_stiffness")?,
                damping: p.real("limit_damping")?,
            },
            motor: voltage
                .then(|| -> Result<DcMotor, ParamError> {
                    Ok(DcMotor {
                        torque_constant: p.real("torque_constant")?,
                        back_emf: p.real("back_emf")?,
                        resistance: p.real("resistance")?,
                    })
                })
                .transpose()?,
            inductance: p.real("inductance")?,
            motor_friction: JointFriction::NONE,
            input_min: p.real("input_min")?,
            input_max: p.real("input_max")?,
        })
    }

    /// Checks every number; `prefix` names the joint's table (`"links[1]."`, or `""`).
    fn validate(&self, prefix: &str) -> Result<(), ParamError> {
        let name = |field: &str| format!("{prefix}{field}");
        require_positive(&name("gear"), self.gear)?;
        require_non_negative(&name("rotor_inertia"), self.rotor_inertia)?;
        require_finite(&name("gear^2 rotor_inertia"), self.reflected_inertia())?;
        let f = &self.friction;
        require_non_negative(&name("coulomb"), f.coulomb)?;
        require_non_negative(&name("stribeck"), f.stribeck)?;
        require_positive(&name("stribeck_velocity"), f.stribeck_velocity)?;
        require_positive("friction_smoothing", f.smoothing)?;
        let l = &self.limit;
        if l.lower.is_nan() || l.upper.is_nan() || l.lower >= l.upper {
            return Err(ParamError::new(
                format!("{prefix}limit_lower, {prefix}limit_upper"),
                format!("{}, {}", l.lower, l.upper),
                "lower < upper, no NaN (-inf / inf for no stop)",
            ));
        }
        require_non_negative(&name("limit_stiffness"), l.stiffness)?;
        require_non_negative(&name("limit_damping"), l.damping)?;
        if let Some(m) = &self.motor {
            require_positive(&name("torque_constant"), m.torque_constant)?;
            require_non_negative(&name("back_emf"), m.back_emf)?;
            require_positive(&name("resistance"), m.resistance)?;
        }
        require_non_negative(&name("inductance"), self.inductance)?;
        if self.inductance > 0.0 && self.motor.is_none() {
            return Err(ParamError::new(
                name("inductance"),
                self.inductance,
                "0 with input_type = 'torque' (it is a DC motor's: set input_type = 'voltage')",
            ));
        }
        let f = &self.motor_friction;
        require_non_negative(&name("motor_coulomb"), f.coulomb)?;
        require_non_negative(&name("motor_stribeck"), f.stribeck)?;
        require_positive(&name("motor_stribeck_velocity"), f.stribeck_velocity)?;
        Ok(())
    }

    /// `n^2 J_m` (kg m^2).
    pub fn reflected_inertia(&self) -> f64 {
        self.gear * self.gear * self.rotor_inertia
    }

    /// Joint torque per unit input: `n`, or `n K_t / R` (N m/V) with voltage input, or
    /// `n K_t` (N m/A) per unit of winding current with inductance.
    pub fn input_gain(&self) -> f64 {
        match &self.motor {
            Some(m) if self.inductance > 0.0 => self.gear * m.torque_constant,
            Some(m) => m.input_gain(self.gear),
            None => self.gear,
        }
    }
}

/// Where one joint's terms act, in the model's coordinates `q`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placement {
    /// The joint's coordinate: friction and stops act here.
    pub joint: usize,
    /// The coordinate the motor turns: rotor inertia, back-EMF and the input act here.
    pub motor: usize,
    /// The input driving the motor, or `None` for a passive joint (no gain, no back-EMF, no
    /// input limit; its rotor inertia, friction and stops still count).
    pub input: Option<usize>,
}

/// The extras of every joint of a model, stored as the terms that are set (see the module
/// docs). Immutable after construction; every method is allocation-free.
#[derive(Debug, Clone, PartialEq)]
pub struct JointExtras {
    inertia: Vec<(usize, f64)>,
    friction: Vec<(usize, JointFriction)>,
    limits: Vec<(usize, JointLimit)>,
    emf_damping: Vec<(usize, f64)>,
    /// Per input: `(coordinate, gain)`.
    inputs: Vec<(usize, f64)>,
    /// Whether every input gain is exactly 1.
    direct: bool,
    actuation: Option<Actuation>,
    motors: Vec<Option<DcMotor>>,
    /// The windings whose currents are states (all inputs' or none).
    windings: Windings,
}

impl JointExtras {
    /// The extras of `joints` (each with its table's `prefix` for error messages, its drive
    /// and its placement) for a model with `nu` inputs, every input placed exactly once, and
    /// `delay` control periods of input delay. `ParamError` names the first invalid field.
    pub fn new(
        nu: usize,
        joints: &[(String, JointDrive, Placement)],
        delay: usize,
    ) -> Result<Self, ParamError> {
        let mut extras = Self {
            inertia: Vec::new(),
            friction: Vec::new(),
            limits: Vec::new(),
            emf_damping: Vec::new(),
            inputs: vec![(usize::MAX, 1.0); nu],
            direct: true,
            actuation: None,
            motors: vec![None; nu],
            windings: Windings::default(),
        };
        let mut windings: Vec<Option<(String, Winding)>> = vec![None; nu];
        let mut bounds = Actuation::none(nu);
        let mut names = vec![(String::new(), String::new()); nu];
        for (prefix, drive, at) in joints {
            let mut drive = *drive;
            if at.input.is_none() {
                // A passive joint has no motor to drive or to limit.
                drive.motor = None;
                drive.inductance = 0.0;
                drive.input_min = f64::NEG_INFINITY;
                drive.input_max = f64::INFINITY;
            }
            drive.validate(prefix)?;
            let reflected = drive.reflected_inertia();
            if reflected != 0.0 {
                extras.inertia.push((at.motor, reflected));
            }
            if !drive.friction.is_none() {
                extras.friction.push((at.joint, drive.friction));
            }
            if !drive.motor_friction.is_none() {
                extras.friction.push((at.motor, drive.motor_friction));
            }
            if !drive.limit.is_none() {
                extras.limits.push((at.joint, drive.limit));
            }
            if let Some(k) = at.input {
                let gain = drive.input_gain();
                extras.inputs[k] = (at.motor, gain);
                extras.direct &= gain == 1.0;
                extras.motors[k] = drive.motor;
                match &drive.motor {
                    Some(m) if drive.inductance > 0.0 => {
                        let w = Winding {
                            motor: *m,
                            gear: drive.gear,
                            inductance: drive.inductance,
                            coordinate: at.motor,
                            joint: at.joint,
                        };
                        windings[k] = Some((format!("{prefix}inductance"), w));
                    }
                    // Without inductance the back-EMF acts as a damping; with it, through
                    // the winding's equation.
                    Some(m) => extras
                        .emf_damping
                        .push((at.motor, m.back_emf_damping(drive.gear))),
                    None => {}
                }
                bounds.lower[k] = drive.input_min;
                bounds.upper[k] = drive.input_max;
                names[k] = (format!("{prefix}input_min"), format!("{prefix}input_max"));
            }
        }
        debug_assert!(extras.inputs.iter().all(|&(c, _)| c != usize::MAX));
        extras.windings = every_or_none(windings, &names)?;
        bounds.validate(&names)?;
        // The delay line holds `delay` commands per rollout: keep it a delay, not a memory
        // request.
        if delay > MAX_INPUT_DELAY {
            return Err(ParamError::new(
                "input_delay",
                delay,
                format!("at most {MAX_INPUT_DELAY} control periods"),
            ));
        }
        bounds.delay = delay;
        extras.actuation = (!bounds.is_none()).then_some(bounds);
        Ok(extras)
    }

    /// Whether no term changes `M`, `h`, `B`, the energy or the dissipated power (the input
    /// saturation and delay, engine-side, aside): the model then keeps its own paths.
    pub fn is_none(&self) -> bool {
        self.direct
            && self.inertia.is_empty()
            && self.friction.is_empty()
            && self.limits.is_empty()
            && self.emf_damping.is_empty()
            && self.windings.is_empty()
    }

    /// The windings whose currents are states (empty without inductance).
    pub fn windings(&self) -> &Windings {
        &self.windings
    }

    /// The input saturation and delay, if any (for [`Mechanism::actuation`](super::Mechanism::actuation)).
    pub fn actuation(&self) -> Option<&Actuation> {
        self.actuation.as_ref()
    }

    /// Joint torque per unit of input `k` (`n`, or `n K_t / R` in N m/V).
    pub fn input_gain(&self, k: usize) -> f64 {
        self.inputs[k].1
    }

    /// Input `k`'s DC motor, with voltage input.
    pub fn motor(&self, k: usize) -> Option<&DcMotor> {
        self.motors[k].as_ref()
    }

    /// The reflected rotor inertia on coordinate `c` (kg m^2; 0 if none).
    pub fn reflected_inertia_at(&self, c: usize) -> f64 {
        self.inertia
            .iter()
            .filter(|&&(at, _)| at == c)
            .map(|&(_, j)| j)
            .sum()
    }

    /// Adds the reflected rotor inertias to the diagonal of `M` `(nq, nq)`.
    #[inline]
    pub fn add_mass<T: Real>(&self, mass: &mut DMatrix<T>) {
        for &(c, j) in &self.inertia {
            mass[(c, c)] += T::c(j);
        }
    }

    /// Adds the friction, stop and back-EMF torques to `h` `(nq,)`.
    #[inline]
    pub fn add_bias<T: Real>(&self, q: &[T], qd: &[T], h: &mut [T]) {
        for (c, f) in &self.friction {
            h[*c] += f.torque(qd[*c]);
        }
        for (c, l) in &self.limits {
            h[*c] += l.torque(q[*c], qd[*c]);
        }
        for &(c, b) in &self.emf_damping {
            h[c] += T::c(b) * qd[c];
        }
    }

    /// Adds `B u` to `rhs` `(nq,)`: `g_k u_k` on input `k`'s coordinate.
    #[inline]
    pub fn add_inputs<T: Real>(&self, u: &[T], rhs: &mut [T]) {
        for (&(c, g), &uk) in self.inputs.iter().zip(u) {
            rhs[c] += T::c(g) * uk;
        }
    }

    /// Writes `B` `(nq, nu)`: column `k` is `g_k` on input `k`'s coordinate.
    pub fn input_matrix<T: Real>(&self, out: &mut DMatrix<T>) {
        out.fill(T::zero());
        for (k, &(c, g)) in self.inputs.iter().enumerate() {
            out[(c, k)] = T::c(g);
        }
    }

    /// Adds the rotors' kinetic energy and the stop springs' energy.
    #[inline]
    pub fn add_energy<T: Real>(&self, q: &[T], qd: &[T], e: &mut Energy<T>) {
        for &(c, j) in &self.inertia {
            e.kinetic += T::c(0.5 * j) * qd[c] * qd[c];
        }
        for (c, l) in &self.limits {
            e.potential += l.energy(q[*c]);
        }
    }

    /// The power the friction, stops and back-EMF dissipate (W, `>= 0`).
    #[inline]
    pub fn dissipated_power<T: Real>(&self, q: &[T], qd: &[T]) -> T {
        let mut p = T::zero();
        for (c, f) in &self.friction {
            p += qd[*c] * f.torque(qd[*c]);
        }
        for (c, l) in &self.limits {
            p += l.dissipated_power(q[*c], qd[*c]);
        }
        for &(c, b) in &self.emf_damping {
            p += T::c(b) * qd[c] * qd[c];
        }
        p
    }
}

/// The windings of every input, or none: a mix of current states and algebraic currents is
/// refused, naming an input's `inductance` that is 0 (`names[k]` is input `k`'s limit pair,
/// for its table's prefix).
fn every_or_none(
    windings: Vec<Option<(String, Winding)>>,
    names: &[(String, String)],
) -> Result<Windings, ParamError> {
    let Some((first, l)) = windings
        .iter()
        .flatten()
        .map(|(n, w)| (n, w.inductance))
        .next()
    else {
        return Ok(Windings::default());
    };
    if let Some(k) = windings.iter().position(Option::is_none) {
        let prefix = names[k].0.trim_end_matches("input_min");
        return Err(ParamError::new(
            format!("{prefix}inductance"),
            0.0,
            format!(
                "> 0 like {first} = {l} (every input's motor current is a state, or none; \
                 input_type = 'voltage')"
            ),
        ));
    }
    Ok(Windings::new(
        windings.into_iter().flatten().map(|(_, w)| w).collect(),
    ))
}

// ---------------------------------------------------------------------------------------------
// Parameters described once (see `crate::schema`).

const fn real(
    name: &'static str,
    unit: &'static str,
    doc: &'static str,
    bound: Bound,
    default: f64,
) -> Param {
    Param::real(
        name,
        unit,
        doc,
        bound,
        DefaultRule::Value(Fixed::Real(default)),
    )
}

/// The per-joint parameters (one number each), in a joint's table or, for a model with one
/// joint, at the model level.
pub const fn joint_params() -> [Param; 15] {
    [
        real(
            "gear",
            "",
            "gear ratio n of the joint's motor: joint torque n u (an actuated joint)",
            Bound::Positive,
            1.0,
        ),
        real(
            "rotor_inertia",
            "kg m^2",
            "rotor inertia J_m of the joint's motor (motor side); n^2 J_m is added to the \
             motor coordinate's diagonal of M (MuJoCo's armature)",
            Bound::NonNegative,
            0.0,
        ),
        real(
            "coulomb",
            "N m",
            "Coulomb friction level F_c of the joint (smoothed: (F_c + F_s exp(-(v/v_s)^2)) \
             tanh(v/friction_smoothing))",
            Bound::NonNegative,
            0.0,
        ),
        real(
            "stribeck",
            "N m",
            "static friction F_s of the joint above its Coulomb level (breakaway F_c + F_s)",
            Bound::NonNegative,
            0.0,
        ),
        real(
            "stribeck_velocity",
            "rad/s",
            "Stribeck velocity v_s of the joint (static friction fades over it)",
            Bound::Positive,
            0.1,
        ),
        real(
            "limit_lower",
            "rad",
            "lower stop of the joint angle (-inf: none); a one-sided spring-damper beyond it",
            Bound::None,
            f64::NEG_INFINITY,
        ),
        real(
            "limit_upper",
            "rad",
            "upper stop of the joint angle (inf: none)",
            Bound::None,
            f64::INFINITY,
        ),
        real(
            "limit_stiffness",
            "N m/rad",
            "stiffness k of the joint's stops (penetration at most v sqrt(J / k))",
            Bound::NonNegative,
            1e4,
        ),
        real(
            "limit_damping",
            "N m s/rad",
            "damping c of the joint's stops (push only: the stop never pulls)",
            Bound::NonNegative,
            0.0,
        ),
        real(
            "torque_constant",
            "N m/A",
            "torque constant K_t of the joint's DC motor (input_type = 'voltage')",
            Bound::Positive,
            0.1,
        ),
        real(
            "back_emf",
            "V s/rad",
            "back-EMF constant K_e of the joint's DC motor (K_t in SI units)",
            Bound::NonNegative,
            0.1,
        ),
        real(
            "resistance",
            "ohm",
            "winding resistance R of the joint's DC motor",
            Bound::Positive,
            1.0,
        ),
        real(
            "inductance",
            "H",
            "winding inductance L of the joint's DC motor (input_type = 'voltage'); L > 0 makes \
             the motor current a state after the velocities, x = [q, qdot, i], with \
             L di/dt = V - R i - K_e n qdot (every input's, or none); 0: algebraic current",
            Bound::NonNegative,
            0.0,
        ),
        real(
            "input_min",
            "N m or V",
            "lower limit of the joint's input (its units: N m, V with voltage input; -inf: \
             none); the engine clamps and records the applied input",
            Bound::None,
            f64::NEG_INFINITY,
        ),
        real(
            "input_max",
            "N m or V",
            "upper limit of the joint's input (inf: none)",
            Bound::None,
            f64::INFINITY,
        ),
    ]
}

/// The model-level parameters of the drives: the friction regularisation, the input type and
/// the input delay.
pub const fn model_params() -> [Param; 3] {
    [
        real(
            "friction_smoothing",
            "rad/s",
            "velocity scale of the tanh that regularises the Coulomb and Stribeck sign (a joint \
             below breakaway creeps at about this speed)",
            Bound::Positive,
            1e-3,
        ),
        Param {
            name: "input_type",
            unit: "",
            doc: "what the inputs are: 'torque' (motor torque, N m) or 'voltage' (a DC motor's \
                  winding voltage, V, through torque_constant, back_emf, resistance and gear)",
            ty: Type::Choice(&["torque", "voltage"]),
            bound: Bound::None,
            default: DefaultRule::Value(Fixed::Choice("torque")),
        },
        Param {
            name: "input_delay",
            unit: "control periods",
            doc: "pure input delay: the input applied in control period k is the one commanded \
                  in period k - input_delay (zero before), in whole control periods",
            ty: Type::Integer,
            bound: Bound::NonNegative,
            default: DefaultRule::Value(Fixed::Integer(0)),
        },
    ]
}

/// `a` followed by `b` (schema tables are `const` arrays); `C` must be `A + B`.
pub const fn concat<const A: usize, const B: usize, const C: usize>(
    a: [Param; A],
    b: [Param; B],
) -> [Param; C] {
    assert!(A + B == C && A > 0);
    let mut out = [a[0]; C];
    let mut i = 0;
    while i < A {
        out[i] = a[i];
        i += 1;
    }
    let mut j = 0;
    while j < B {
        out[A + j] = b[j];
        j += 1;
    }
    out
}

/// The model-level drive settings of a map holding [`model_params`]:
/// `(friction_smoothing, voltage input?, input_delay)`.
pub fn model_settings(p: &Params) -> Result<(f64, bool, usize), ParamError> {
    let d = p.integer("input_delay")?;
    let delay =
        usize::try_from(d).map_err(|_| ParamError::new("input_delay", d, "an integer >= 0"))?;
    Ok((
        p.real("friction_smoothing")?,
        p.choice("input_type")? == "voltage",
        delay,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::chain_link::Link;
    use crate::model::flexible_joint::{ElasticJoint, FlexibleJointArm};
    use crate::model::planar_chain::PlanarChain;

    /// A winding at unit gain (`n K_t = 1` N m/A): only the current state differs from the
    /// plain drive.
    const UNIT_WINDING: JointDrive = JointDrive {
        motor: Some(DcMotor {
            torque_constant: 1.0,
            back_emf: 1.0,
            resistance: 1.0,
        }),
        inductance: 0.01,
        ..JointDrive::NONE
    };

    #[test]
    fn a_winding_is_a_term_even_at_unit_gain() {
        let at = Placement {
            joint: 0,
            motor: 0,
            input: Some(0),
        };
        let e = JointExtras::new(1, &[(String::new(), UNIT_WINDING, at)], 0).unwrap();
        assert_eq!(e.input_gain(0), 1.0);
        assert_eq!(e.windings().len(), 1);
        assert!(!e.is_none());
    }

    #[test]
    fn a_winding_state_keeps_the_chains_off_their_lanes() {
        // The lane kernels integrate `[q, qdot]` only: a model with a current state runs the
        // scalar path.
        let links = || vec![Link::rigid(1.0, 1.0, 0.5, 0.1); 2];
        let chain = || PlanarChain::new(links(), [0.0, -9.81]).unwrap();
        let none = [JointDrive::NONE; 2];
        assert!(chain()
            .with_drives(&none, 0)
            .unwrap()
            .lane_kernel()
            .is_some());
        let wound = chain().with_drives(&[UNIT_WINDING; 2], 0).unwrap();
        assert!(wound.lane_kernel().is_none());
        let arm = |drives: &[JointDrive]| {
            FlexibleJointArm::new(chain(), vec![ElasticJoint::new(0.1, 50.0); 2])
                .unwrap()
                .with_drives(drives, 0)
                .unwrap()
        };
        assert!(arm(&none).lane_kernel().is_some());
        assert!(arm(&[UNIT_WINDING; 2]).lane_kernel().is_none());
    }
}
