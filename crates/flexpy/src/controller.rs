//! Native controllers: one Python class, `Controller`, around `Arc<dyn Controller>`, built by
//! the generic `build_controller` (`registry.rs`) for any kind of the registry.
//!
//! A controller may carry diagnostics of its design (a Lyapunov function and the error
//! coordinates it is built on, e.g. backstepping's `e` or `z`), evaluated by
//! [`Controller::lyapunov`] and [`Controller::errors`] on a state or a batch of states.

use crate::convert::flat_f64;
use crate::errors::guard;
use crate::errors::{type_error, value_error};
use flexcore::control;
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;
use std::sync::Arc;

pub use flexcore::control::registry::{ScalarFn, VectorFn};

#[pyclass(frozen, module = "flexarm._flexpy")]
pub struct Controller {
    pub inner: Arc<dyn control::Controller>,
    pub name: &'static str,
    pub lyapunov: Option<ScalarFn>,
    pub errors: Option<VectorFn>,
}

/// States `(..., nx)` as a flat vector, the leading shape, and `nx`.
fn states(x: &Bound<'_, PyAny>, nx: usize) -> PyResult<(Vec<f64>, Vec<usize>)> {
    let (data, shape) = flat_f64(x, "x")?;
    if shape.last() != Some(&nx) {
        return Err(value_error(format!(
            "x must have shape (..., {nx}), got {shape:?}"
        )));
    }
    Ok((data, shape[..shape.len() - 1].to_vec()))
}

#[pymethods]
impl Controller {
    #[getter]
    fn nx(&self) -> usize {
        self.inner.nx()
    }
    #[getter]
    fn nu(&self) -> usize {
        self.inner.nu()
    }
    #[getter]
    fn name(&self) -> &'static str {
        self.name
    }
    #[getter]
    fn has_lyapunov(&self) -> bool {
        self.lyapunov.is_some()
    }
    /// The gain `K (nu, nx)` of a plain state feedback (`u = u_ff - K (x - x_ref)`, limited),
    /// e.g. the one a `joint_pd_strain_feedback` designs; `None` for any other law.
    #[getter]
    fn gain<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyArray2<f64>>>> {
        let Some(sf) = self.inner.as_state_feedback() else {
            return Ok(None);
        };
        let rows: Vec<Vec<f64>> = sf
            .gain()
            .chunks(control::Controller::nx(sf).max(1))
            .map(<[f64]>::to_vec)
            .collect();
        Ok(Some(PyArray2::from_vec2(py, &rows).map_err(|e| {
            crate::errors::internal_error(format!("gain: {e}"))
        })?))
    }

    /// One evaluation of a fresh instance: for each row `i` of `x` `(nx,)` or `(N, nx)`, an
    /// instance is reset for rollout `i` at `x[i]` and asked for `u` at control step 0, time
    /// `t`. Returns `(nu,)` or `(N, nu)`. Stateful controllers (observers, switching) give
    /// their first-period output.
    fn control<'py>(
        &self,
        py: Python<'py>,
        t: f64,
        x: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (nx, nu) = (self.inner.nx(), self.inner.nu());
        let (data, lead) = states(x, nx)?;
        if lead.len() > 1 {
            return Err(value_error(format!(
                "x must have shape ({nx},) or (N, {nx}), got {lead:?} + ({nx},)"
            )));
        }
        let n = data.len() / nx.max(1);
        let out = guard(|| {
            let mut inst = self.inner.instance();
            let mut u = vec![0.0; n * nu];
            for i in 0..n {
                let xi = &data[i * nx..(i + 1) * nx];
                inst.reset(i, xi);
                inst.control(0, t, xi, &mut u[i * nu..(i + 1) * nu]);
            }
            Ok(u)
        })?;
        let arr = PyArray1::from_vec(py, out);
        if lead.is_empty() {
            Ok(arr.into_any())
        } else {
            Ok(arr.reshape([n, nu])?.into_any())
        }
    }

    /// The design's Lyapunov function at `x` `(..., nx)`; returns shape `(...)`.
    fn lyapunov<'py>(&self, py: Python<'py>, x: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let f = self.lyapunov.as_ref().ok_or_else(|| {
            type_error(format!("controller {} has no Lyapunov function", self.name))
        })?;
        let nx = self.inner.nx();
        let (data, lead) = states(x, nx)?;
        let v: Vec<f64> = guard(|| Ok(data.chunks_exact(nx).map(|xi| f(xi)).collect()))?;
        if lead.is_empty() {
            Ok(pyo3::types::PyFloat::new(py, v[0]).into_any())
        } else {
            Ok(PyArray1::from_vec(py, v).reshape(lead)?.into_any())
        }
    }

    /// The design's error coordinates at `x` `(..., nx)`; returns shape `(..., ne)`.
    fn errors<'py>(&self, py: Python<'py>, x: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let (ne, f) = self.errors.as_ref().ok_or_else(|| {
            type_error(format!("controller {} has no error coordinates", self.name))
        })?;
        let nx = self.inner.nx();
        let (data, mut lead) = states(x, nx)?;
        let v: Vec<f64> = guard(|| Ok(data.chunks_exact(nx).flat_map(|xi| f(xi)).collect()))?;
        lead.push(*ne);
        Ok(PyArray1::from_vec(py, v).reshape(lead)?.into_any())
    }

    fn __repr__(&self) -> String {
        format!(
            "<flexarm native controller {}: nx={}, nu={}>",
            self.name,
            self.inner.nx(),
            self.inner.nu()
        )
    }
}

impl Controller {
    pub fn new(inner: impl control::Controller + 'static, name: &'static str) -> Self {
        Self::from_arc(Arc::new(inner), name)
    }
    pub fn from_arc(inner: Arc<dyn control::Controller>, name: &'static str) -> Self {
        Self {
            inner,
            name,
            lyapunov: None,
            errors: None,
        }
    }
    pub fn with_lyapunov(mut self, f: ScalarFn) -> Self {
        self.lyapunov = Some(f);
        self
    }
    pub fn with_errors(mut self, f: VectorFn) -> Self {
        self.errors = Some(f);
        self
    }
}
