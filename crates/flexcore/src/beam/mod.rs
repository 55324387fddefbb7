//! Uniform Euler-Bernoulli beams and the modal data of flexible links.
//!
//! * [`ModalData`] (in [`modal`]): what every flexible-link model needs, computed once.
//! * [`UniformBeam`] (in [`uniform`]): exact clamped-free and clamped-mass modes of a uniform
//!   link, in a numerically stable form ([`shapes`]), roots from [`roots`], integrals by
//!   composite Gauss-Legendre quadrature ([`quadrature`]).
//! * [`from_params`]: a link's beam described by schema parameters.

pub mod from_params;
pub mod modal;
pub mod quadrature;
pub mod roots;
pub mod shapes;
pub mod uniform;

pub use modal::{ModalData, ModalParts};
pub use uniform::{BoundaryCondition, UniformBeam, MAX_MODES};
