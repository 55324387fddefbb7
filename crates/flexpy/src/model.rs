//! The native model object. One Python class, `Model`, wraps every Rust model through the
//! [`AnyModel`] enum, so methods are written once (the `dispatch!` macro monomorphises them per
//! model type) and a rollout runs fully monomorphised code for the model it is given.

use crate::convert::{flat_f64, to_array1, to_array2, vector};
use crate::errors::value_error;
use crate::errors::{guard, model_err, param_err};
use crate::spec;
use flexcore::beam::ModalData;
use flexcore::error::require_non_negative;
use flexcore::linearize::{output_jacobian, state_jacobians};
use flexcore::model::chain_link::LinkBody;
use flexcore::model::flexible_joint::FlexibleJointArm;
use flexcore::model::flexible_link::FlexibleLink;
use flexcore::model::planar_chain::PlanarChain;
use flexcore::model::two_link::TwoLinkArm;
use flexcore::rollout::{OutputName, Quantity};
use flexcore::schema::Params;
use flexcore::ParamError;
use flexcore::{Mechanism, OutputKind};
use nalgebra::DMatrix;
use numpy::{PyArray1, PyArray2, PyArray3, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::sync::Arc;

/// Every model the engine can run.
// Always held in an `Arc` and built once per model, so the size difference costs nothing;
// boxing the large variants would add an indirection to every dispatched call.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum AnyModel {
    TwoLink(TwoLinkArm),
    FlexibleLink(FlexibleLink),
    PlanarChain(PlanarChain),
    FlexibleJointArm(FlexibleJointArm),
}

/// `dispatch!(model, m => body)` evaluates `body` with `m: &ConcreteModel`.
#[macro_export]
macro_rules! dispatch {
    ($any:expr, $m:ident => $body:expr) => {
        match $any {
            $crate::model::AnyModel::TwoLink($m) => $body,
            $crate::model::AnyModel::FlexibleLink($m) => $body,
            $crate::model::AnyModel::PlanarChain($m) => $body,
            $crate::model::AnyModel::FlexibleJointArm($m) => $body,
        }
    };
}

impl AnyModel {
    pub fn kind(&self) -> &'static str {
        match self {
            AnyModel::TwoLink(_) => "two_link",
            AnyModel::FlexibleLink(_) => "flexible_link",
            AnyModel::PlanarChain(_) => "planar_chain",
            AnyModel::FlexibleJointArm(_) => "flexible_joint_arm",
        }
    }

    /// Modal data of every link (`None` for a rigid link), or `None` for models without links
    /// described by modes.
    fn modal_links(&self) -> Option<Vec<Option<&ModalData>>> {
        match self {
            AnyModel::FlexibleLink(m) => Some(vec![Some(m.modal())]),
            AnyModel::PlanarChain(c) => Some(
                c.links()
                    .iter()
                    .map(|l| match &l.body {
                        LinkBody::Flexible(m) => Some(&**m),
                        LinkBody::Rigid { .. } => None,
                    })
                    .collect(),
            ),
            AnyModel::TwoLink(_) | AnyModel::FlexibleJointArm(_) => None,
        }
    }
    pub fn nq(&self) -> usize {
        dispatch!(self, m => m.nq())
    }
    pub fn nu(&self) -> usize {
        dispatch!(self, m => m.nu())
    }
    pub fn n_joints(&self) -> usize {
        dispatch!(self, m => m.n_joints())
    }
}

/// Parses a model output name (`joint`, `tip_position`, `tip_angle`, `reflected_tip`,
/// `point:<alpha>`) with the engine's one parser (`flexcore::rollout::OutputName`); `energy`
/// is a recorded quantity, not a model output (`Model.energy` gives it).
pub fn parse_output(name: &str) -> PyResult<OutputKind> {
    let parsed = OutputName::parse("output", name).map_err(param_err)?;
    match (parsed.quantity, parsed.index) {
        (Quantity::Model(kind), None) => Ok(kind),
        (Quantity::Energy, _) => Err(value_error(format!(
            "output = {name:?} is not a model output: the energy is `energy(x)` (a rollout \
             records it with outputs=[\"energy\"])"
        ))),
        (_, Some(_)) => Err(value_error(format!(
            "output = {name:?}: give the base name here (the component is picked by the caller)"
        ))),
    }
}

/// `(A, B)` as numpy arrays.
type MatrixPair<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>);

/// `(A (N, nx, nx), B (N, nx, nu))` as numpy arrays.
type MatrixPairs<'py> = (Bound<'py, PyArray3<f64>>, Bound<'py, PyArray3<f64>>);

/// `ValueError` naming the first non-finite entry, in the words of Python's checks
/// (`x[2] = nan is not finite`, `x[0, 1] = inf is not finite`).
fn require_finite(values: &[f64], name: &str, width: Option<usize>) -> PyResult<()> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(i) => {
            let v = values[i];
            let shown = if v.is_nan() {
                "nan".to_string()
            } else {
                v.to_string()
            };
            let index = match width {
                Some(w) => format!("{}, {}", i / w, i % w),
                None => i.to_string(),
            };
            Err(value_error(format!(
                "{name}[{index}] = {shown} is not finite"
            )))
        }
    }
}

/// A finite float64 vector of length `n` named `name`. A float64 C-contiguous, aligned numpy
/// array is read in place (no conversion through numpy); anything else (strided, unaligned,
/// other dtypes, lists) numpy copies first.
fn finite_vector(obj: &Bound<'_, PyAny>, name: &str, n: usize) -> PyResult<Vec<f64>> {
    let fast = obj
        .cast::<PyArray1<f64>>()
        .ok()
        .filter(|a| a.len() == n)
        .and_then(|a| a.readonly().as_slice().ok().map(<[f64]>::to_vec));
    let v = match fast {
        Some(v) => v,
        None => vector(obj, name, n)?,
    };
    require_finite(&v, name, None)?;
    Ok(v)
}

/// Finite rows `(N, width)` named `name` (`N >= 1`) as a flat vector, and `N`.
fn finite_rows(obj: &Bound<'_, PyAny>, name: &str, width: usize) -> PyResult<(Vec<f64>, usize)> {
    let (data, shape) = flat_f64(obj, name)?;
    if shape.len() != 2 || shape[1] != width || shape[0] == 0 {
        return Err(value_error(format!(
            "{name} must have shape (N >= 1, {width}), got {shape:?}"
        )));
    }
    require_finite(&data, name, Some(width))?;
    Ok((data, shape[0]))
}

/// Finite rows `x (N, nx)` and `u (N, nu)` with one `u` row per state, and `N`.
fn finite_row_pairs(
    x: &Bound<'_, PyAny>,
    u: &Bound<'_, PyAny>,
    nx: usize,
    nu: usize,
) -> PyResult<(Vec<f64>, Vec<f64>, usize)> {
    let (x, n) = finite_rows(x, "x", nx)?;
    let (u, nu_rows) = finite_rows(u, "u", nu)?;
    if nu_rows != n {
        return Err(value_error(format!(
            "u must have shape ({n}, {nu}) (one row per state), got ({nu_rows}, {nu})"
        )));
    }
    Ok((x, u, n))
}

/// Row-major copy of an `(r, c)` matrix into `out` (as `to_array2` lays it out).
fn write_row_major(m: &DMatrix<f64>, out: &mut [f64]) {
    let (r, c) = m.shape();
    for i in 0..r {
        for j in 0..c {
            out[i * c + j] = m[(i, j)];
        }
    }
}

/// A native model (immutable, shareable across threads).
#[pyclass(frozen, module = "flexarm._flexpy")]
pub struct Model {
    pub inner: Arc<AnyModel>,
    /// The kind it was built as (`"acrobot"` for a two-link arm built as one).
    pub kind: &'static str,
    /// Every parameter, resolved: `build_model(kind, parameters())` rebuilds it bit for bit.
    pub params: Arc<Params>,
}

#[pymethods]
impl Model {
    /// The kind it was built as (`"acrobot"`, `"two_link"`, `"flexible_link"`, ...).
    #[getter]
    fn kind(&self) -> &'static str {
        self.kind
    }
    /// The engine's model type (`"two_link"` for acrobots and pendubots too): models of one
    /// family can share a batch.
    #[getter]
    fn family(&self) -> &'static str {
        self.inner.kind()
    }

    /// Every parameter, resolved (a dict in schema order).
    fn parameters<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        spec::params_to_dict(py, &self.params)
    }
    #[getter]
    fn nq(&self) -> usize {
        self.inner.nq()
    }
    #[getter]
    fn nu(&self) -> usize {
        self.inner.nu()
    }
    #[getter]
    fn nx(&self) -> usize {
        2 * self.inner.nq()
    }
    #[getter]
    fn n_joints(&self) -> usize {
        self.inner.n_joints()
    }

    /// Mass matrix `M(q)`, shape `(nq, nq)`.
    fn mass_matrix<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let nq = self.inner.nq();
        let q = finite_vector(q, "q", nq)?;
        guard(|| PyArray1::from_vec(py, self.mass_matrix_rows(&q, 1)).reshape([nq, nq]))
    }

    /// Bias `h(q, qdot)`, shape `(nq,)`.
    fn bias<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let nq = self.inner.nq();
        let (q, qd) = (finite_vector(q, "q", nq)?, finite_vector(qd, "qd", nq)?);
        guard(|| Ok(to_array1(py, self.bias_rows(&q, &qd, 1))))
    }

    /// Input matrix `B(q)`, shape `(nq, nu)`.
    fn input_matrix<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (nq, nu) = (self.inner.nq(), self.inner.nu());
        let q = finite_vector(q, "q", nq)?;
        guard(|| PyArray1::from_vec(py, self.input_matrix_rows(&q, 1)).reshape([nq, nu]))
    }

    /// `xdot = f(x, u)`, shape `(nx,)`.
    fn forward_dynamics<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        u: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (x, u) = (
            finite_vector(x, "x", 2 * self.inner.nq())?,
            finite_vector(u, "u", self.inner.nu())?,
        );
        guard(|| Ok(to_array1(py, self.forward_dynamics_rows(&x, &u, 1)?)))
    }

    /// `(kinetic, potential)` energy (J) at `x`.
    fn energy(&self, x: &Bound<'_, PyAny>) -> PyResult<(f64, f64)> {
        let x = finite_vector(x, "x", 2 * self.inner.nq())?;
        guard(|| {
            let e = self.energy_rows(&x, 1);
            Ok((e[0], e[1]))
        })
    }

    /// Power lost to friction and structural damping at `x` (W).
    fn dissipated_power(&self, x: &Bound<'_, PyAny>) -> PyResult<f64> {
        let nq = self.inner.nq();
        let x = vector(x, "x", 2 * nq)?;
        guard(|| {
            Ok(
                dispatch!(&*self.inner, m => { let mut d = m.make_data::<f64>(); m.dissipated_power(&mut d, &x[..nq], &x[nq..]) }),
            )
        })
    }

    /// Output `name` at `x`.
    fn output<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        name: &str,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let kind = parse_output(name)?;
        let x = finite_vector(x, "x", 2 * self.inner.nq())?;
        let ny = self.output_len(kind, name)?;
        guard(|| Ok(to_array1(py, self.output_rows(kind, ny, &x, 1))))
    }

    /// Exact `(A (nx, nx), B (nx, nu))` of `xdot = f(x, u)` at `(x, u)` (dual numbers).
    fn linearization<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        u: &Bound<'py, PyAny>,
    ) -> PyResult<MatrixPair<'py>> {
        let (nx, nu) = (2 * self.inner.nq(), self.inner.nu());
        let (x, u) = (finite_vector(x, "x", nx)?, finite_vector(u, "u", nu)?);
        guard(|| {
            let (a, b) = self.linearization_rows(&x, &u, 1)?;
            Ok((
                PyArray1::from_vec(py, a).reshape([nx, nx])?,
                PyArray1::from_vec(py, b).reshape([nx, nu])?,
            ))
        })
    }

    /// Exact output Jacobian `C (ny, nx)` at `x`.
    fn output_jacobian<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        name: &str,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let kind = parse_output(name)?;
        let x = finite_vector(x, "x", 2 * self.inner.nq())?;
        guard(|| {
            let c =
                dispatch!(&*self.inner, m => output_jacobian(m, kind, &x)).ok_or_else(|| {
                    value_error(format!(
                        "this {} model has no output {name:?}",
                        self.inner.kind()
                    ))
                })?;
            to_array2(py, &c)
        })
    }

    /// `forward_dynamics` of every row: `x (N, nx)`, `u (N, nu)` -> `(N, nx)`; the same bits
    /// as `N` single calls, one workspace for all rows.
    fn forward_dynamics_batch<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        u: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (nx, nu) = (2 * self.inner.nq(), self.inner.nu());
        let (x, u, n) = finite_row_pairs(x, u, nx, nu)?;
        guard(|| PyArray1::from_vec(py, self.forward_dynamics_rows(&x, &u, n)?).reshape([n, nx]))
    }

    /// `mass_matrix` of every row of `q (N, nq)` -> `(N, nq, nq)`.
    fn mass_matrix_batch<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let nq = self.inner.nq();
        let (q, n) = finite_rows(q, "q", nq)?;
        guard(|| PyArray1::from_vec(py, self.mass_matrix_rows(&q, n)).reshape([n, nq, nq]))
    }

    /// `input_matrix` of every row of `q (N, nq)` -> `(N, nq, nu)`.
    fn input_matrix_batch<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let (nq, nu) = (self.inner.nq(), self.inner.nu());
        let (q, n) = finite_rows(q, "q", nq)?;
        guard(|| PyArray1::from_vec(py, self.input_matrix_rows(&q, n)).reshape([n, nq, nu]))
    }

    /// `bias` of every row: `q (N, nq)`, `qd (N, nq)` -> `(N, nq)`.
    fn bias_batch<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let nq = self.inner.nq();
        let (q, n) = finite_rows(q, "q", nq)?;
        let (qd, n_qd) = finite_rows(qd, "qd", nq)?;
        if n_qd != n {
            return Err(value_error(format!(
                "qd must have shape ({n}, {nq}) (as q), got ({n_qd}, {nq})"
            )));
        }
        guard(|| PyArray1::from_vec(py, self.bias_rows(&q, &qd, n)).reshape([n, nq]))
    }

    /// `energy` of every row of `x (N, nx)` -> `(N, 2)` (kinetic, potential; J).
    fn energy_batch<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (x, n) = finite_rows(x, "x", 2 * self.inner.nq())?;
        guard(|| PyArray1::from_vec(py, self.energy_rows(&x, n)).reshape([n, 2]))
    }

    /// Output `name` of every row of `x (N, nx)` -> `(N, ny)`.
    fn output_batch<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        name: &str,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let kind = parse_output(name)?;
        let (x, n) = finite_rows(x, "x", 2 * self.inner.nq())?;
        let ny = self.output_len(kind, name)?;
        guard(|| PyArray1::from_vec(py, self.output_rows(kind, ny, &x, n)).reshape([n, ny]))
    }

    /// `linearization` of every row: `x (N, nx)`, `u (N, nu)` -> `(A (N, nx, nx), B (N, nx,
    /// nu))`.
    fn linearization_batch<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        u: &Bound<'py, PyAny>,
    ) -> PyResult<MatrixPairs<'py>> {
        let (nx, nu) = (2 * self.inner.nq(), self.inner.nu());
        let (x, u, n) = finite_row_pairs(x, u, nx, nu)?;
        guard(|| {
            let (a, b) = self.linearization_rows(&x, &u, n)?;
            Ok((
                PyArray1::from_vec(py, a).reshape([n, nx, nx])?,
                PyArray1::from_vec(py, b).reshape([n, nx, nu])?,
            ))
        })
    }

    /// Points of every deformed link in the base frame, `(n_links, k, 2)` (m), `k >= 2` per
    /// link equally spaced from joint to tip; `q` is `(nq,)`.
    fn deformed_shape<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        k: usize,
    ) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let q = vector(q, "q", self.inner.nq())?;
        if k < 2 {
            return Err(value_error(format!(
                "k = {k} is invalid: expected an integer >= 2 (points per link)"
            )));
        }
        guard(|| {
            let links: Vec<Vec<[f64; 2]>> = match &*self.inner {
                AnyModel::FlexibleLink(m) => vec![m.deformed_shape(&q, k)],
                AnyModel::PlanarChain(c) => c.deformed_shape(&q, k),
                AnyModel::FlexibleJointArm(a) => {
                    a.chain().deformed_shape(&q[..a.chain().n_links()], k)
                }
                AnyModel::TwoLink(_) => {
                    return Err(value_error(
                        "this two_link model has no deformed shape (it has no link geometry \
                         beyond l1, l2; build a PlanarChain of rigid links for one)",
                    ))
                }
            };
            let n = links.len();
            let flat: Vec<f64> = links.iter().flatten().flatten().copied().collect();
            PyArray1::from_vec(py, flat).reshape([n, k, 2])
        })
    }

    /// Per link (in order): a dict with `n_modes`, `length` (m), `frequencies` (rad/s, of the
    /// eigenproblem the shapes come from), `tip_deflection`, `tip_slope` (1/m),
    /// `damping_ratio`; rigid links have `n_modes = 0` and empty arrays.
    fn modal_info<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let links = self.inner.modal_links().ok_or_else(|| {
            value_error(format!(
                "this {} model has no modal data (no flexible links)",
                self.inner.kind()
            ))
        })?;
        let out = PyList::empty(py);
        for m in links {
            let d = PyDict::new(py);
            match m {
                Some(m) => {
                    d.set_item("n_modes", m.n_modes())?;
                    d.set_item("length", m.length())?;
                    d.set_item("frequencies", to_array1(py, m.frequencies().to_vec()))?;
                    d.set_item("tip_deflection", to_array1(py, m.tip_deflection().to_vec()))?;
                    d.set_item("tip_slope", to_array1(py, m.tip_slope().to_vec()))?;
                    d.set_item("damping_ratio", to_array1(py, m.damping_ratio().to_vec()))?;
                }
                None => {
                    d.set_item("n_modes", 0)?;
                    d.set_item("length", py.None())?;
                    for key in [
                        "frequencies",
                        "tip_deflection",
                        "tip_slope",
                        "damping_ratio",
                    ] {
                        d.set_item(key, to_array1(py, vec![]))?;
                    }
                }
            }
            out.append(d)?;
        }
        Ok(out)
    }

    /// The complete modal description of link `link` (the `ModalParts` fields).
    fn modal_parts<'py>(&self, py: Python<'py>, link: usize) -> PyResult<Bound<'py, PyDict>> {
        let links = self.inner.modal_links().ok_or_else(|| {
            value_error(format!(
                "this {} model has no modal data (no flexible links)",
                self.inner.kind()
            ))
        })?;
        match links.get(link) {
            Some(Some(m)) => spec::parts_dict(py, m),
            Some(None) => Err(value_error(format!(
                "link = {link} is a rigid link (no modal data)"
            ))),
            None => Err(value_error(format!(
                "link = {link} is out of range ({} links)",
                links.len()
            ))),
        }
    }

    fn __repr__(&self) -> String {
        format!(
            "<flexarm native {} model: nq={}, nu={}>",
            self.inner.kind(),
            self.inner.nq(),
            self.inner.nu()
        )
    }
}

/// The row loops behind the single and batched queries: `n` rows of flat row-major inputs in,
/// `n` row-major results out, one workspace for all rows (a single call is `n = 1`, so both
/// give the same bits).
impl Model {
    fn mass_matrix_rows(&self, q: &[f64], n: usize) -> Vec<f64> {
        let nq = self.inner.nq();
        let mut mass = DMatrix::zeros(nq, nq);
        dispatch!(&*self.inner, m => {
            let mut d = m.make_data::<f64>();
            map_rows(&[(q, nq)], n, nq * nq, |r, out| {
                m.mass_matrix(&mut d, r[0], &mut mass);
                write_row_major(&mass, out);
            })
        })
    }

    fn input_matrix_rows(&self, q: &[f64], n: usize) -> Vec<f64> {
        let (nq, nu) = (self.inner.nq(), self.inner.nu());
        let mut b = DMatrix::zeros(nq, nu);
        dispatch!(&*self.inner, m => {
            let mut d = m.make_data::<f64>();
            map_rows(&[(q, nq)], n, nq * nu, |r, out| {
                m.input_matrix(&mut d, r[0], &mut b);
                write_row_major(&b, out);
            })
        })
    }

    fn bias_rows(&self, q: &[f64], qd: &[f64], n: usize) -> Vec<f64> {
        let nq = self.inner.nq();
        dispatch!(&*self.inner, m => {
            let mut d = m.make_data::<f64>();
            map_rows(&[(q, nq), (qd, nq)], n, nq, |r, out| {
                m.bias(&mut d, r[0], r[1], out);
            })
        })
    }

    fn forward_dynamics_rows(&self, x: &[f64], u: &[f64], n: usize) -> PyResult<Vec<f64>> {
        let (nx, nu) = (2 * self.inner.nq(), self.inner.nu());
        let mut failed = None;
        let out = dispatch!(&*self.inner, m => {
            let mut d = m.make_data::<f64>();
            map_rows(&[(x, nx), (u, nu)], n, nx, |r, out| {
                if failed.is_none() {
                    failed = m.state_derivative(&mut d, r[0], r[1], out).err();
                }
            })
        });
        failed.map_or(Ok(out), |e| Err(model_err(e)))
    }

    /// `(kinetic, potential)` per row.
    fn energy_rows(&self, x: &[f64], n: usize) -> Vec<f64> {
        let nq = self.inner.nq();
        dispatch!(&*self.inner, m => {
            let mut d = m.make_data::<f64>();
            map_rows(&[(x, 2 * nq)], n, 2, |r, out| {
                let e = m.energy(&mut d, &r[0][..nq], &r[0][nq..]);
                out.copy_from_slice(&[e.kinetic, e.potential]);
            })
        })
    }

    /// The size of output `kind` (`name` as the user wrote it), or an error naming it.
    fn output_len(&self, kind: OutputKind, name: &str) -> PyResult<usize> {
        dispatch!(&*self.inner, m => m.output_len(kind)).ok_or_else(|| {
            value_error(format!(
                "this {} model has no output {name:?}",
                self.inner.kind()
            ))
        })
    }

    fn output_rows(&self, kind: OutputKind, ny: usize, x: &[f64], n: usize) -> Vec<f64> {
        let nq = self.inner.nq();
        dispatch!(&*self.inner, m => {
            let mut d = m.make_data::<f64>();
            map_rows(&[(x, 2 * nq)], n, ny, |r, out| {
                m.output(&mut d, kind, &r[0][..nq], out);
            })
        })
    }

    /// `(A (n, nx, nx), B (n, nx, nu))` row-major.
    fn linearization_rows(&self, x: &[f64], u: &[f64], n: usize) -> PyResult<(Vec<f64>, Vec<f64>)> {
        let (nx, nu) = (2 * self.inner.nq(), self.inner.nu());
        let mut failed = None;
        // A and B of a row side by side in one output row, split below.
        let ab = dispatch!(&*self.inner, m => {
            map_rows(&[(x, nx), (u, nu)], n, nx * (nx + nu), |r, out| {
                if failed.is_some() {
                    return;
                }
                match state_jacobians(m, r[0], r[1]) {
                    Ok((a, b)) => {
                        let (oa, ob) = out.split_at_mut(nx * nx);
                        write_row_major(&a, oa);
                        write_row_major(&b, ob);
                    }
                    Err(e) => failed = Some(e),
                }
            })
        });
        if let Some(e) = failed {
            return Err(model_err(e));
        }
        let (mut a, mut b) = (
            Vec::with_capacity(n * nx * nx),
            Vec::with_capacity(n * nx * nu),
        );
        for row in ab.chunks_exact(nx * (nx + nu)) {
            a.extend_from_slice(&row[..nx * nx]);
            b.extend_from_slice(&row[nx * nx..]);
        }
        Ok((a, b))
    }
}

/// `eval(rows, out)` for each of the `n` rows: `rows[j]` is row `i` of `inputs[j]` (a flat
/// row-major array of rows `width_j` wide), `out` row `i` of the result (`width` wide).
fn map_rows(
    inputs: &[(&[f64], usize)],
    n: usize,
    width: usize,
    mut eval: impl FnMut(&[&[f64]], &mut [f64]),
) -> Vec<f64> {
    let mut out = vec![0.0; n * width];
    let mut rows: Vec<&[f64]> = Vec::with_capacity(inputs.len());
    for i in 0..n {
        rows.clear();
        rows.extend(inputs.iter().map(|(data, w)| &data[i * w..(i + 1) * w]));
        eval(&rows, &mut out[i * width..(i + 1) * width]);
    }
    out
}

/// The model kinds `build_model` knows (`flexcore::model::SCHEMAS`).
#[pyfunction]
pub fn model_kinds() -> Vec<&'static str> {
    flexcore::model::SCHEMAS.iter().map(|s| s.kind).collect()
}

/// The parameter schema of model `kind` as a JSON-like dict (see the stub).
#[pyfunction]
pub fn schema<'py>(py: Python<'py>, kind: &str) -> PyResult<Bound<'py, PyDict>> {
    let s = flexcore::model::schema(kind).map_err(param_err)?;
    spec::schema_to_dict(py, s)
}

/// The complete parameter dict of preset `name` of model `kind`.
#[pyfunction]
pub fn preset<'py>(py: Python<'py>, kind: &str, name: &str) -> PyResult<Bound<'py, PyDict>> {
    guard(|| {
        let p = flexcore::model::preset(kind, name).map_err(param_err)?;
        spec::params_to_dict(py, &p)
    })
}

/// The Rust model of a kind from its resolved parameters.
fn build(kind: &str, p: &Params) -> Result<AnyModel, ParamError> {
    Ok(match kind {
        "two_link" | "acrobot" | "pendubot" => AnyModel::TwoLink(TwoLinkArm::from_params(p)?),
        "flexible_link" => AnyModel::FlexibleLink(FlexibleLink::from_params(p)?),
        "planar_chain" => AnyModel::PlanarChain(PlanarChain::from_params(p)?),
        "flexible_joint_arm" => AnyModel::FlexibleJointArm(FlexibleJointArm::from_params(p)?),
        other => {
            return Err(flexcore::model::schema(other).err().unwrap_or_else(|| {
                ParamError::new("kind", format!("{other:?}"), "a kind with a builder")
            }))
        }
    })
}

/// Builds model `kind` from a parameter dict: missing parameters take the schema's defaults,
/// unknown ones are errors (with a did-you-mean), every value is checked in Rust.
#[pyfunction]
pub fn build_model(kind: &str, params: &Bound<'_, PyAny>) -> PyResult<Model> {
    guard(|| {
        let schema = flexcore::model::schema(kind).map_err(param_err)?;
        let given = spec::params_from_dict(params, schema, "")?;
        let resolved = schema.resolve(&given, "").map_err(param_err)?;
        let model = build(schema.kind, &resolved).map_err(param_err)?;
        Ok(Model {
            inner: Arc::new(model),
            kind: schema.kind,
            params: Arc::new(resolved),
        })
    })
}

/// The `ModalParts` fields (dict of floats and arrays) of a modal description, e.g. a uniform
/// beam, for inspection or as the start of a modified explicit description.
#[pyfunction]
#[pyo3(signature = (modal, *, tip_mass=0.0, tip_inertia=0.0))]
pub fn modal_parts<'py>(
    py: Python<'py>,
    modal: &Bound<'py, PyAny>,
    tip_mass: f64,
    tip_inertia: f64,
) -> PyResult<Bound<'py, PyDict>> {
    guard(|| {
        require_non_negative("tip_mass", tip_mass).map_err(param_err)?;
        require_non_negative("tip_inertia", tip_inertia).map_err(param_err)?;
        let m = spec::modal_data(modal, "", tip_mass, tip_inertia)?;
        spec::parts_dict(py, &m)
    })
}
