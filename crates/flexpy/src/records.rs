//! Record arrays whose memory goes back to the record cache when numpy frees them.
//!
//! `PyArray::from_vec` would hand a record's `Vec` to numpy, which frees it with the array:
//! for a large record that unmaps the pages the next batch must fault in again (flexcore's
//! `records_cache`). Here the `Vec` is owned by a small Python object set as the array's
//! base; when the last array viewing it is gone, its `Drop` returns the buffer to the cache.

use flexcore::rollout::{record_cache_budget, return_record_buffer, CACHED_FROM};
use numpy::ndarray::ArrayView3;
use numpy::{PyArray1, PyArray3, PyArrayMethods};
use pyo3::prelude::*;

/// The owner of one record buffer (`numpy.ndarray.base` of a record array). Holds the
/// buffer's raw parts so that numpy's writes through the array never alias a Rust reference.
#[pyclass(module = "flexarm._flexpy", frozen, name = "RecordMemory")]
pub struct RecordMemory {
    ptr: *mut f64,
    len: usize,
    capacity: usize,
}

// SAFETY: the buffer is a plain heap block of f64 owned by this object alone; Rust never
// touches it until `Drop`, which may run on any thread.
unsafe impl Send for RecordMemory {}
unsafe impl Sync for RecordMemory {}

impl Drop for RecordMemory {
    fn drop(&mut self) {
        // SAFETY: the raw parts of a `Vec<f64>` taken apart in `record_array`; numpy freed
        // every array viewing it (this object is their base), so nothing else refers to it.
        let buffer = unsafe { Vec::from_raw_parts(self.ptr, self.len, self.capacity) };
        return_record_buffer(buffer);
    }
}

/// `buffer` as a C-contiguous `(n, t, w)` float64 array. A buffer the record cache would keep
/// is owned by a [`RecordMemory`] (back to the cache when freed); a small one is numpy's.
pub fn record_array<'py>(
    py: Python<'py>,
    buffer: Vec<f64>,
    shape: [usize; 3],
) -> PyResult<Bound<'py, PyArray3<f64>>> {
    let bytes = buffer.capacity() * std::mem::size_of::<f64>();
    if bytes < CACHED_FROM || bytes > record_cache_budget() {
        return PyArray1::from_vec(py, buffer).reshape(shape);
    }
    let len = buffer.len();
    if shape.iter().product::<usize>() != len {
        return Err(crate::errors::internal_error(format!(
            "internal error: a record of {len} values shaped as {shape:?}"
        )));
    }
    let mut buffer = std::mem::ManuallyDrop::new(buffer);
    let (ptr, capacity) = (buffer.as_mut_ptr(), buffer.capacity());
    let owner = Bound::new(py, RecordMemory { ptr, len, capacity })?;
    // SAFETY: `ptr` points to `len` initialised f64 (the shape's product, checked above) that
    // stay valid and unmoved while `owner` lives; `owner` becomes the array's base, so it
    // outlives every array viewing the memory.
    unsafe {
        let view = ArrayView3::from_shape_ptr(shape, ptr as *const f64);
        Ok(PyArray3::borrow_from_array(&view, owner.into_any()))
    }
}

/// Frees the record cache: the memory of record arrays numpy has freed, kept for the next
/// batch (up to `FLEXARM_RECORD_CACHE_MB`, see `flexarm.rollout`). Returns the bytes given
/// back to the system.
#[pyfunction]
pub fn release_record_memory(py: Python<'_>) -> usize {
    py.detach(flexcore::rollout::release_cached_records)
}

/// Bytes the record cache holds now (freed record arrays kept for the next batch).
#[pyfunction]
pub fn record_cache_bytes() -> usize {
    flexcore::rollout::cached_record_bytes()
}
