//! Models: the [`Mechanism`] trait and its implementations.
//!
//! Parameters and workspace are kept apart, as Pinocchio does with `Model`/`Data` and MuJoCo
//! with `mjModel`/`mjData`: a model (`&self`) is immutable after construction and shared by
//! every rollout and thread; all scratch memory lives in a [`Mechanism::Data`] made once per
//! worker by [`Mechanism::make_data`]. Every hot function is `f(&model, &mut data, ...)` and
//! allocates nothing.
//!
//! Conventions (see `docs/design.md`): SI units; the arm moves in the x-y plane; the first joint
//! angle is measured from the downward vertical (-y), counterclockwise positive, so hanging
//! down is 0 and upright is pi; later joint angles are relative to the previous link's tip
//! tangent. Coordinates `q = [joint angles, modal coordinates link by link]`, state
//! `x = [q, qdot, z]`: `z` are a model's first-order states after the velocities
//! ([`Mechanism::n_extra`], none by default; the two-link arm's motor currents with winding
//! inductance). Equations of motion `M(q) qdd + h(q, qdot) = B(q) u`.

pub mod actuation;
pub mod chain_link;
pub mod flexible_joint;
pub mod flexible_link;
pub mod flexible_link_exact_kinematics;
pub mod flexible_link_fast;
pub mod flexible_link_second_order;
pub mod friction;
pub mod joint_extras;
pub mod limits;
pub mod motor;
pub mod planar_chain;
pub mod spd;
pub mod two_link;

use crate::error::{ModelError, ParamError};
use crate::scalar::Real;
use crate::schema::{Params, Schema};
use nalgebra::DMatrix;

/// The schema of every model kind, in the order the bindings list them.
pub static SCHEMAS: &[&Schema] = &[
    &two_link::TWO_LINK,
    &two_link::ACROBOT,
    &two_link::PENDUBOT,
    &flexible_link::FLEXIBLE_LINK,
    &planar_chain::PLANAR_CHAIN,
    &flexible_joint::FLEXIBLE_JOINT_ARM,
];

/// The schema of model `kind`, or an error listing the kinds.
pub fn schema(kind: &str) -> Result<&'static Schema, ParamError> {
    SCHEMAS
        .iter()
        .copied()
        .find(|s| s.kind == kind)
        .ok_or_else(|| {
            let kinds: Vec<&str> = SCHEMAS.iter().map(|s| s.kind).collect();
            ParamError::new(
                "kind",
                format!("{kind:?}"),
                format!("one of {}", kinds.join(", ")),
            )
        })
}

/// The parameters of preset `name` of model `kind` (complete, resolved).
pub fn preset(kind: &str, name: &str) -> Result<Params, ParamError> {
    let s = schema(kind)?;
    let p = s.preset(name).ok_or_else(|| {
        let names: Vec<&str> = s.presets.iter().map(|p| p.name).collect();
        ParamError::new(
            "preset",
            format!("{name:?}"),
            if names.is_empty() {
                format!("no preset: {kind} has none")
            } else {
                format!("a preset of {kind}: {}", names.join(", "))
            },
        )
    })?;
    s.resolve(&(p.params)(), "")
}

/// A named output of a model. All are functions of the coordinates `q` only.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum OutputKind {
    /// Joint angles, one per joint (rad).
    Joint,
    /// `(x, y)` of the last link's tip in the base frame (m).
    TipPosition,
    /// Per link: `theta_i + alpha * w_i(L_i) / L_i`, the angle of a point on the chord from the
    /// joint to the (scaled) tip deflection (rad). `alpha = 1` is the tip angle, `-1` the
    /// reflected tip. For a rigid link `w_i = 0` and this is the joint angle.
    Point(f64),
}

impl OutputKind {
    /// `tip_angle`: `theta_i + w_i(L_i)/L_i`.
    pub const TIP_ANGLE: OutputKind = OutputKind::Point(1.0);
    /// `reflected_tip`: `theta_i - w_i(L_i)/L_i`.
    pub const REFLECTED_TIP: OutputKind = OutputKind::Point(-1.0);
}

/// Kinetic and potential energy (J).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Energy<T> {
    pub kinetic: T,
    pub potential: T,
}

impl<T: Real> Energy<T> {
    pub fn total(&self) -> T {
        self.kinetic + self.potential
    }
}

/// A planar mechanism `M(q) qdd + h(q, qdot) = B(q) u`.
///
/// Methods are generic over the scalar `T` so that the same code yields exact Jacobians with
/// dual numbers. Slices have the lengths given by [`nq`](Mechanism::nq) and
/// [`nu`](Mechanism::nu); matrices passed as `out` must already have the right shape.
pub trait Mechanism: Send + Sync {
    /// Per-worker scratch memory, made once and reused for every evaluation.
    type Data<T: Real>: Send;

    /// Number of generalized coordinates (joint angles plus modal coordinates).
    fn nq(&self) -> usize;
    /// Number of inputs (actuated joints).
    fn nu(&self) -> usize;
    /// Number of joints (the first `n_joints` coordinates are joint angles).
    fn n_joints(&self) -> usize;
    /// First-order states after `[q, qdot]` (the motor currents of an arm with winding
    /// inductance); 0 by default. A model with any overrides
    /// [`state_derivative`](Mechanism::state_derivative), [`state_energy`](Mechanism::state_energy)
    /// and [`state_dissipated_power`](Mechanism::state_dissipated_power).
    fn n_extra(&self) -> usize {
        0
    }
    /// State size `2 nq + n_extra`.
    fn nx(&self) -> usize {
        2 * self.nq() + self.n_extra()
    }
    /// The model parameter that gives it extra states and its value, printed
    /// (`("inductance", "[0.0, 0.005]")`), for the errors of the laws that need
    /// `x = [q, qdot]`; unused without extra states.
    fn extra_states_parameter(&self) -> (&'static str, String) {
        ("extra states", self.n_extra().to_string())
    }
    /// The label of extra state `k` (`"current 1"`, joints numbered from 1). Not for hot loops.
    fn extra_state_name(&self, k: usize) -> String {
        format!("z{k}")
    }

    /// Allocates the workspace. Not for the hot loop.
    fn make_data<T: Real>(&self) -> Self::Data<T>;

    /// Mass matrix `M(q)`, `(nq, nq)`, symmetric positive definite (kg m^2 and mixed units).
    fn mass_matrix<T: Real>(&self, data: &mut Self::Data<T>, q: &[T], out: &mut DMatrix<T>);

    /// Bias `h(q, qdot)`: Coriolis and centrifugal terms, gravity, link stiffness and damping,
    /// joint friction, `(nq,)` (N m for joints).
    fn bias<T: Real>(&self, data: &mut Self::Data<T>, q: &[T], qd: &[T], out: &mut [T]);

    /// Input matrix `B(q)`, `(nq, nu)`: which coordinates the inputs act on.
    fn input_matrix<T: Real>(&self, data: &mut Self::Data<T>, q: &[T], out: &mut DMatrix<T>);

    /// Forward dynamics `qdd = M^-1 (B u - h)`; the hot path, allocation-free.
    fn forward_dynamics<T: Real>(
        &self,
        data: &mut Self::Data<T>,
        q: &[T],
        qd: &[T],
        u: &[T],
        qdd: &mut [T],
    ) -> Result<(), ModelError>;

    /// Kinetic and potential energy (J). Potential includes gravity and elastic energy.
    fn energy<T: Real>(&self, data: &mut Self::Data<T>, q: &[T], qd: &[T]) -> Energy<T>;

    /// Power dissipated by friction and structural damping, `qdot^T D qdot >= 0` (W).
    /// With it, `dE/dt = qdot^T B u - dissipated_power`.
    fn dissipated_power<T: Real>(&self, data: &mut Self::Data<T>, q: &[T], qd: &[T]) -> T;

    /// Length of an output, or `None` if the model does not have it.
    fn output_len(&self, kind: OutputKind) -> Option<usize>;

    /// Evaluates an output into `out` (length [`output_len`](Mechanism::output_len)).
    fn output<T: Real>(&self, data: &mut Self::Data<T>, kind: OutputKind, q: &[T], out: &mut [T]);

    /// The closed-form two-link arm behind this model, if it is one: the batch engine then
    /// runs it four rollouts at a time in SIMD lanes (`rollout::lanes`).
    fn as_two_link(&self) -> Option<&two_link::TwoLinkArm> {
        None
    }

    /// The saturation and pure delay of the inputs, if the model has them: the engine applies
    /// them between the controller and the dynamics and records the applied input
    /// ([`actuation`]). `None` (the default) leaves the input as commanded.
    fn actuation(&self) -> Option<&actuation::Actuation> {
        None
    }

    /// The single flexible link behind this model, if it is one: the batch engine then runs
    /// it four rollouts at a time in SIMD lanes (`rollout::lanes_flexible`) when its fast
    /// path applies.
    fn as_flexible_link(&self) -> Option<&flexible_link::FlexibleLink> {
        None
    }

    /// The planar chain behind this model, if it is one: the batch engine then runs it in SIMD
    /// lanes (`rollout::lanes_chain`) when its lane kernel applies.
    fn as_planar_chain(&self) -> Option<&planar_chain::PlanarChain> {
        None
    }

    /// The flexible-joint arm behind this model, if it is one: the batch engine then runs it in
    /// SIMD lanes (`rollout::lanes_flexible_joint`) when its lane kernel applies.
    fn as_flexible_joint_arm(&self) -> Option<&flexible_joint::FlexibleJointArm> {
        None
    }

    /// Kinetic and potential energy (J) of the full state `x (nx,)`: [`energy`](Mechanism::energy)
    /// plus what the extra states store (an inductor's `1/2 L i^2` counts as kinetic: in the
    /// circuit's Lagrangian with charge coordinates it is the current's co-energy).
    fn state_energy<T: Real>(&self, data: &mut Self::Data<T>, x: &[T]) -> Energy<T> {
        let nq = self.nq();
        self.energy(data, &x[..nq], &x[nq..2 * nq])
    }

    /// Power dissipated at the full state `x (nx,)` (W): [`dissipated_power`](Mechanism::dissipated_power)
    /// plus the extra states' losses (a winding's `R i^2`), so that
    /// `d state_energy/dt = input power - state_dissipated_power`.
    fn state_dissipated_power<T: Real>(&self, data: &mut Self::Data<T>, x: &[T]) -> T {
        let nq = self.nq();
        self.dissipated_power(data, &x[..nq], &x[nq..2 * nq])
    }

    /// `xdot = f(x, u)` with `x = [q, qdot]` (a model with extra states overrides it):
    /// the ODE right-hand side the integrators see.
    #[inline]
    fn state_derivative<T: Real>(
        &self,
        data: &mut Self::Data<T>,
        x: &[T],
        u: &[T],
        xdot: &mut [T],
    ) -> Result<(), ModelError> {
        let nq = self.nq();
        let (q, qd) = x.split_at(nq);
        let (qdot_out, qdd_out) = xdot.split_at_mut(nq);
        qdot_out.copy_from_slice(qd);
        self.forward_dynamics(data, q, qd, u, qdd_out)
    }
}

#[cfg(test)]
mod schema_tests {
    use super::flexible_link::{FlexibleLink, FLEXIBLE_LINK};
    use super::planar_chain::{PlanarChain, PLANAR_CHAIN};
    use super::two_link::{TwoLinkArm, TwoLinkParams, ACROBOT, PENDUBOT, TWO_LINK};
    use super::*;
    use crate::schema::Value;

    #[test]
    fn two_link_presets_are_the_named_constructors() {
        for (name, p) in [
            ("seed", TwoLinkParams::seed()),
            ("spong1995", TwoLinkParams::spong1995()),
            ("gymnasium", TwoLinkParams::gymnasium_acrobot()),
        ] {
            for kind in ["two_link", "acrobot"] {
                let resolved = preset(kind, name).unwrap();
                assert_eq!(TwoLinkParams::from_params(&resolved).unwrap(), p);
            }
            let mut pendubot = p.clone();
            pendubot.actuated = [true, false];
            let resolved = preset("pendubot", name).unwrap();
            assert_eq!(TwoLinkParams::from_params(&resolved).unwrap(), pendubot);
        }
        assert!(preset("two_link", "nope")
            .unwrap_err()
            .expected
            .contains("seed"));
    }

    #[test]
    fn two_link_derived_defaults_match_the_former_python_rules() {
        let given = Params::new()
            .with("m1", Value::Real(1.3))
            .with("l1", Value::Real(0.7))
            .with("l2", Value::Real(1.1));
        let r = TWO_LINK.resolve(&given, "").unwrap();
        assert_eq!(r.real("lc1").unwrap(), 0.5 * 0.7);
        assert_eq!(r.real("lc2").unwrap(), 0.5 * 1.1);
        assert_eq!(r.real("I1").unwrap(), 1.3 * (0.7 * 0.7) / 12.0);
        assert_eq!(r.real("I2").unwrap(), 1.0 * (1.1 * 1.1) / 12.0);
        assert_eq!(r.vector2("gravity").unwrap(), [0.0, -9.81]);
        assert_eq!(r.bools("actuated").unwrap(), &[false, true]);
        // Resolving a resolved map changes nothing.
        assert_eq!(TWO_LINK.resolve(&r, "").unwrap(), r);
        assert!(TwoLinkArm::from_params(&r).is_ok());
    }

    #[test]
    fn acrobot_and_pendubot_fix_the_actuation() {
        let swapped = Params::new().with("actuated", Value::Bools(vec![true, false]));
        let e = ACROBOT.resolve(&swapped, "").unwrap_err();
        assert!(e.to_string().contains("Acrobot has actuated"), "{e}");
        assert!(PENDUBOT.resolve(&swapped, "").is_ok());
        assert!(TWO_LINK.resolve(&swapped, "").is_ok());
    }

    #[test]
    fn validation_names_field_and_value() {
        let e = TWO_LINK
            .resolve(&Params::new().with("m1", Value::Real(-1.0)), "")
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "m1 = -1 is invalid: expected a finite number > 0"
        );
        let e = TWO_LINK
            .resolve(&Params::new().with("ml", Value::Real(1.0)), "")
            .unwrap_err();
        assert!(e.to_string().contains("did you mean 'm1'?"), "{e}");
        let links = |length: f64| {
            Params::new().with(
                "links",
                Value::Tables(vec![
                    Params::new()
                        .with("mass", Value::Real(1.0))
                        .with("length", Value::Real(1.0)),
                    Params::new()
                        .with("mass", Value::Real(1.0))
                        .with("length", Value::Real(length)),
                ]),
            )
        };
        let e = PLANAR_CHAIN.resolve(&links(-2.0), "").unwrap_err();
        assert_eq!(
            e.to_string(),
            "links[1].length = -2 is invalid: expected a finite number > 0"
        );
        let r = PLANAR_CHAIN.resolve(&links(2.0), "").unwrap();
        let second = &r.tables("links").unwrap()[1];
        assert_eq!(second.real("com").unwrap(), 1.0);
        assert_eq!(second.real("inertia").unwrap(), 1.0 * (2.0 * 2.0) / 12.0);
        assert!(PlanarChain::from_params(&r).is_ok());
        let e = PLANAR_CHAIN.resolve(&Params::new(), "").unwrap_err();
        assert_eq!(e.field, "links");
    }

    #[test]
    fn flexible_link_classic_preset_and_required_beam() {
        let p = preset("flexible_link", "classic").unwrap();
        assert_eq!(p.real("flexural_rigidity").unwrap(), 10.0);
        assert_eq!(p.vector2("gravity").unwrap(), [0.0, 0.0]);
        assert_eq!(p.choice("boundary").unwrap(), "clamped_mass");
        let link = FlexibleLink::from_params(&p).unwrap();
        assert_eq!(link.n_modes(), 3);
        let e = FlexibleLink::from_params(&FLEXIBLE_LINK.resolve(&Params::new(), "").unwrap())
            .unwrap_err();
        assert_eq!(e.field, "length");
        let mut many = p.clone();
        many.set("modes", Value::Integer(41));
        let e = FlexibleLink::from_params(&many).unwrap_err();
        assert_eq!(e.to_string(), "modes = 41 is invalid: expected at most 40");
    }

    #[test]
    fn every_kind_is_listed_once() {
        let mut kinds: Vec<&str> = SCHEMAS.iter().map(|s| s.kind).collect();
        kinds.sort_unstable();
        kinds.dedup();
        assert_eq!(kinds.len(), SCHEMAS.len());
        assert!(schema("nope")
            .unwrap_err()
            .expected
            .contains("flexible_link"));
    }
}
