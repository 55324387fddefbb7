//! The beam of a flexible link as parameters (see `crate::schema`): a uniform beam
//! (`length`, `linear_density`, `flexural_rigidity`, `modes`, `boundary`, `damping_ratio`) or
//! explicit modal arrays (`modal`). Shared by the single flexible link and the chain links.

use super::{BoundaryCondition, ModalData, UniformBeam};
use crate::error::ParamError;
use crate::schema::{Bound, DefaultRule, Fixed, Param, Params, Type};

/// Boundary conditions the assumed modes can come from.
///
/// `clamped_mass` uses the load the link carries at its tip: for a single link its payload, for
/// a link of a chain the whole distal load (De Luca and Siciliano 1991: the next hub, every
/// link beyond and the payload, as mass and rotary inertia about the tip, the arm beyond
/// straight). `clamped_tip_mass` uses only the link's own `tip_mass` and `tip_inertia` (the
/// same as `clamped_mass` for a single link or a chain's last link).
pub const BOUNDARIES: &[&str] = &["clamped_free", "clamped_mass", "clamped_tip_mass"];

/// The seven beam parameters, with the kind's own defaults for `modes` and `boundary` and
/// `doc` saying when the uniform-beam numbers are required.
pub const fn beam_params(modes: i64, boundary: &'static str, required: &'static str) -> [Param; 7] {
    [
        Param {
            name: "length",
            unit: "m",
            doc: "length of the undeformed link, joint to tip",
            ty: Type::Real,
            bound: Bound::Positive,
            default: DefaultRule::Optional(required),
        },
        Param {
            name: "linear_density",
            unit: "kg/m",
            doc: "mass per unit length of the uniform beam",
            ty: Type::Real,
            bound: Bound::Positive,
            default: DefaultRule::Optional(required),
        },
        Param {
            name: "flexural_rigidity",
            unit: "N m^2",
            doc: "flexural rigidity EI of the uniform beam",
            ty: Type::Real,
            bound: Bound::Positive,
            default: DefaultRule::Optional(required),
        },
        Param {
            name: "modes",
            unit: "",
            doc: "number of assumed modes (at most 40)",
            ty: Type::Integer,
            bound: Bound::NonNegative,
            default: DefaultRule::Value(Fixed::Integer(modes)),
        },
        Param {
            name: "boundary",
            unit: "",
            doc: "eigenproblem of the mode shapes: 'clamped_free' (cantilever), 'clamped_mass' \
                  (cantilever carrying the load at its tip: a single link's payload, in a chain \
                  the whole distal load as mass and inertia about the tip, De Luca and \
                  Siciliano 1991; shapes that diagonalize the loaded modal mass, faster \
                  convergence with a payload) or 'clamped_tip_mass' (only this link's own tip \
                  payload)",
            ty: Type::Choice(BOUNDARIES),
            bound: Bound::None,
            default: DefaultRule::Value(Fixed::Choice(boundary)),
        },
        Param {
            name: "damping_ratio",
            unit: "",
            doc: "modal damping ratio, one for all modes or one per mode; with explicit modal \
                  arrays a nonzero value overrides theirs",
            ty: Type::RealOrList,
            bound: Bound::None,
            default: DefaultRule::Value(Fixed::Real(0.0)),
        },
        Param {
            name: "modal",
            unit: "",
            doc: "explicit modal arrays (the fields of `ModalParts`, e.g. from finite elements) \
                  instead of a uniform beam",
            ty: Type::Modal,
            bound: Bound::None,
            default: DefaultRule::Optional(
                "a uniform beam from length, linear_density, flexural_rigidity",
            ),
        },
    ]
}

/// A uniform-beam error names the parameter as the user wrote it (`modes`, under `prefix`).
fn beam_err(prefix: &str, mut e: ParamError) -> ParamError {
    if e.field == "n_modes" {
        e.field = "modes".into();
    }
    e.field = format!("{prefix}{}", e.field);
    e
}

/// The modal data of a link described by resolved beam parameters; `tip_mass`/`tip_inertia`
/// are the payload the link carries (the `clamped_mass` shapes use it). `prefix` names the
/// link in errors (`"links[1]."`).
pub fn modal_data_from_params(
    p: &Params,
    prefix: &str,
    tip_mass: f64,
    tip_inertia: f64,
) -> Result<ModalData, ParamError> {
    modal_data_with_load(p, prefix, (tip_mass, tip_inertia), (tip_mass, tip_inertia))
}

/// As [`modal_data_from_params`], with the link's own payload `own` and the whole load at its
/// tip `distal` (each `(mass kg, rotary inertia about the tip kg m^2)`): `clamped_mass` shapes
/// use `distal`, `clamped_tip_mass` shapes `own`.
pub fn modal_data_with_load(
    p: &Params,
    prefix: &str,
    own: (f64, f64),
    distal: (f64, f64),
) -> Result<ModalData, ParamError> {
    if let Some(parts) = p.modal("modal") {
        let mut parts = parts.clone();
        let n = parts.modal_integral.len();
        let zeta = p.reals_for("damping_ratio", n)?;
        // A damping ratio given with explicit arrays overrides theirs, so that
        // `replace(damping_ratio=...)` works for finite-element links too.
        if zeta.iter().any(|&z| z != 0.0) {
            parts.damping_ratio = zeta;
        }
        // The single link's arrays are named as its own fields (`modal_mass = ...`), a chain
        // link's under its `modal` table (`links[1].modal.modal_mass = ...`).
        let modal_prefix = if prefix.is_empty() {
            String::new()
        } else {
            format!("{prefix}modal.")
        };
        return ModalData::from_parts(parts).map_err(|e| beam_err(&modal_prefix, e));
    }
    let need = |name: &str| {
        p.real(name).map_err(|_| {
            ParamError::new(
                format!("{prefix}{name}"),
                "missing",
                "a value (required unless modal is given)",
            )
        })
    };
    let beam = UniformBeam::new(
        need("length")?,
        need("linear_density")?,
        need("flexural_rigidity")?,
    )
    .map_err(|e| beam_err(prefix, e))?;
    let n = p.integer("modes")?;
    let n = usize::try_from(n)
        .map_err(|_| ParamError::new(format!("{prefix}modes"), n, "an integer >= 0"))?;
    let bc = match p.choice("boundary")? {
        "clamped_mass" => BoundaryCondition::ClampedMass {
            mass: distal.0,
            inertia: distal.1,
        },
        "clamped_tip_mass" => BoundaryCondition::ClampedMass {
            mass: own.0,
            inertia: own.1,
        },
        _ => BoundaryCondition::ClampedFree,
    };
    let ratios = p.reals_for("damping_ratio", n)?;
    beam.modal_data(n, bc, 0.0)
        .and_then(|m| m.with_damping_ratios(&ratios))
        .map_err(|e| beam_err(prefix, e))
}
