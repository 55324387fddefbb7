//! The scalar type every model is written over, and angle wrapping.
//!
//! Models are generic over [`Real`] so that one implementation serves two purposes: `f64` for
//! simulation (monomorphised, no overhead) and forward-mode dual numbers (`num_dual::Dual64`)
//! for exact Jacobians in [`crate::linearize`]. Exact derivatives matter here: zeros of
//! flexible-link models sit close together and finite differences blur them.

use nalgebra::RealField;
use std::any::Any;

/// A real scalar: `f64`, or a dual number for automatic differentiation.
pub trait Real: RealField + Copy {
    /// Converts a model constant (stored as `f64`) to this scalar type.
    #[inline(always)]
    fn c(value: f64) -> Self {
        nalgebra::convert(value)
    }

    /// `(sin, cos)` in one call. For `f64` this is the lane `sin_cos` of [`crate::simd`] on
    /// one lane: the same operations as the SIMD batch path (`rollout::lanes`) at every width
    /// and CPU level, so a rollout gives the same bits whichever path runs it. Other scalars
    /// (dual numbers) use their own `sin_cos`. The type test folds at compile time.
    #[inline(always)]
    fn sin_cos_fast(self) -> (Self, Self) {
        if let Some(&v) = (&self as &dyn Any).downcast_ref::<f64>() {
            let (s, c) = crate::simd::Lanes::<1>::splat(v).sin_cos();
            (Self::c(s.0[0]), Self::c(c.0[0]))
        } else {
            self.sin_cos()
        }
    }
}

impl<T: RealField + Copy> Real for T {}

/// An angle or angle difference (rad) wrapped into `[-pi, pi)`: the one definition used by
/// every controller, switching region and the SIMD batch path (angles are measured from the
/// downward vertical, so a pendulum upright is `pi` and `wrap_angle(theta - pi)` is its error).
#[inline]
pub fn wrap_angle(a: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    (a + std::f64::consts::PI).rem_euclid(two_pi) - std::f64::consts::PI
}
