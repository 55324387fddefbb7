//! # flexcore
//!
//! Models, integrators, controllers and the batch rollout engine of flexarm, in pure Rust.
//! No Python here: `cargo test -p flexcore` never links an interpreter.
//!
//! * [`model`]: the [`Mechanism`](model::Mechanism) trait and the models.
//! * [`integrate`]: explicit Runge-Kutta methods from Butcher tableaux, semi-implicit Euler,
//!   Dormand-Prince 5(4) with step control, the linearly implicit RODAS3 for stiff modes.
//! * [`control`]: the [`Controller`](control::Controller) trait and controllers.
//! * [`rollout`]: batch rollouts in parallel (rayon), bit-identical for any thread count.
//! * [`linearize`]: exact Jacobians by forward-mode dual numbers.
//! * [`linalg`]: the one dense Cholesky and LU, in place on caller-provided storage.
//! * [`schema`]: every model's parameters described once (names, units, bounds, defaults,
//!   presets), from which the bindings build models.

pub mod beam;
pub mod control;
pub mod error;
pub mod integrate;
pub mod linalg;
pub mod linearize;
pub mod model;
pub mod rollout;
pub mod scalar;
pub mod schema;
pub mod simd;

pub use error::{ModelError, ParamError};
pub use model::{Energy, Mechanism, OutputKind};
pub use scalar::Real;
