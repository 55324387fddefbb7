//! Spong's (1987) flexible-joint arm: a rigid planar chain driven through torsional springs.
//!
//! Each joint `i` has a motor of inertia `J_i` (reflected through the gear to the joint side)
//! coupled to the link by a spring `k_i` and a damper `c_i`. In Spong's reduced model the rotor
//! kinetic energy is `1/2 J_i qdot2_i^2` (the rotor's share of the link angular velocity is
//! neglected), which decouples the inertia matrix:
//!
//! ```text
//! M(q1) q1dd + h(q1, q1dot) + K (q1 - q2) + C (q1dot - q2dot)          = 0
//! J q2dd                    - K (q1 - q2) - C (q1dot - q2dot) + B_m q2dot = u
//! ```
//!
//! with `M`, `h` those of the rigid [`PlanarChain`] (gravity, Coriolis, link-side friction) and
//! `B_m` motor viscous friction. Coordinates (as `docs/design.md` asks joint angles to come first):
//! `q = [q1 (link angles, n), q2 (motor angles, n)]`, both in the joint convention (link 1 from
//! the -y axis, later links relative to the previous link); `n_joints() = n` counts the link
//! angles. Every motor is an input: `B = [0; I]`. The single link is the classic strict-feedback
//! benchmark `I q1dd + m g l sin q1 + k (q1 - q2) = 0`, `J q2dd - k (q1 - q2) = u`.

// Index loops over small matrices mirror the formulas above.
#![allow(clippy::needless_range_loop)]

use super::chain_link::Link;
use super::chain_link::LINK;
use super::friction::JointFriction;
use super::joint_extras::{JointDrive, JointExtras, Placement};
use super::motor::{winding_states, Windings};
use super::planar_chain::{
    drives_from_params, links_from_params, ChainKernel, PlanarChain, PlanarChainData, CHAIN_DRIVE,
    CHAIN_GRAVITY,
};
use crate::error::{require_non_negative, require_positive, ModelError, ParamError};
use crate::model::{Energy, Mechanism, OutputKind};
use crate::scalar::Real;
use crate::schema::{Bound, DefaultRule, Fixed, Param, Params, Schema, Type};
use nalgebra::DMatrix;

/// The elastic transmission of one joint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ElasticJoint {
    /// Motor (rotor) inertia reflected to the joint side (kg m^2), `> 0`.
    pub motor_inertia: f64,
    /// Torsional stiffness (N m/rad), `> 0`.
    pub stiffness: f64,
    /// Torsional damping (N m s/rad), `>= 0`.
    pub damping: f64,
    /// Motor viscous friction (N m s/rad), `>= 0`.
    pub motor_friction: f64,
}

impl ElasticJoint {
    /// An undamped, frictionless transmission.
    pub fn new(motor_inertia: f64, stiffness: f64) -> Self {
        Self {
            motor_inertia,
            stiffness,
            damping: 0.0,
            motor_friction: 0.0,
        }
    }
}

/// A rigid planar chain with elastic joints, `q = [link angles (n), motor angles (n)]`,
/// `n` inputs (motor torques, N m).
#[derive(Debug, Clone)]
pub struct FlexibleJointArm {
    chain: PlanarChain,
    joints: Vec<ElasticJoint>,
    /// The drives: gear, rotor inertia and DC motor on the motor angles, friction and stops
    /// on the link angles ([`JointExtras`]; none by default).
    extras: JointExtras,
    /// Per motor: `motor_inertia + n^2 J_m` (kg m^2).
    motor_diag: Vec<f64>,
}

/// Workspace of a [`FlexibleJointArm`].
#[derive(Debug, Clone)]
pub struct FlexibleJointData<T> {
    chain: PlanarChainData<T>,
    mass: DMatrix<T>,
    bias: Vec<T>,
    /// `(2 n,)`: the drives' share of `h`.
    extra: Vec<T>,
}

impl FlexibleJointArm {
    /// Builds the arm from a chain of **rigid** links (their `actuated` flags are ignored: every
    /// joint is driven by its motor) and one [`ElasticJoint`] per joint.
    pub fn new(chain: PlanarChain, joints: Vec<ElasticJoint>) -> Result<Self, ParamError> {
        let n = chain.n_links();
        if joints.len() != n {
            return Err(ParamError::new(
                "joints",
                format!("{} joints", joints.len()),
                format!("one per link ({n})"),
            ));
        }
        if let Some(i) = chain.links().iter().position(|l| l.n_modes() > 0) {
            return Err(ParamError::new(
                format!("links[{i}]"),
                "a flexible link",
                "a rigid link",
            ));
        }
        for (i, j) in joints.iter().enumerate() {
            require_positive(&format!("joints[{i}].motor_inertia"), j.motor_inertia)?;
            require_positive(&format!("joints[{i}].stiffness"), j.stiffness)?;
            require_non_negative(&format!("joints[{i}].damping"), j.damping)?;
            require_non_negative(&format!("joints[{i}].motor_friction"), j.motor_friction)?;
        }
        let extras = JointExtras::new(n, &Self::placed(n, &vec![JointDrive::NONE; n]), 0)?;
        let motor_diag = joints.iter().map(|j| j.motor_inertia).collect();
        Ok(Self {
            chain,
            joints,
            extras,
            motor_diag,
        })
    }

    /// The arm with a drive per joint (`drives[i]` from `links[i]`): the gear, rotor inertia,
    /// DC motor (voltage input) and input limits of motor `i` act on the motor angle `q2_i`
    /// (the reflected inertia adds to `motor_inertia`, the input gain scales `B`), the
    /// Coulomb and Stribeck friction and the stops on the link angle `q1_i`, beside the link
    /// side's viscous `joint_friction`; a drive's `motor_friction` (from `joints[i]`'s
    /// `motor_coulomb`, ...) on the motor angle, as on the Quanser-type bench; a drive's
    /// `inductance` makes motor `i`'s current a state; `delay` control periods of input delay
    /// ([`joint_extras`](super::joint_extras)). Drives that add nothing change nothing.
    pub fn with_drives(mut self, drives: &[JointDrive], delay: usize) -> Result<Self, ParamError> {
        let n = self.joints.len();
        if drives.len() != n {
            return Err(ParamError::new(
                "drives",
                format!("{} drives", drives.len()),
                format!("one per joint ({n})"),
            ));
        }
        for (i, d) in drives.iter().enumerate() {
            // Named by the table they come from (the layer would name the link's).
            let f = &d.motor_friction;
            require_non_negative(&format!("joints[{i}].motor_coulomb"), f.coulomb)?;
            require_non_negative(&format!("joints[{i}].motor_stribeck"), f.stribeck)?;
            let v_s = f.stribeck_velocity;
            require_positive(&format!("joints[{i}].motor_stribeck_velocity"), v_s)?;
        }
        self.extras = JointExtras::new(n, &Self::placed(n, drives), delay)?;
        self.motor_diag = (0..n)
            .map(|i| self.joints[i].motor_inertia + self.extras.reflected_inertia_at(n + i))
            .collect();
        Ok(self)
    }

    fn placed(n: usize, drives: &[JointDrive]) -> Vec<(String, JointDrive, Placement)> {
        (0..n)
            .map(|i| {
                let at = Placement {
                    joint: i,
                    motor: n + i,
                    input: Some(i),
                };
                (format!("links[{i}]."), drives[i], at)
            })
            .collect()
    }

    /// The motor windings whose currents are states (none without inductance).
    pub fn windings(&self) -> &Windings {
        self.extras.windings()
    }

    /// The drive terms.
    pub fn extras(&self) -> &JointExtras {
        &self.extras
    }

    /// The single-link benchmark: a rigid link (`mass` kg, `length` m, centre of mass at `com`
    /// m from the pivot, `inertia` kg m^2 about the centre of mass, so `I = inertia + mass com^2`
    /// about the pivot) under the `gravity` vector (m/s^2, e.g. `[0.0, -9.81]`), driven
    /// through `joint`.
    pub fn single_link(
        mass: f64,
        length: f64,
        com: f64,
        inertia: f64,
        gravity: [f64; 2],
        joint: ElasticJoint,
    ) -> Result<Self, ParamError> {
        let chain = PlanarChain::new(vec![Link::rigid(mass, length, com, inertia)], gravity)?;
        Self::new(chain, vec![joint])
    }

    /// The rigid chain.
    pub fn chain(&self) -> &PlanarChain {
        &self.chain
    }

    /// The joints.
    pub fn joints(&self) -> &[ElasticJoint] {
        &self.joints
    }

    /// The chain assembly the forward dynamics runs around the joints' springs, dampers and
    /// motors, for the batch engine's SIMD lanes (`rollout::lanes_flexible_joint`): `None` when
    /// the forward dynamics adds other terms, and the lanes then do not apply.
    pub(crate) fn lane_kernel(&self) -> Option<&ChainKernel> {
        // The lanes run the plain arm: no drive term, no input saturation or delay.
        let plain = self.extras.is_none() && self.extras.actuation().is_none();
        plain.then(|| self.chain.lane_kernel()).flatten()
    }

    /// Spring and damper torque on link `i`: `k (q1 - q2) + c (q1dot - q2dot)`.
    fn coupling<T: Real>(&self, i: usize, q: &[T], qd: &[T]) -> T {
        let n = self.joints.len();
        let j = &self.joints[i];
        T::c(j.stiffness) * (q[i] - q[n + i]) + T::c(j.damping) * (qd[i] - qd[n + i])
    }
}

impl Mechanism for FlexibleJointArm {
    type Data<T: Real> = FlexibleJointData<T>;

    fn as_flexible_joint_arm(&self) -> Option<&FlexibleJointArm> {
        Some(self)
    }

    fn extra_states_parameter(&self) -> (&'static str, String) {
        ("inductance", self.windings().inductances())
    }
    winding_states!();
    fn nq(&self) -> usize {
        2 * self.joints.len()
    }
    fn nu(&self) -> usize {
        self.joints.len()
    }
    fn n_joints(&self) -> usize {
        self.joints.len()
    }

    fn make_data<T: Real>(&self) -> FlexibleJointData<T> {
        let n = self.joints.len();
        FlexibleJointData {
            chain: self.chain.make_data(),
            mass: DMatrix::zeros(n, n),
            bias: vec![T::zero(); n],
            extra: vec![T::zero(); 2 * n],
        }
    }

    fn mass_matrix<T: Real>(&self, data: &mut FlexibleJointData<T>, q: &[T], out: &mut DMatrix<T>) {
        let n = self.joints.len();
        self.chain
            .mass_matrix(&mut data.chain, &q[..n], &mut data.mass);
        out.fill(T::zero());
        out.view_mut((0, 0), (n, n)).copy_from(&data.mass);
        for i in 0..n {
            out[(n + i, n + i)] = T::c(self.joints[i].motor_inertia);
        }
        self.extras.add_mass(out);
    }

    fn actuation(&self) -> Option<&crate::model::actuation::Actuation> {
        self.extras.actuation()
    }

    fn bias<T: Real>(&self, data: &mut FlexibleJointData<T>, q: &[T], qd: &[T], out: &mut [T]) {
        let n = self.joints.len();
        self.chain
            .bias(&mut data.chain, &q[..n], &qd[..n], &mut out[..n]);
        for i in 0..n {
            let tau = self.coupling(i, q, qd);
            out[i] += tau;
            out[n + i] = -tau + T::c(self.joints[i].motor_friction) * qd[n + i];
        }
        self.extras.add_bias(q, qd, out);
    }

    fn input_matrix<T: Real>(
        &self,
        _data: &mut FlexibleJointData<T>,
        _q: &[T],
        out: &mut DMatrix<T>,
    ) {
        self.extras.input_matrix(out);
    }

    fn forward_dynamics<T: Real>(
        &self,
        data: &mut FlexibleJointData<T>,
        q: &[T],
        qd: &[T],
        u: &[T],
        qdd: &mut [T],
    ) -> Result<(), ModelError> {
        let n = self.joints.len();
        self.chain.mass_and_bias(
            &mut data.chain,
            &q[..n],
            &qd[..n],
            &mut data.mass,
            &mut data.bias,
        );
        if self.extras.is_none() {
            for i in 0..n {
                let tau = self.coupling(i, q, qd);
                qdd[i] = -data.bias[i] - tau;
                let j = &self.joints[i];
                qdd[n + i] =
                    (u[i] + tau - T::c(j.motor_friction) * qd[n + i]) / T::c(j.motor_inertia);
            }
            return PlanarChain::solve_mass(&mut data.mass, &mut qdd[..n]);
        }
        // The drives' torques join each side's right-hand side; the motor block stays
        // diagonal (the rotor's reflected inertia adds to `motor_inertia`).
        data.extra.fill(T::zero());
        self.extras.add_bias(q, qd, &mut data.extra);
        for i in 0..n {
            let tau = self.coupling(i, q, qd);
            qdd[i] = -data.bias[i] - tau - data.extra[i];
            qdd[n + i] = tau - T::c(self.joints[i].motor_friction) * qd[n + i] - data.extra[n + i];
        }
        self.extras.add_inputs(u, qdd);
        for i in 0..n {
            qdd[n + i] /= T::c(self.motor_diag[i]);
        }
        PlanarChain::solve_mass(&mut data.mass, &mut qdd[..n])
    }

    fn energy<T: Real>(&self, data: &mut FlexibleJointData<T>, q: &[T], qd: &[T]) -> Energy<T> {
        let n = self.joints.len();
        let mut e = self.chain.energy(&mut data.chain, &q[..n], &qd[..n]);
        let half = T::c(0.5);
        for (i, j) in self.joints.iter().enumerate() {
            let stretch = q[i] - q[n + i];
            e.kinetic += half * T::c(j.motor_inertia) * qd[n + i] * qd[n + i];
            e.potential += half * T::c(j.stiffness) * stretch * stretch;
        }
        self.extras.add_energy(q, qd, &mut e);
        e
    }

    fn dissipated_power<T: Real>(&self, data: &mut FlexibleJointData<T>, q: &[T], qd: &[T]) -> T {
        let n = self.joints.len();
        let mut p = self
            .chain
            .dissipated_power(&mut data.chain, &q[..n], &qd[..n]);
        for (i, j) in self.joints.iter().enumerate() {
            let rate = qd[i] - qd[n + i];
            p += T::c(j.damping) * rate * rate + T::c(j.motor_friction) * qd[n + i] * qd[n + i];
        }
        if !self.extras.is_none() {
            p += self.extras.dissipated_power(q, qd);
        }
        p
    }

    fn output_len(&self, kind: OutputKind) -> Option<usize> {
        self.chain.output_len(kind)
    }

    /// Outputs of the link side (`Joint` and `Point` are the link angles `q1`).
    fn output<T: Real>(
        &self,
        data: &mut FlexibleJointData<T>,
        kind: OutputKind,
        q: &[T],
        out: &mut [T],
    ) {
        let n = self.joints.len();
        self.chain.output(&mut data.chain, kind, &q[..n], out);
    }
}

// ---------------------------------------------------------------------------------------------
// Parameters described once (see `crate::schema`).

/// One elastic transmission (a nested table of [`FLEXIBLE_JOINT_ARM`]).
pub static ELASTIC_JOINT: Schema = Schema {
    kind: "elastic_joint",
    title: "ElasticJoint",
    doc: "the elastic transmission of one joint: motor, spring and damper",
    params: &[
        Param::real(
            "motor_inertia",
            "kg m^2",
            "motor (rotor) inertia reflected to the joint side",
            Bound::Positive,
            DefaultRule::Required,
        ),
        Param::real(
            "stiffness",
            "N m/rad",
            "torsional stiffness",
            Bound::Positive,
            DefaultRule::Required,
        ),
        Param::real(
            "damping",
            "N m s/rad",
            "torsional damping",
            Bound::NonNegative,
            DefaultRule::Value(Fixed::Real(0.0)),
        ),
        Param::real(
            "motor_friction",
            "N m s/rad",
            "motor viscous friction",
            Bound::NonNegative,
            DefaultRule::Value(Fixed::Real(0.0)),
        ),
        Param::real(
            "motor_coulomb",
            "N m",
            "Coulomb friction level F_c on the motor angle (the gearbox side), smoothed as the \
             joint friction: (F_c + F_s exp(-(v/v_s)^2)) tanh(v/friction_smoothing)",
            Bound::NonNegative,
            DefaultRule::Value(Fixed::Real(0.0)),
        ),
        Param::real(
            "motor_stribeck",
            "N m",
            "static friction F_s on the motor angle above its Coulomb level (breakaway F_c + F_s)",
            Bound::NonNegative,
            DefaultRule::Value(Fixed::Real(0.0)),
        ),
        Param::real(
            "motor_stribeck_velocity",
            "rad/s",
            "Stribeck velocity v_s of the motor-side friction",
            Bound::Positive,
            DefaultRule::Value(Fixed::Real(0.1)),
        ),
    ],
    presets: &[],
    input_names: &[],
};

/// Spong's flexible-joint arm.
pub static FLEXIBLE_JOINT_ARM: Schema = Schema {
    kind: "flexible_joint_arm",
    title: "FlexibleJointArm",
    doc: "Spong's (1987) flexible-joint arm: rigid links driven through elastic joints",
    params: &[
        Param {
            name: "links",
            unit: "",
            doc: "the rigid links from the base out (their actuated flags are ignored)",
            ty: Type::Tables(&LINK),
            bound: Bound::None,
            default: DefaultRule::Required,
        },
        Param {
            name: "joints",
            unit: "",
            doc: "one elastic joint per link; every motor is an input",
            ty: Type::Tables(&ELASTIC_JOINT),
            bound: Bound::None,
            default: DefaultRule::Required,
        },
        CHAIN_GRAVITY,
        CHAIN_DRIVE[0],
        CHAIN_DRIVE[1],
        CHAIN_DRIVE[2],
    ],
    presets: &[],
    input_names: &["motor {joint} torque"],
};

impl FlexibleJointArm {
    /// Builds the arm from a map resolved by [`FLEXIBLE_JOINT_ARM`].
    pub fn from_params(p: &Params) -> Result<Self, ParamError> {
        let chain = PlanarChain::new(links_from_params(p)?, p.vector2("gravity")?)?;
        let joints = p
            .tables("joints")?
            .iter()
            .map(|j| {
                Ok(ElasticJoint {
                    motor_inertia: j.real("motor_inertia")?,
                    stiffness: j.real("stiffness")?,
                    damping: j.real("damping")?,
                    motor_friction: j.real("motor_friction")?,
                })
            })
            .collect::<Result<Vec<_>, ParamError>>()?;
        let (mut drives, delay) = drives_from_params(p)?;
        for (d, j) in drives.iter_mut().zip(p.tables("joints")?) {
            d.motor_friction = JointFriction {
                coulomb: j.real("motor_coulomb")?,
                stribeck: j.real("motor_stribeck")?,
                stribeck_velocity: j.real("motor_stribeck_velocity")?,
                smoothing: d.friction.smoothing,
            };
        }
        Self::new(chain, joints)?.with_drives(&drives, delay)
    }
}
