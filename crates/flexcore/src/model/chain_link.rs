//! [`Link`]: the description of one link of a [`PlanarChain`](super::planar_chain::PlanarChain).

use crate::beam::from_params::{beam_params, modal_data_with_load};
use crate::beam::ModalData;
use crate::error::{require_finite, require_non_negative, require_positive, ParamError};
use crate::schema::{Bound, DefaultRule, Fixed, Param, Params, Schema, Type, Value};
use std::sync::Arc;

/// The body of a link: rigid, or flexible with assumed modes.
#[derive(Debug, Clone, PartialEq)]
pub enum LinkBody {
    /// A rigid link: `mass` (kg), `length` joint to tip (m), `com` distance of the centre of
    /// mass from the joint along the link (m), `inertia` about the centre of mass (kg m^2).
    Rigid {
        mass: f64,
        length: f64,
        com: f64,
        inertia: f64,
    },
    /// A flexible link clamped at its joint, described by its modal data (shared, immutable).
    Flexible(Arc<ModalData>),
}

/// One link of a planar chain together with its joint (at the link's base) and its tip payload.
#[derive(Debug, Clone, PartialEq)]
pub struct Link {
    /// The link body.
    pub body: LinkBody,
    /// Rotary inertia at the joint turning with the link's base frame (hub, rotor), kg m^2.
    pub joint_inertia: f64,
    /// Point mass at the link's tip (kg); for a link followed by another, the next joint's mass.
    pub tip_mass: f64,
    /// Rotary inertia of the tip payload (kg m^2), turning with the tip tangent.
    pub tip_inertia: f64,
    /// Viscous friction of the joint (N m s/rad).
    pub joint_friction: f64,
    /// Whether the joint has a motor (an input). Inputs are ordered by joint.
    pub actuated: bool,
}

impl Link {
    /// A rigid link with an actuated, frictionless joint and no payload.
    pub fn rigid(mass: f64, length: f64, com: f64, inertia: f64) -> Self {
        Self::from_body(LinkBody::Rigid {
            mass,
            length,
            com,
            inertia,
        })
    }

    /// A flexible link with an actuated, frictionless joint and no payload.
    pub fn flexible(modal: ModalData) -> Self {
        Self::from_body(LinkBody::Flexible(Arc::new(modal)))
    }

    fn from_body(body: LinkBody) -> Self {
        Self {
            body,
            joint_inertia: 0.0,
            tip_mass: 0.0,
            tip_inertia: 0.0,
            joint_friction: 0.0,
            actuated: true,
        }
    }

    /// Sets the joint (hub) inertia.
    pub fn with_joint_inertia(mut self, inertia: f64) -> Self {
        self.joint_inertia = inertia;
        self
    }

    /// Sets the tip payload (mass, rotary inertia).
    pub fn with_tip(mut self, mass: f64, inertia: f64) -> Self {
        self.tip_mass = mass;
        self.tip_inertia = inertia;
        self
    }

    /// Sets the joint viscous friction.
    pub fn with_friction(mut self, friction: f64) -> Self {
        self.joint_friction = friction;
        self
    }

    /// Makes the joint passive (no input).
    pub fn passive(mut self) -> Self {
        self.actuated = false;
        self
    }

    /// Length joint to tip (m).
    pub fn length(&self) -> f64 {
        match &self.body {
            LinkBody::Rigid { length, .. } => *length,
            LinkBody::Flexible(m) => m.length(),
        }
    }

    /// Number of modal coordinates.
    pub fn n_modes(&self) -> usize {
        match &self.body {
            LinkBody::Rigid { .. } => 0,
            LinkBody::Flexible(m) => m.n_modes(),
        }
    }

    /// Checks the parameters; `prefix` names the link in errors (e.g. `"links[1]"`).
    pub fn validate(&self, prefix: &str) -> Result<(), ParamError> {
        if let LinkBody::Rigid {
            mass,
            length,
            com,
            inertia,
        } = self.body
        {
            require_positive(&format!("{prefix}.mass"), mass)?;
            require_positive(&format!("{prefix}.length"), length)?;
            require_finite(&format!("{prefix}.com"), com)?;
            require_non_negative(&format!("{prefix}.inertia"), inertia)?;
        }
        require_non_negative(&format!("{prefix}.joint_inertia"), self.joint_inertia)?;
        require_non_negative(&format!("{prefix}.tip_mass"), self.tip_mass)?;
        require_non_negative(&format!("{prefix}.tip_inertia"), self.tip_inertia)?;
        require_non_negative(&format!("{prefix}.joint_friction"), self.joint_friction)?;
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------------
// Parameters described once (see `crate::schema`).

fn is_rigid(p: &Params) -> bool {
    p.choice("body").is_ok_and(|b| b == "rigid")
}

const LINK_OWN_PARAMS: [Param; 16] = {
    let [length, linear_density, flexural_rigidity, modes, boundary, damping_ratio, modal] =
        beam_params(
            2,
            "clamped_free",
            "required for a rigid link and for a uniform flexible one",
        );
    let zero = DefaultRule::Value(Fixed::Real(0.0));
    [
        Param::new(
            "body",
            "",
            "'rigid', or 'flexible' (a uniform beam, or explicit modal arrays)",
            Type::Choice(&["rigid", "flexible"]),
            Bound::None,
            DefaultRule::Value(Fixed::Choice("rigid")),
        ),
        length,
        Param::new(
            "mass",
            "kg",
            "mass of a rigid link",
            Type::Real,
            Bound::Positive,
            DefaultRule::Optional("required for a rigid link"),
        ),
        Param::new(
            "com",
            "m",
            "distance of a rigid link's centre of mass from its joint, along the link",
            Type::Real,
            Bound::Finite,
            DefaultRule::Derived {
                doc: "length / 2 (mid-link)",
                rule: |p| {
                    let l = p.real("length").ok().filter(|_| is_rigid(p))?;
                    Some(Value::Real(0.5 * l))
                },
            },
        ),
        Param::new(
            "inertia",
            "kg m^2",
            "rotary inertia of a rigid link about its centre of mass",
            Type::Real,
            Bound::NonNegative,
            DefaultRule::Derived {
                doc: "mass length^2 / 12 (slender rod)",
                rule: |p| {
                    let m = p.real("mass").ok().filter(|_| is_rigid(p))?;
                    let l = p.real("length").ok()?;
                    Some(Value::Real(m * (l * l) / 12.0))
                },
            },
        ),
        linear_density,
        flexural_rigidity,
        modes,
        boundary,
        damping_ratio,
        modal,
        Param::new(
            "joint_inertia",
            "kg m^2",
            "rotary inertia at the joint turning with the link's base (hub, rotor)",
            Type::Real,
            Bound::NonNegative,
            zero,
        ),
        Param::new(
            "tip_mass",
            "kg",
            "point mass at the link's tip (for a link followed by another: the next joint's)",
            Type::Real,
            Bound::NonNegative,
            zero,
        ),
        Param::new(
            "tip_inertia",
            "kg m^2",
            "rotary inertia of the tip payload, turning with the tip tangent",
            Type::Real,
            Bound::NonNegative,
            zero,
        ),
        Param::new(
            "joint_friction",
            "N m s/rad",
            "viscous friction of the joint",
            Type::Real,
            Bound::NonNegative,
            zero,
        ),
        Param::new(
            "actuated",
            "",
            "whether the joint has a motor (inputs are ordered by joint)",
            Type::Bool,
            Bound::None,
            DefaultRule::Value(Fixed::Bool(true)),
        ),
    ]
};

/// The link's own parameters, then its joint's drive ([`joint_extras`](super::joint_extras)).
const LINK_PARAMS: [Param; 31] =
    super::joint_extras::concat(LINK_OWN_PARAMS, super::joint_extras::joint_params());

/// One link of a chain, with its joint and tip payload (a nested table of the chain models).
pub static LINK: Schema = Schema {
    kind: "link",
    title: "Link",
    doc: "one link of a planar chain (rigid, uniform flexible or explicit modal) with its joint \
          at the link's base and its tip payload",
    params: &LINK_PARAMS,
    presets: &[],
    input_names: &[],
};

/// The rigid-body load of the links beyond a joint, the arm straight: mass (kg), first moment
/// (kg m) and rotary inertia (kg m^2) about that joint, along the undeformed axis.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct DistalLoad {
    pub mass: f64,
    pub first_moment: f64,
    pub inertia: f64,
}

impl DistalLoad {
    /// Nothing beyond (the last link's tip).
    pub const NONE: Self = Self {
        mass: 0.0,
        first_moment: 0.0,
        inertia: 0.0,
    };

    /// The load about this link's joint: its joint inertia, body, tip payload, and `beyond`
    /// (the load about its tip) moved out by the link's length (parallel axes along a line:
    /// `I + 2 L S + m L^2`).
    pub fn at_base_of(link: &Link, beyond: DistalLoad) -> Self {
        let (m, s, i) = match &link.body {
            LinkBody::Rigid {
                mass, com, inertia, ..
            } => (*mass, mass * com, inertia + mass * com * com),
            LinkBody::Flexible(d) => (d.mass(), d.first_moment(), d.inertia()),
        };
        let l = link.length();
        let tip = link.tip_mass + beyond.mass;
        Self {
            mass: m + tip,
            first_moment: s + tip * l + beyond.first_moment,
            inertia: link.joint_inertia
                + i
                + link.tip_inertia
                + beyond.inertia
                + 2.0 * l * beyond.first_moment
                + tip * l * l,
        }
    }
}

impl Link {
    /// Builds the link from a map resolved by [`LINK`]; `prefix` names it in errors
    /// (`"links[1]."`). Nothing beyond its tip but its payload (see [`Link::from_params_with`]).
    pub fn from_params(p: &Params, prefix: &str) -> Result<Self, ParamError> {
        Self::from_params_with(p, prefix, DistalLoad::NONE)
    }

    /// As [`Link::from_params`] for a link followed by `beyond` (the load of the next links
    /// about this link's tip): `clamped_mass` shapes carry `tip_mass + beyond.mass` and
    /// `tip_inertia + beyond.inertia` (De Luca and Siciliano 1991).
    pub fn from_params_with(
        p: &Params,
        prefix: &str,
        beyond: DistalLoad,
    ) -> Result<Self, ParamError> {
        let (tip_mass, tip_inertia) = (p.real("tip_mass")?, p.real("tip_inertia")?);
        let not_for = |names: &[&str], what: &str| -> Result<(), ParamError> {
            match names.iter().find(|n| p.get(n).is_some()) {
                Some(n) => Err(ParamError::new(format!("{prefix}{n}"), "given", what)),
                None => Ok(()),
            }
        };
        let need = |name: &str| {
            p.real(name).map_err(|_| {
                ParamError::new(format!("{prefix}{name}"), "missing", "a value (required)")
            })
        };
        let link = if p.choice("body")? == "rigid" {
            not_for(
                &["modal", "linear_density", "flexural_rigidity"],
                "no beam parameter for a rigid link",
            )?;
            Link::rigid(
                need("mass")?,
                need("length")?,
                need("com")?,
                need("inertia")?,
            )
        } else {
            not_for(
                &["mass", "com", "inertia"],
                "no rigid-body parameter for a flexible link (they come from the beam)",
            )?;
            Link::flexible(modal_data_with_load(
                p,
                prefix,
                (tip_mass, tip_inertia),
                (tip_mass + beyond.mass, tip_inertia + beyond.inertia),
            )?)
        };
        let link = link
            .with_joint_inertia(p.real("joint_inertia")?)
            .with_tip(tip_mass, tip_inertia)
            .with_friction(p.real("joint_friction")?);
        Ok(if p.boolean("actuated")? {
            link
        } else {
            link.passive()
        })
    }
}
