//! numpy <-> Rust conversions with shape checks that name the argument.

use crate::errors::{type_error, value_error};
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;

/// A float64 array as a flat row-major Vec plus its shape. Accepts anything numpy converts.
pub fn flat_f64(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<(Vec<f64>, Vec<usize>)> {
    let py = obj.py();
    let np = py.import("numpy")?;
    let arr = np
        .call_method1("ascontiguousarray", (obj, "float64"))
        .map_err(|e| type_error(format!("{name}: cannot convert to a float64 array ({e})")))?;
    let arr: PyReadonlyArrayDyn<'_, f64> = arr.extract()?;
    let shape = arr.shape().to_vec();
    let data = arr
        .as_slice()
        .map_err(|e| value_error(format!("{name}: {e}")))?
        .to_vec();
    Ok((data, shape))
}

/// A 1-D float64 vector of length `n`.
pub fn vector(obj: &Bound<'_, PyAny>, name: &str, n: usize) -> PyResult<Vec<f64>> {
    let (data, shape) = flat_f64(obj, name)?;
    if shape.len() > 1 || data.len() != n {
        return Err(value_error(format!(
            "{name} must have shape ({n},), got {shape:?}"
        )));
    }
    Ok(data)
}

pub fn to_array1<'py>(py: Python<'py>, v: Vec<f64>) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_vec(py, v)
}

pub fn to_array2<'py>(
    py: Python<'py>,
    m: &nalgebra::DMatrix<f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let (r, c) = m.shape();
    let mut row_major = Vec::with_capacity(r * c);
    for i in 0..r {
        for j in 0..c {
            row_major.push(m[(i, j)]);
        }
    }
    PyArray1::from_vec(py, row_major).reshape([r, c])
}
