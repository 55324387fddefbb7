//! The models' use of [`crate::linalg`]: the check that `M` is positive definite when a model
//! is built, and the allocation-free solve of `M x = b` in every step.

use crate::error::{ModelError, ParamError};
use crate::linalg::{cholesky_in_place, cholesky_solve};
use crate::model::Mechanism;
use crate::scalar::Real;
use nalgebra::DMatrix;

/// Checks, when a model is built, that its mass matrix at rest (`q = 0`) is symmetric positive
/// definite (a Cholesky factor exists). Parameters that each pass their own range check can still
/// give a singular or indefinite `M`: a rigid link with its mass at the joint and no inertia
/// (`com = 0`, `inertia = 0`, nothing else turning with it), or explicit modal data whose
/// coupling `modal_first_moment` is too large for `inertia` and `modal_mass` (no real beam has
/// such integrals). Such a model could not take a single step, so it is rejected up front with
/// `hint` naming what to check.
pub fn require_spd_at_rest<M: Mechanism>(model: &M, hint: &str) -> Result<(), ParamError> {
    let nq = model.nq();
    let mut data = model.make_data::<f64>();
    let mut m = DMatrix::zeros(nq, nq);
    model.mass_matrix(&mut data, &vec![0.0; nq], &mut m);
    let finite = m.iter().all(|v| v.is_finite());
    if finite && cholesky_in_place(&mut m.clone()).is_ok() {
        return Ok(());
    }
    let min_diag = (0..nq).map(|i| m[(i, i)]).fold(f64::INFINITY, f64::min);
    Err(ParamError::new(
        "mass matrix at q = 0",
        format!("a singular or indefinite matrix (smallest diagonal entry {min_diag:e})"),
        format!("a positive definite matrix ({hint})"),
    ))
}

/// Solves `mass x = rhs` in place by Cholesky ([`crate::linalg`]), reusing `mass`'s buffer.
///
/// `mass` `(nq, nq)` is overwritten by its factor (contents unspecified afterwards, shape
/// kept); `rhs` `(nq,)` by the solution. No heap allocation.
///
/// Errors: a mass matrix or right-hand side with a non-finite entry (the state it was built
/// from overflowed, e.g. inside an integrator stage) is [`ModelError::NonFinite`]; a finite
/// mass matrix that is not positive definite is `MassMatrixNotPositiveDefinite` (a truly
/// invalid model state); a non-finite solution of finite data (a factor so close to singular
/// that the solve overflows) is `NonFinite` too.
pub fn solve_spd_in_place<T: Real>(mass: &mut DMatrix<T>, rhs: &mut [T]) -> Result<(), ModelError> {
    debug_assert_eq!(rhs.len(), mass.nrows());
    if !(mass.iter().all(|v| v.is_finite()) && rhs.iter().all(|v| v.is_finite())) {
        return Err(ModelError::NonFinite);
    }
    cholesky_in_place(mass).map_err(|_| ModelError::MassMatrixNotPositiveDefinite)?;
    cholesky_solve(mass, rhs);
    if rhs.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(ModelError::NonFinite)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_spd_and_keeps_shape() {
        let mut m = DMatrix::from_row_slice(2, 2, &[4.0, 1.0, 1.0, 3.0]);
        let mut b = [1.0_f64, 2.0];
        solve_spd_in_place(&mut m, &mut b).unwrap();
        assert!((4.0 * b[0] + b[1] - 1.0).abs() < 1e-14);
        assert!((b[0] + 3.0 * b[1] - 2.0).abs() < 1e-14);
        assert_eq!(m.shape(), (2, 2));
    }

    #[test]
    fn rejects_indefinite() {
        let mut m = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
        let mut b = [1.0_f64, 2.0];
        assert_eq!(
            solve_spd_in_place(&mut m, &mut b),
            Err(ModelError::MassMatrixNotPositiveDefinite)
        );
        assert_eq!(m.shape(), (2, 2));
    }

    #[test]
    fn non_finite_data_is_a_blow_up_not_an_indefinite_matrix() {
        // An overflowed state gives an infinite or NaN mass matrix or force: that is a
        // numerical blow-up (status non_finite), not a mass matrix that lost definiteness.
        let mut m = DMatrix::from_row_slice(2, 2, &[f64::INFINITY, 1.0, 1.0, 3.0]);
        let mut b = [1.0_f64, 2.0];
        assert_eq!(
            solve_spd_in_place(&mut m, &mut b),
            Err(ModelError::NonFinite)
        );
        let mut m = DMatrix::from_row_slice(2, 2, &[4.0, 1.0, 1.0, 3.0]);
        let mut b = [f64::NAN, 2.0];
        assert_eq!(
            solve_spd_in_place(&mut m, &mut b),
            Err(ModelError::NonFinite)
        );
    }
}
