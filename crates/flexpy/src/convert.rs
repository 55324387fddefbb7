//! numpy <-> Rust conversions with shape checks that name the argument.

use crate::errors::{internal_error, type_error, value_error};
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyBool;

/// `obj` as a C-contiguous, aligned float64 numpy array. Accepts what holds real numbers (floats,
/// integers, booleans, in any array-like, as numpy converts them); refuses, with a `TypeError`
/// naming `name`, `None`, complex numbers (numpy would silently keep the real part) and
/// arrays of other objects (numpy would turn `None` into NaN).
pub fn real_array<'py>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<Bound<'py, PyAny>> {
    // The common case, a float64 C-contiguous aligned array, is used as it is: the numpy
    // calls below cost about a microsecond per argument, a large share of a single query.
    if let Ok(a) = obj.cast::<numpy::PyArrayDyn<f64>>() {
        if a.is_c_contiguous() && (a.data() as usize).is_multiple_of(std::mem::align_of::<f64>()) {
            return Ok(obj.clone());
        }
    }
    let py = obj.py();
    let np = py.import("numpy")?;
    if obj.is_none() {
        return Err(type_error(format!(
            "{name} must be an array of real numbers, got None"
        )));
    }
    let arr = np
        .call_method1("asarray", (obj,))
        .map_err(|e| type_error(format!("{name}: cannot convert to a float64 array ({e})")))?;
    let kind: String = arr.getattr("dtype")?.getattr("kind")?.extract()?;
    // Complex values would silently lose their imaginary part, and an object array (holding
    // `None`, say) would turn into NaN: refuse both. Other kinds convert as numpy converts them.
    let what = match kind.as_str() {
        "c" => Some(format!(
            "complex values (dtype {}); pass the real part explicitly",
            arr.getattr("dtype")?.str()?
        )),
        "O" => Some(format!("a {} holding non-numbers", type_name(obj))),
        _ => None,
    };
    if let Some(what) = what {
        return Err(type_error(format!(
            "{name} must be an array of real numbers, got {what}"
        )));
    }
    // Strided (`a[:, ::2]`) and other-byte-order arrays are copied by `ascontiguousarray`
    // (which also makes a scalar shape `(1,)`), unaligned ones (Dask's zero-copy buffers) by
    // `require`: accepted as copies, never refused.
    let contiguous = np
        .call_method1("ascontiguousarray", (arr, "float64"))
        .map_err(|e| type_error(format!("{name}: cannot convert to a float64 array ({e})")))?;
    np.call_method1("require", (contiguous, py.None(), "A"))
}

/// A float64 array as a flat row-major Vec plus its shape (see [`real_array`] for what is
/// accepted).
pub fn flat_f64(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<(Vec<f64>, Vec<usize>)> {
    let arr = real_array(obj, name)?;
    let arr: PyReadonlyArrayDyn<'_, f64> = arr.extract()?;
    let shape = arr.shape().to_vec();
    let data = arr
        .as_slice()
        .map_err(|e| internal_error(format!("{name}: not contiguous after copying ({e})")))?
        .to_vec();
    Ok((data, shape))
}

/// A shape as Python prints it: `(3,)`, `(2, 4)`.
pub fn shape_str(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|v| v.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map_or_else(|_| "?".to_string(), |n| n.to_string())
}

/// A real-number argument (`dt`, `rtol`, ...): an int or float (numpy scalars too), not a
/// bool; `TypeError` naming `name` otherwise. Range checks are the caller's.
pub fn real_arg(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<f64> {
    let real = obj.py().import("numbers")?.getattr("Real")?;
    if obj.is_instance_of::<PyBool>() || !obj.is_instance(&real)? {
        return Err(type_error(format!(
            "{name} must be a number, got {}",
            type_name(obj)
        )));
    }
    obj.extract::<f64>().map_err(|_| {
        value_error(format!(
            "{name} = {} is invalid: expected a finite number",
            obj.repr()
                .map_or_else(|_| "?".to_string(), |r| r.to_string())
        ))
    })
}

/// A count argument (`steps`, `threads`, ...): an integer (numpy integers too), not a bool,
/// `>= minimum` and representable; a clear error naming `name` instead of `OverflowError`.
pub fn count_arg(obj: &Bound<'_, PyAny>, name: &str, minimum: usize) -> PyResult<usize> {
    if obj.is_instance_of::<PyBool>() || !obj.hasattr("__index__")? {
        return Err(type_error(format!(
            "{name} must be an integer, got {}",
            type_name(obj)
        )));
    }
    let index = obj.call_method0("__index__")?;
    let shown = index
        .repr()
        .map_or_else(|_| "?".to_string(), |r| r.to_string());
    match index.extract::<usize>() {
        Ok(v) if v >= minimum => Ok(v),
        Ok(_) => Err(value_error(format!(
            "{name} = {shown} is invalid: expected an integer >= {minimum}"
        ))),
        Err(_) if index.lt(0)? => Err(value_error(format!(
            "{name} = {shown} is invalid: expected an integer >= {minimum}"
        ))),
        Err(_) => Err(value_error(format!(
            "{name} = {shown} is invalid: expected an integer <= {} (it is far too large)",
            usize::MAX
        ))),
    }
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
