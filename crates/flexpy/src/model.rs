//! The native model object. One Python class, `Model`, wraps every Rust model through the
//! [`AnyModel`] enum, so methods are written once (the `dispatch!` macro monomorphises them per
//! model type) and a rollout runs fully monomorphised code for the model it is given.

use crate::convert::{flat_f64, to_array1, to_array2, vector};
use crate::errors::{guard, model_err, param_err};
use crate::errors::{internal_error, value_error};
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
use numpy::ndarray::{Dimension, IntoDimension};
use numpy::{PyArray, PyArray1, PyArray2, PyArray3, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::any::Any;
use std::sync::{Arc, Mutex};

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
    /// `2 nq + n_extra` (the two-link arm's motor currents with inductance).
    pub fn nx(&self) -> usize {
        dispatch!(self, m => m.nx())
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

/// Entries a [`SmallRow`] holds without a heap allocation (every two-link argument, and the
/// flexible link's with up to 7 modes).
const INLINE_ROW: usize = 16;

/// A short vector argument copied out of its array: on the stack up to [`INLINE_ROW`]
/// entries (a single query then allocates nothing for its arguments), on the heap beyond.
struct SmallRow {
    inline: [f64; INLINE_ROW],
    heap: Vec<f64>,
    len: usize,
}

impl SmallRow {
    fn new(values: &[f64]) -> Self {
        let mut row = Self {
            inline: [0.0; INLINE_ROW],
            heap: Vec::new(),
            len: values.len(),
        };
        match row.inline.get_mut(..values.len()) {
            Some(dst) => dst.copy_from_slice(values),
            None => row.heap = values.to_vec(),
        }
        row
    }
}

impl std::ops::Deref for SmallRow {
    type Target = [f64];
    fn deref(&self) -> &[f64] {
        if self.len <= INLINE_ROW {
            &self.inline[..self.len]
        } else {
            &self.heap
        }
    }
}

/// A finite float64 vector of length `n` named `name`. A float64 C-contiguous, aligned numpy
/// array is read in place (no conversion through numpy); anything else (strided, unaligned,
/// other dtypes, lists) numpy copies first.
fn finite_vector(obj: &Bound<'_, PyAny>, name: &str, n: usize) -> PyResult<SmallRow> {
    let fast = obj
        .cast::<PyArray1<f64>>()
        .ok()
        .filter(|a| a.len() == n)
        .and_then(|a| a.readonly().as_slice().ok().map(SmallRow::new));
    let v = match fast {
        Some(v) => v,
        None => SmallRow::new(&vector(obj, name, n)?),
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
    /// The workspace of the single and batched queries (a `Scratch` of the model's type),
    /// made at the first query: a query allocates no workspace.
    scratch: Mutex<Option<Box<dyn Any + Send>>>,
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
        self.inner.nx()
    }

    /// The labels of the states after `[q, qdot]` (`["i2"]`: the elbow motor's current, A,
    /// with winding inductance); empty for most models.
    fn extra_state_names(&self) -> Vec<String> {
        let n = dispatch!(&*self.inner, m => m.n_extra());
        (0..n)
            .map(|k| dispatch!(&*self.inner, m => m.extra_state_name(k)))
            .collect()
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
        let q = self.state_vector(q, "q", nq)?;
        guard(|| {
            new_array(py, [nq, nq], |out| {
                self.mass_matrix_rows(&q, 1, out);
                Ok(())
            })
        })
    }

    /// Bias `h(q, qdot)`, shape `(nq,)`.
    fn bias<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let nq = self.inner.nq();
        let (q, qd) = (self.state_vector(q, "q", nq)?, finite_vector(qd, "qd", nq)?);
        guard(|| {
            new_array(py, [nq], |out| {
                self.bias_rows(&q, &qd, 1, out);
                Ok(())
            })
        })
    }

    /// Input matrix `B(q)`, shape `(nq, nu)`.
    fn input_matrix<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (nq, nu) = (self.inner.nq(), self.inner.nu());
        let q = self.state_vector(q, "q", nq)?;
        guard(|| {
            new_array(py, [nq, nu], |out| {
                self.input_matrix_rows(&q, 1, out);
                Ok(())
            })
        })
    }

    /// `xdot = f(x, u)`, shape `(nx,)`.
    fn forward_dynamics<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        u: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let nx = self.inner.nx();
        let (x, u) = (
            self.state_vector(x, "x", nx)?,
            finite_vector(u, "u", self.inner.nu())?,
        );
        guard(|| new_array(py, [nx], |out| self.forward_dynamics_rows(&x, &u, 1, out)))
    }

    /// `(kinetic, potential)` energy (J) at `x`.
    fn energy(&self, x: &Bound<'_, PyAny>) -> PyResult<(f64, f64)> {
        let x = self.state_vector(x, "x", self.inner.nx())?;
        guard(|| {
            let mut e = [0.0; 2];
            self.energy_rows(&x, 1, &mut e);
            Ok((e[0], e[1]))
        })
    }

    /// Power lost to friction, structural damping and winding resistance at `x` (W).
    fn dissipated_power(&self, x: &Bound<'_, PyAny>) -> PyResult<f64> {
        let x = vector(x, "x", self.inner.nx())?;
        self.check_rows(&x, "x", self.inner.nx())?;
        guard(|| {
            Ok(dispatch!(&*self.inner, m => self.with_scratch(m, |w| {
                m.state_dissipated_power(&mut w.data, &x)
            })))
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
        let x = self.state_vector(x, "x", self.inner.nx())?;
        let ny = self.output_len(kind, name)?;
        guard(|| {
            new_array(py, [ny], |out| {
                self.output_rows(kind, ny, &x, 1, out);
                Ok(())
            })
        })
    }

    /// Exact `(A (nx, nx), B (nx, nu))` of `xdot = f(x, u)` at `(x, u)` (dual numbers).
    fn linearization<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        u: &Bound<'py, PyAny>,
    ) -> PyResult<MatrixPair<'py>> {
        let (nx, nu) = (self.inner.nx(), self.inner.nu());
        let (x, u) = (self.state_vector(x, "x", nx)?, finite_vector(u, "u", nu)?);
        guard(|| {
            let b = PyArray2::<f64>::zeros(py, [nx, nu], false);
            let a = new_array(py, [nx, nx], |a| {
                // SAFETY: `b` was just made here; nothing else refers to it yet.
                let b = unsafe { b.as_slice_mut() }
                    .map_err(|e| internal_error(format!("a new array ({e})")))?;
                self.linearization_rows(&x, &u, 1, a, b)
            })?;
            Ok((a, b))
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
        let x = self.state_vector(x, "x", self.inner.nx())?;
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
        let (nx, nu) = (self.inner.nx(), self.inner.nu());
        let (x, u, n) = finite_row_pairs(x, u, nx, nu)?;
        self.check_rows(&x, "x", nx)?;
        guard(|| {
            new_array(py, [n, nx], |out| {
                self.forward_dynamics_rows(&x, &u, n, out)
            })
        })
    }

    /// `mass_matrix` of every row of `q (N, nq)` -> `(N, nq, nq)`.
    fn mass_matrix_batch<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let nq = self.inner.nq();
        let (q, n) = self.state_rows(q, "q", nq)?;
        guard(|| {
            new_array(py, [n, nq, nq], |out| {
                self.mass_matrix_rows(&q, n, out);
                Ok(())
            })
        })
    }

    /// `input_matrix` of every row of `q (N, nq)` -> `(N, nq, nu)`.
    fn input_matrix_batch<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let (nq, nu) = (self.inner.nq(), self.inner.nu());
        let (q, n) = self.state_rows(q, "q", nq)?;
        guard(|| {
            new_array(py, [n, nq, nu], |out| {
                self.input_matrix_rows(&q, n, out);
                Ok(())
            })
        })
    }

    /// `bias` of every row: `q (N, nq)`, `qd (N, nq)` -> `(N, nq)`.
    fn bias_batch<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let nq = self.inner.nq();
        let (q, n) = self.state_rows(q, "q", nq)?;
        let (qd, n_qd) = finite_rows(qd, "qd", nq)?;
        if n_qd != n {
            return Err(value_error(format!(
                "qd must have shape ({n}, {nq}) (as q), got ({n_qd}, {nq})"
            )));
        }
        guard(|| {
            new_array(py, [n, nq], |out| {
                self.bias_rows(&q, &qd, n, out);
                Ok(())
            })
        })
    }

    /// `energy` of every row of `x (N, nx)` -> `(N, 2)` (kinetic, potential; J).
    fn energy_batch<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (x, n) = self.state_rows(x, "x", self.inner.nx())?;
        guard(|| {
            new_array(py, [n, 2], |out| {
                self.energy_rows(&x, n, out);
                Ok(())
            })
        })
    }

    /// Output `name` of every row of `x (N, nx)` -> `(N, ny)`.
    fn output_batch<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        name: &str,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let kind = parse_output(name)?;
        let (x, n) = self.state_rows(x, "x", self.inner.nx())?;
        let ny = self.output_len(kind, name)?;
        guard(|| {
            new_array(py, [n, ny], |out| {
                self.output_rows(kind, ny, &x, n, out);
                Ok(())
            })
        })
    }

    /// `linearization` of every row: `x (N, nx)`, `u (N, nu)` -> `(A (N, nx, nx), B (N, nx,
    /// nu))`.
    fn linearization_batch<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        u: &Bound<'py, PyAny>,
    ) -> PyResult<MatrixPairs<'py>> {
        let (nx, nu) = (self.inner.nx(), self.inner.nu());
        let (x, u, n) = finite_row_pairs(x, u, nx, nu)?;
        self.check_rows(&x, "x", nx)?;
        guard(|| {
            let b = PyArray3::<f64>::zeros(py, [n, nx, nu], false);
            let a = new_array(py, [n, nx, nx], |a| {
                // SAFETY: `b` was just made here; nothing else refers to it yet.
                let b = unsafe { b.as_slice_mut() }
                    .map_err(|e| internal_error(format!("a new array ({e})")))?;
                self.linearization_rows(&x, &u, n, a, b)
            })?;
            Ok((a, b))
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

/// What a model object keeps between its queries: the model's `f64` workspace and the
/// matrices the queries fill (made at the first query, reused after).
struct Scratch<M: Mechanism> {
    data: M::Data<f64>,
    /// `(nq, nq)`.
    mass: DMatrix<f64>,
    /// `(nq, nu)`.
    input: DMatrix<f64>,
}

impl<M: Mechanism> Scratch<M> {
    fn new(m: &M) -> Self {
        Self {
            data: m.make_data(),
            mass: DMatrix::zeros(m.nq(), m.nq()),
            input: DMatrix::zeros(m.nq(), m.nu()),
        }
    }
}

/// A new zeroed float64 array of shape `dims`, its row-major data written by `fill`.
fn new_array<'py, D, ID>(
    py: Python<'py>,
    dims: ID,
    fill: impl FnOnce(&mut [f64]) -> PyResult<()>,
) -> PyResult<Bound<'py, PyArray<f64, D>>>
where
    D: Dimension,
    ID: IntoDimension<Dim = D>,
{
    let array = PyArray::<f64, D>::zeros(py, dims, false);
    // SAFETY: the array was just made here and no other reference to it exists yet, so
    // nothing else can read or write its (C-contiguous, zeroed) data during `fill`.
    let data = unsafe { array.as_slice_mut() }
        .map_err(|e| internal_error(format!("a new array is not contiguous ({e})")))?;
    fill(data)?;
    Ok(array)
}

/// The row loops behind the single and batched queries: `n` rows of flat row-major inputs in,
/// `n` row-major results written to `out`, one workspace for all rows (a single call is
/// `n = 1`, so both give the same bits).
impl Model {
    /// [`finite_vector`] of a configuration `q` or a state `x` (`name`), refused with a
    /// `ValueError` where the model has no real kinematics (an `exact_kinematics` link at
    /// `|w'| >= 1`, which would give NaN).
    fn state_vector(&self, obj: &Bound<'_, PyAny>, name: &str, n: usize) -> PyResult<SmallRow> {
        let v = finite_vector(obj, name, n)?;
        self.check_rows(&v, name, n)?;
        Ok(v)
    }

    /// [`finite_rows`] of configurations or states, each checked as by [`Self::state_vector`].
    fn state_rows(
        &self,
        obj: &Bound<'_, PyAny>,
        name: &str,
        width: usize,
    ) -> PyResult<(Vec<f64>, usize)> {
        let (v, n) = finite_rows(obj, name, width)?;
        self.check_rows(&v, name, width)?;
        Ok((v, n))
    }

    fn check_rows(&self, rows: &[f64], name: &str, width: usize) -> PyResult<()> {
        if let AnyModel::FlexibleLink(m) = &*self.inner {
            for row in rows.chunks_exact(width.max(1)) {
                m.check_configuration(row, name).map_err(param_err)?;
            }
        }
        Ok(())
    }

    /// `f` with this object's workspace for `m` (its model). A second thread querying the
    /// same object at the same moment gets a workspace of its own instead of waiting: the
    /// results do not depend on which workspace served them (each query overwrites what it
    /// reads).
    fn with_scratch<M, R>(&self, m: &M, f: impl FnOnce(&mut Scratch<M>) -> R) -> R
    where
        M: Mechanism + 'static,
        M::Data<f64>: 'static,
    {
        let Ok(mut slot) = self.scratch.try_lock() else {
            return f(&mut Scratch::new(m));
        };
        if let Some(s) = slot.as_mut().and_then(|b| b.downcast_mut::<Scratch<M>>()) {
            return f(s);
        }
        let mut s = Scratch::new(m);
        let result = f(&mut s);
        *slot = Some(Box::new(s));
        result
    }

    fn mass_matrix_rows(&self, q: &[f64], n: usize, out: &mut [f64]) {
        let nq = self.inner.nq();
        dispatch!(&*self.inner, m => self.with_scratch(m, |w| {
            map_rows([(q, nq)], n, nq * nq, out, |[q], out| {
                m.mass_matrix(&mut w.data, q, &mut w.mass);
                write_row_major(&w.mass, out);
            })
        }))
    }

    fn input_matrix_rows(&self, q: &[f64], n: usize, out: &mut [f64]) {
        let (nq, nu) = (self.inner.nq(), self.inner.nu());
        dispatch!(&*self.inner, m => self.with_scratch(m, |w| {
            map_rows([(q, nq)], n, nq * nu, out, |[q], out| {
                m.input_matrix(&mut w.data, q, &mut w.input);
                write_row_major(&w.input, out);
            })
        }))
    }

    fn bias_rows(&self, q: &[f64], qd: &[f64], n: usize, out: &mut [f64]) {
        let nq = self.inner.nq();
        dispatch!(&*self.inner, m => self.with_scratch(m, |w| {
            map_rows([(q, nq), (qd, nq)], n, nq, out, |[q, qd], out| {
                m.bias(&mut w.data, q, qd, out);
            })
        }))
    }

    fn forward_dynamics_rows(
        &self,
        x: &[f64],
        u: &[f64],
        n: usize,
        out: &mut [f64],
    ) -> PyResult<()> {
        let (nx, nu) = (self.inner.nx(), self.inner.nu());
        let mut failed = None;
        dispatch!(&*self.inner, m => self.with_scratch(m, |w| {
            map_rows([(x, nx), (u, nu)], n, nx, out, |[x, u], out| {
                if failed.is_none() {
                    failed = m.state_derivative(&mut w.data, x, u, out).err();
                }
            })
        }));
        failed.map_or(Ok(()), |e| Err(model_err(e)))
    }

    /// `(kinetic, potential)` per row.
    fn energy_rows(&self, x: &[f64], n: usize, out: &mut [f64]) {
        let nx = self.inner.nx();
        dispatch!(&*self.inner, m => self.with_scratch(m, |w| {
            map_rows([(x, nx)], n, 2, out, |[x], out| {
                let e = m.state_energy(&mut w.data, x);
                out.copy_from_slice(&[e.kinetic, e.potential]);
            })
        }))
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

    fn output_rows(&self, kind: OutputKind, ny: usize, x: &[f64], n: usize, out: &mut [f64]) {
        let (nq, nx) = (self.inner.nq(), self.inner.nx());
        dispatch!(&*self.inner, m => self.with_scratch(m, |w| {
            map_rows([(x, nx)], n, ny, out, |[x], out| {
                m.output(&mut w.data, kind, &x[..nq], out);
            })
        }))
    }

    /// `(A (n, nx, nx), B (n, nx, nu))` row-major into `a` and `b`.
    fn linearization_rows(
        &self,
        x: &[f64],
        u: &[f64],
        n: usize,
        a: &mut [f64],
        b: &mut [f64],
    ) -> PyResult<()> {
        let (nx, nu) = (self.inner.nx(), self.inner.nu());
        for i in 0..n {
            let (xi, ui) = (&x[i * nx..(i + 1) * nx], &u[i * nu..(i + 1) * nu]);
            let (ai, bi) =
                dispatch!(&*self.inner, m => state_jacobians(m, xi, ui)).map_err(model_err)?;
            write_row_major(&ai, &mut a[i * nx * nx..(i + 1) * nx * nx]);
            write_row_major(&bi, &mut b[i * nx * nu..(i + 1) * nx * nu]);
        }
        Ok(())
    }
}

/// `eval(rows, out)` for each of the `n` rows: `rows[j]` is row `i` of `inputs[j]` (a flat
/// row-major array of rows `width_j` wide), `out` row `i` of the result (`width` wide).
fn map_rows<const K: usize>(
    inputs: [(&[f64], usize); K],
    n: usize,
    width: usize,
    out: &mut [f64],
    mut eval: impl FnMut([&[f64]; K], &mut [f64]),
) {
    if width == 0 {
        return;
    }
    for (i, out) in out.chunks_exact_mut(width).take(n).enumerate() {
        eval(inputs.map(|(data, w)| &data[i * w..(i + 1) * w]), out);
    }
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
            scratch: Mutex::new(None),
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
