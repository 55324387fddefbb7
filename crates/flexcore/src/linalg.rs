//! Dense linear algebra on caller-provided storage: the crate's one Cholesky factorization and
//! its one LU factorization with partial pivoting.
//!
//! Every factorization and solve in flexcore goes through here: the models' `M qdd = rhs`
//! (through [`crate::model::spd`]), the rollout engine's Jacobian, the controllers (PFL), and
//! the Rosenbrock integrator's iteration matrix. Nothing allocates: the factor overwrites the
//! matrix, the solution overwrites the right-hand side, the pivots go into a slice the caller
//! owns. So the functions can run inside a rollout's step.
//!
//! Matrices are any square dense nalgebra matrix with dynamic shape: an owned `DMatrix`
//! (column-major) or a `DMatrixViewMut` over a row-major slice
//! (`DMatrixViewMut::from_slice_with_strides_mut(buf, n, n, n, 1)`). Vectors are slices.
//!
//! **Operation order is part of the contract.** Rollouts must give the same bits on every
//! build, so the arithmetic below is written out in a fixed order and must not be
//! "simplified": [`cholesky_in_place`] and [`cholesky_solve`] reproduce, operation for
//! operation, nalgebra 0.35's `Cholesky::new` and `solve_mut` (its `axpy` as `a x 1 + 1 y`,
//! its 8-way unrolled dot product), which the models used before; [`lu_in_place`] and
//! [`lu_solve`] are the Rosenbrock integrator's former LU (multiplier = entry times the
//! reciprocal of the pivot). The tests compare with nalgebra bit for bit.

// Index loops read as the matrix algebra they implement.
#![allow(clippy::needless_range_loop)]

use crate::scalar::Real;
use nalgebra::storage::{RawStorage, RawStorageMut};
use nalgebra::{Dyn, Matrix};

/// A square dense matrix of dynamic size, owned or a view.
pub type Square<T, S> = Matrix<T, Dyn, Dyn, S>;

/// Why a factorization failed, with the column where it stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LinalgError {
    /// Cholesky: the pivot of `column` is zero, negative, NaN or infinite (for dual numbers:
    /// judged on the real part), so the matrix is not (numerically) positive definite.
    NotPositiveDefinite { column: usize },
    /// LU: every candidate pivot in `column` is zero, or the largest is not finite.
    Singular { column: usize },
}

impl std::fmt::Display for LinalgError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LinalgError::NotPositiveDefinite { column } => {
                write!(f, "matrix is not positive definite (pivot {column})")
            }
            LinalgError::Singular { column } => write!(f, "matrix is singular (pivot {column})"),
        }
    }
}

impl std::error::Error for LinalgError {}

/// Cholesky factorization `A = L L^T` in place.
///
/// `a`: `(n, n)` symmetric positive definite; only its lower triangle (with the diagonal) is
/// read. On success the lower triangle holds `L`; the strict upper triangle is untouched (the
/// solve never reads it). Generic over the scalar, so a dual-number `M(q)` factors too.
///
/// Errors with [`LinalgError::NotPositiveDefinite`] at the first pivot that is not positive
/// and finite; `a` is then partly overwritten (contents unspecified).
pub fn cholesky_in_place<T: Real, S: RawStorageMut<T, Dyn, Dyn>>(
    a: &mut Square<T, S>,
) -> Result<(), LinalgError> {
    let n = a.nrows();
    assert_eq!(a.ncols(), n, "cholesky_in_place: the matrix must be square");
    for j in 0..n {
        // Column `j` minus the contributions of the columns already factored (left-looking).
        for k in 0..j {
            let factor = -a[(j, k)];
            for i in j..n {
                a[(i, j)] = factor * a[(i, k)] * T::one() + T::one() * a[(i, j)];
            }
        }
        let diag = a[(j, j)];
        let root = if diag.is_zero() {
            None
        } else {
            diag.try_sqrt()
        };
        match root {
            Some(d) if d.is_finite() => {
                a[(j, j)] = d;
                for i in j + 1..n {
                    a[(i, j)] /= d;
                }
            }
            _ => return Err(LinalgError::NotPositiveDefinite { column: j }),
        }
    }
    Ok(())
}

/// Solves `L L^T x = b` in place (`b` becomes `x`), `l` from [`cholesky_in_place`].
///
/// `l`: `(n, n)` (lower triangle read); `b`: `(n,)`.
pub fn cholesky_solve<T: Real, S: RawStorage<T, Dyn, Dyn>>(l: &Square<T, S>, b: &mut [T]) {
    let n = l.nrows();
    assert_eq!(
        b.len(),
        n,
        "cholesky_solve: right-hand side of the wrong length"
    );
    // L y = b, column by column (an `axpy` per column).
    for i in 0..n {
        let coeff = b[i] / l[(i, i)];
        b[i] = coeff;
        for r in i + 1..n {
            b[r] = -coeff * l[(r, i)] * T::one() + T::one() * b[r];
        }
    }
    // L^T x = y, a dot product per row.
    for i in (0..n).rev() {
        let dot = unrolled_dot(l, i, b);
        b[i] = (b[i] - dot) / l[(i, i)];
    }
}

/// `sum_{k > i} l[(k, i)] b[k]` summed as nalgebra's `dot` sums a dynamic-length vector (see
/// [`unrolled_sum`]).
#[inline(always)]
fn unrolled_dot<T: Real, S: RawStorage<T, Dyn, Dyn>>(l: &Square<T, S>, i: usize, b: &[T]) -> T {
    unrolled_sum(l.nrows() - (i + 1), |k| l[(i + 1 + k, i)] * b[i + 1 + k])
}

/// `sum_{k < len} term(k)` in nalgebra's order for a dynamic-length dot product: eight
/// interleaved partial sums over blocks of eight, combined pairwise, then the tail in order.
/// Every Cholesky solve of the crate sums this way, so a flat-storage solve
/// (`planar_chain_fast`) gives `model::spd::solve_spd_in_place`'s bits.
#[inline(always)]
pub(crate) fn unrolled_sum<T: Real>(len: usize, term: impl Fn(usize) -> T) -> T {
    let mut acc = [T::zero(); 8];
    let mut k = 0;
    while len - k >= 8 {
        for (m, a) in acc.iter_mut().enumerate() {
            *a += term(k + m);
        }
        k += 8;
    }
    let mut res = T::zero();
    res += acc[0] + acc[4];
    res += acc[1] + acc[5];
    res += acc[2] + acc[6];
    res += acc[3] + acc[7];
    for k in k..len {
        res += term(k);
    }
    res
}

/// LU factorization with partial pivoting in place: `P A = L U`.
///
/// `a`: `(n, n)`; on success holds `U` on and above the diagonal and the multipliers of `L`
/// (unit diagonal, not stored) below. `pivots`: `(n,)`, `pivots[k]` is the row swapped with
/// row `k` at step `k`. Returns `det A`.
///
/// Errors with [`LinalgError::Singular`] when a column has no non-zero finite pivot (`a` is
/// then partly overwritten). A nearly singular matrix factors: callers that need a margin test
/// the returned determinant.
pub fn lu_in_place<S: RawStorageMut<f64, Dyn, Dyn>>(
    a: &mut Square<f64, S>,
    pivots: &mut [usize],
) -> Result<f64, LinalgError> {
    let n = a.nrows();
    assert_eq!(a.ncols(), n, "lu_in_place: the matrix must be square");
    assert_eq!(pivots.len(), n, "lu_in_place: pivots of the wrong length");
    let mut det = 1.0;
    for k in 0..n {
        let mut p = k;
        let mut best = a[(k, k)].abs();
        for i in k + 1..n {
            let v = a[(i, k)].abs();
            if v > best {
                best = v;
                p = i;
            }
        }
        pivots[k] = p;
        if best == 0.0 || !best.is_finite() {
            return Err(LinalgError::Singular { column: k });
        }
        if p != k {
            a.swap_rows(k, p);
            det = -det;
        }
        det *= a[(k, k)];
        let inv = 1.0 / a[(k, k)];
        for i in k + 1..n {
            let l = a[(i, k)] * inv;
            a[(i, k)] = l;
            if l != 0.0 {
                for j in k + 1..n {
                    a[(i, j)] -= l * a[(k, j)];
                }
            }
        }
    }
    Ok(det)
}

/// Solves `A x = b` in place (`b` becomes `x`) with the factor and pivots from
/// [`lu_in_place`]. `lu`: `(n, n)`; `pivots`, `b`: `(n,)`.
pub fn lu_solve<S: RawStorage<f64, Dyn, Dyn>>(
    lu: &Square<f64, S>,
    pivots: &[usize],
    b: &mut [f64],
) {
    let n = lu.nrows();
    assert_eq!(b.len(), n, "lu_solve: right-hand side of the wrong length");
    for (k, &p) in pivots.iter().enumerate().take(n) {
        b.swap(k, p);
    }
    for i in 1..n {
        let mut s = b[i];
        for j in 0..i {
            s -= lu[(i, j)] * b[j];
        }
        b[i] = s;
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for j in i + 1..n {
            s -= lu[(i, j)] * b[j];
        }
        b[i] = s / lu[(i, i)];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DMatrix, DMatrixViewMut, DVector};
    use num_dual::Dual64;

    /// A deterministic SPD matrix `G G^T + n I` with entries of mixed sign and magnitude.
    fn spd(n: usize, seed: u64) -> DMatrix<f64> {
        let mut s = seed;
        let mut next = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        let g = DMatrix::from_fn(n, n, |_, _| next() * 3.0);
        &g * g.transpose() + DMatrix::identity(n, n) * (0.1 * n as f64)
    }

    #[test]
    fn cholesky_is_bit_identical_to_nalgebra() {
        // Sizes past 16 exercise the unrolled dot product's blocks of eight and its tail.
        for n in 0..20 {
            let a = spd(n, n as u64 + 1);
            let b0: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).sin() + 0.1).collect();
            let reference = nalgebra::Cholesky::new(a.clone()).unwrap();
            let mut want = DVector::from_column_slice(&b0);
            reference.solve_mut(&mut want);
            let mut l = a.clone();
            cholesky_in_place(&mut l).unwrap();
            let mut got = b0.clone();
            cholesky_solve(&l, &mut got);
            let ref_l = reference.unpack_dirty();
            for j in 0..n {
                for i in j..n {
                    assert_eq!(
                        l[(i, j)].to_bits(),
                        ref_l[(i, j)].to_bits(),
                        "n={n} L({i},{j})"
                    );
                }
            }
            for i in 0..n {
                assert_eq!(got[i].to_bits(), want[i].to_bits(), "n={n} x[{i}]");
            }
        }
    }

    #[test]
    fn dual_cholesky_is_bit_identical_to_nalgebra() {
        for n in [1, 3, 9, 17] {
            let a = spd(n, 7 * n as u64);
            let da = spd(n, 11 * n as u64);
            let m = DMatrix::from_fn(n, n, |i, j| Dual64::new(a[(i, j)], da[(i, j)]));
            let b0: Vec<Dual64> = (0..n).map(|i| Dual64::new(i as f64 - 1.5, 0.3)).collect();
            let reference = nalgebra::Cholesky::new(m.clone()).unwrap();
            let mut want = DVector::from_column_slice(&b0);
            reference.solve_mut(&mut want);
            let mut l = m.clone();
            cholesky_in_place(&mut l).unwrap();
            let mut got = b0.clone();
            cholesky_solve(&l, &mut got);
            for i in 0..n {
                assert_eq!(got[i].re.to_bits(), want[i].re.to_bits());
                assert_eq!(got[i].eps.to_bits(), want[i].eps.to_bits());
            }
        }
    }

    #[test]
    fn cholesky_rejects_what_is_not_positive_definite() {
        let err = |v: [f64; 4]| cholesky_in_place(&mut DMatrix::from_row_slice(2, 2, &v));
        assert_eq!(
            err([1.0, 2.0, 2.0, 1.0]),
            Err(LinalgError::NotPositiveDefinite { column: 1 })
        );
        assert_eq!(
            err([0.0, 0.0, 0.0, 1.0]),
            Err(LinalgError::NotPositiveDefinite { column: 0 })
        );
        assert_eq!(
            err([f64::NAN, 0.0, 0.0, 1.0]),
            Err(LinalgError::NotPositiveDefinite { column: 0 })
        );
        assert_eq!(
            err([1.0, 0.0, 0.0, f64::INFINITY]),
            Err(LinalgError::NotPositiveDefinite { column: 1 })
        );
    }

    #[test]
    fn lu_solves_and_gives_the_determinant_in_both_layouts() {
        let rows = [0.0, 2.0, 1.0, 1.0, 1.0, 0.0, 3.0, 0.0, 1.0];
        let a0 = DMatrix::from_row_slice(3, 3, &rows);
        let b0 = [1.0, -2.0, 0.5];
        let mut lu = a0.clone();
        let mut piv = [0; 3];
        let det = lu_in_place(&mut lu, &mut piv).unwrap();
        assert!((det - a0.determinant()).abs() < 1e-12);
        let mut x = b0;
        lu_solve(&lu, &piv, &mut x);
        let r = &a0 * DVector::from_column_slice(&x);
        for i in 0..3 {
            assert!((r[i] - b0[i]).abs() < 1e-13);
        }
        // The same matrix stored row-major (the integrator's layout) gives the same bits.
        let mut buf = rows;
        let mut view = DMatrixViewMut::from_slice_with_strides_mut(&mut buf, 3, 3, 3, 1);
        let mut piv_rm = [0; 3];
        assert_eq!(lu_in_place(&mut view, &mut piv_rm), Ok(det));
        let mut y = b0;
        lu_solve(&view, &piv_rm, &mut y);
        assert_eq!((piv, x), (piv_rm, y));
    }

    #[test]
    fn lu_rejects_a_singular_matrix() {
        let mut a = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 4.0]);
        assert_eq!(
            lu_in_place(&mut a, &mut [0; 2]),
            Err(LinalgError::Singular { column: 1 })
        );
        let mut a = DMatrix::from_row_slice(2, 2, &[f64::NAN, 0.0, 0.0, 1.0]);
        assert_eq!(
            lu_in_place(&mut a, &mut [0; 2]),
            Err(LinalgError::Singular { column: 0 })
        );
    }
}
