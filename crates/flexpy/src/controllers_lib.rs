//! Bindings of the values controllers take (`flexcore::control`): references, input shapers,
//! switching regions. The controllers themselves are built by `registry.rs`.
//!
//! Arrays are taken flat (row-major) from anything numpy converts; the library checks lengths
//! and values and its `ParamError` becomes a `ValueError` naming the field.

use crate::convert::flat_f64;
use crate::dispatch;
use crate::errors::value_error;
use crate::errors::{guard, param_err};
use crate::model::Model;
use flexcore::control::{self, EnergySwingUp, Shaper, SwitchCondition};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;

/// Anything numpy converts, as a flat row-major float64 vector.
fn flat(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<f64>> {
    Ok(flat_f64(obj, name)?.0)
}

/// A joint reference `(q_r, qd_r, qdd_r)(t)` for `n` joints (rad, rad/s, rad/s^2).
#[pyclass(frozen, name = "Reference", module = "flexarm._flexpy")]
#[derive(Clone)]
pub struct PyReference {
    pub inner: control::Reference,
}

#[pymethods]
impl PyReference {
    /// Constant `q (n,)`.
    #[staticmethod]
    fn setpoint(q: &Bound<'_, PyAny>) -> PyResult<Self> {
        let q = flat(q, "q")?;
        guard(|| {
            Ok(Self {
                inner: control::Reference::setpoint(q).map_err(param_err)?,
            })
        })
    }
    /// `before` for `t < t_step`, `after` from `t_step` on.
    #[staticmethod]
    fn step(before: &Bound<'_, PyAny>, after: &Bound<'_, PyAny>, t_step: f64) -> PyResult<Self> {
        let (b, a) = (flat(before, "before")?, flat(after, "after")?);
        guard(|| {
            Ok(Self {
                inner: control::Reference::step(b, a, t_step).map_err(param_err)?,
            })
        })
    }
    /// Rest-to-rest quintic from `q0` to `q1` over `[t0, t0 + duration]`.
    #[staticmethod]
    fn quintic(
        q0: &Bound<'_, PyAny>,
        q1: &Bound<'_, PyAny>,
        t0: f64,
        duration: f64,
    ) -> PyResult<Self> {
        let (a, b) = (flat(q0, "q0")?, flat(q1, "q1")?);
        guard(|| {
            Ok(Self {
                inner: control::Reference::quintic(a, b, t0, duration).map_err(param_err)?,
            })
        })
    }
    /// `offset + amplitude sin(omega t + phase)`, each `(n,)`.
    #[staticmethod]
    fn sinusoid(
        offset: &Bound<'_, PyAny>,
        amplitude: &Bound<'_, PyAny>,
        omega: &Bound<'_, PyAny>,
        phase: &Bound<'_, PyAny>,
    ) -> PyResult<Self> {
        let o = flat(offset, "offset")?;
        let a = flat(amplitude, "amplitude")?;
        let w = flat(omega, "omega")?;
        let p = flat(phase, "phase")?;
        guard(|| {
            Ok(Self {
                inner: control::Reference::sinusoid(o, a, w, p).map_err(param_err)?,
            })
        })
    }
    /// Knots `times (m,)`, `values (m, n)` (row-major).
    #[staticmethod]
    fn piecewise_linear(times: &Bound<'_, PyAny>, values: &Bound<'_, PyAny>) -> PyResult<Self> {
        let (t, v) = (flat(times, "times")?, flat(values, "values")?);
        guard(|| {
            Ok(Self {
                inner: control::Reference::piecewise_linear(t, v).map_err(param_err)?,
            })
        })
    }
    /// `base` convolved with `shaper`.
    #[staticmethod]
    fn shaped(base: &PyReference, shaper: &PyShaper) -> Self {
        Self {
            inner: control::Reference::shaped(base.inner.clone(), shaper.inner.clone()),
        }
    }
    #[getter]
    fn n(&self) -> usize {
        self.inner.n()
    }
    /// `(q_r, qd_r, qdd_r)` at the times `t` `(T,)`: three arrays `(T, n)`.
    #[allow(clippy::type_complexity)]
    fn eval<'py>(
        &self,
        py: Python<'py>,
        t: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let ts = flat(t, "t")?;
        let n = self.inner.n();
        let (mut q, mut qd, mut qdd) = (
            vec![0.0; ts.len() * n],
            vec![0.0; ts.len() * n],
            vec![0.0; ts.len() * n],
        );
        for (i, &ti) in ts.iter().enumerate() {
            let s = i * n..(i + 1) * n;
            self.inner
                .eval(ti, &mut q[s.clone()], &mut qd[s.clone()], &mut qdd[s]);
        }
        let shape = [ts.len(), n];
        Ok((
            PyArray1::from_vec(py, q).reshape(shape)?.into_any(),
            PyArray1::from_vec(py, qd).reshape(shape)?.into_any(),
            PyArray1::from_vec(py, qdd).reshape(shape)?.into_any(),
        ))
    }
    fn __repr__(&self) -> String {
        format!("<flexarm native reference: n={}>", self.inner.n())
    }
}

/// An input shaper: impulses `(A_i, t_i)`.
#[pyclass(frozen, name = "Shaper", module = "flexarm._flexpy")]
#[derive(Clone)]
pub struct PyShaper {
    pub inner: Shaper,
}

#[pymethods]
impl PyShaper {
    /// A custom train: equal lengths, times non-negative and non-decreasing, sum A = 1.
    #[new]
    fn new(amplitudes: &Bound<'_, PyAny>, times: &Bound<'_, PyAny>) -> PyResult<Self> {
        let (a, t) = (flat(amplitudes, "amplitudes")?, flat(times, "times")?);
        guard(|| {
            Ok(Self {
                inner: Shaper::new(a, t).map_err(param_err)?,
            })
        })
    }
    /// Zero-vibration shaper for a mode `omega_n` (rad/s), damping ratio `zeta` in [0, 1).
    #[staticmethod]
    fn zv(omega_n: f64, zeta: f64) -> PyResult<Self> {
        guard(|| {
            Ok(Self {
                inner: Shaper::zv(omega_n, zeta).map_err(param_err)?,
            })
        })
    }
    /// Zero-vibration-derivative shaper.
    #[staticmethod]
    fn zvd(omega_n: f64, zeta: f64) -> PyResult<Self> {
        guard(|| {
            Ok(Self {
                inner: Shaper::zvd(omega_n, zeta).map_err(param_err)?,
            })
        })
    }
    #[getter]
    fn amplitudes<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.inner.amplitudes())
    }
    #[getter]
    fn times<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.inner.times())
    }
    #[getter]
    fn duration(&self) -> f64 {
        self.inner.duration()
    }
    /// Residual vibration `V` of a mode `(omega, zeta)` (Singer & Seering).
    fn residual_vibration(&self, omega: f64, zeta: f64) -> f64 {
        self.inner.residual_vibration(omega, zeta)
    }
    /// `V(ratio * omega_n)` for each ratio `(K,)`.
    fn sensitivity<'py>(
        &self,
        py: Python<'py>,
        omega_n: f64,
        zeta: f64,
        ratios: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let r = flat(ratios, "ratios")?;
        Ok(PyArray1::from_vec(
            py,
            self.inner.sensitivity(omega_n, zeta, &r),
        ))
    }
    fn __repr__(&self) -> String {
        format!(
            "<flexarm native shaper: {} impulses over {:.6} s>",
            self.inner.times().len(),
            self.inner.duration()
        )
    }
}

/// Where a `Switching` controller hands over.
#[pyclass(frozen, name = "SwitchCondition", module = "flexarm._flexpy")]
#[derive(Clone)]
pub struct PySwitchCondition {
    pub inner: SwitchCondition,
}

#[pymethods]
impl PySwitchCondition {
    /// `sum ((x - center) / scale)^2 <= 1`, errors wrapped where `wrap`.
    #[staticmethod]
    fn ball(
        center: &Bound<'_, PyAny>,
        scale: &Bound<'_, PyAny>,
        wrap: Vec<bool>,
    ) -> PyResult<Self> {
        let (c, s) = (flat(center, "center")?, flat(scale, "scale")?);
        guard(|| {
            Ok(Self {
                inner: SwitchCondition::ball(c, s, wrap).map_err(param_err)?,
            })
        })
    }
    /// `e' P e <= level`, `P (nx, nx)`.
    #[staticmethod]
    #[pyo3(name = "quadratic")]
    fn quadratic_(
        center: &Bound<'_, PyAny>,
        p: &Bound<'_, PyAny>,
        wrap: Vec<bool>,
        level: f64,
    ) -> PyResult<Self> {
        let (c, pm) = (flat(center, "center")?, flat(p, "P")?);
        guard(|| {
            Ok(Self {
                inner: SwitchCondition::quadratic(c, pm, wrap, level).map_err(param_err)?,
            })
        })
    }
    /// Whether each state `x (nx,)` or `(N, nx)` is inside the region.
    fn holds<'py>(&self, py: Python<'py>, x: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let nx = match &self.inner {
            SwitchCondition::Ball { center, .. } | SwitchCondition::Quadratic { center, .. } => {
                center.len()
            }
        };
        let (data, shape) = flat_f64(x, "x")?;
        if shape.last() != Some(&nx) || shape.len() > 2 {
            return Err(value_error(format!(
                "x must have shape ({nx},) or (N, {nx}), got {shape:?}"
            )));
        }
        let v: Vec<bool> = data
            .chunks_exact(nx)
            .map(|xi| self.inner.holds(xi))
            .collect();
        if shape.len() == 1 {
            Ok(pyo3::types::PyBool::new(py, v[0]).to_owned().into_any())
        } else {
            Ok(PyArray1::from_vec(py, v).into_any())
        }
    }
}

/// The target energy `E_d` (J) of an energy swing-up at `q_top` on `model`.
#[pyfunction]
pub fn swing_up_target_energy(model: &Model, q_top: Vec<f64>) -> PyResult<f64> {
    guard(|| {
        dispatch!(&*model.inner, m => Ok(
            EnergySwingUp::new(m.clone(), &q_top, 0.0, 0.0, 0.0, 1.0)
                .map_err(param_err)?
                .desired_energy()
        ))
    })
}
