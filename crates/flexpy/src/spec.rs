//! Model descriptions from plain Python values (dicts, lists, floats, numpy arrays).
//!
//! Every error names the field as the user wrote it, with the path into the description: a
//! value of the wrong Python type is a `ParameterTypeError` (a `TypeError`: `links[1].length
//! must be a number, got str '1'`), a value of the right type out of its range or of the
//! wrong size a `ParameterError` (a `ValueError`: `links[1].length = -1 is invalid: expected
//! a finite number > 0`). Unknown keys are errors too, so a misspelt parameter never silently
//! takes its default.

use crate::convert::flat_f64;
use crate::errors::{type_error, value_error};
use flexcore::beam::{BoundaryCondition, ModalData, ModalParts, UniformBeam};
use flexcore::ParamError;
use nalgebra::DMatrix;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// `ParamError` with its field put under `prefix` (e.g. `links[1].`), as a `ValueError`.
pub fn prefixed(prefix: &str, mut e: ParamError) -> PyErr {
    e.field = format!("{prefix}{}", e.field);
    value_error(e.to_string())
}

fn invalid(prefix: &str, key: &str, value: impl std::fmt::Display, expected: &str) -> PyErr {
    prefixed(prefix, ParamError::new(key, value, expected))
}

/// The `TypeError` of a value `v` of the wrong Python type for `field`: the field, the type
/// expected, the type received and (shortened) the value.
pub fn wrong_type(field: &str, expected: &str, v: &Bound<'_, PyAny>) -> PyErr {
    let mut shown = repr(v);
    if shown.chars().count() > 40 {
        shown = shown.chars().take(37).collect::<String>() + "...";
    }
    type_error(format!(
        "{field} must be {expected}, got {} {shown}",
        type_name(v)
    ))
}

fn type_name(v: &Bound<'_, PyAny>) -> String {
    v.get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "object".into())
}

/// A real number: Python and numpy ints and floats (not bools, not strings). An integer too
/// large for a float is a value error, not a type error.
fn real(v: &Bound<'_, PyAny>, field: &str, expected: &str) -> PyResult<f64> {
    if v.is_instance_of::<pyo3::types::PyBool>() || v.is_instance_of::<pyo3::types::PyString>() {
        return Err(wrong_type(field, expected, v));
    }
    v.extract::<f64>().map_err(|_| {
        if v.is_instance_of::<pyo3::types::PyInt>() {
            param_error(ParamError::new(field, repr(v), "a finite number"))
        } else {
            wrong_type(field, expected, v)
        }
    })
}

/// The items of a sequence (a list, tuple or 1-D array; not a string or a dict), or a
/// `TypeError` naming `field` and `expected`.
fn items<'py>(
    v: &Bound<'py, PyAny>,
    field: &str,
    expected: &str,
) -> PyResult<Vec<Bound<'py, PyAny>>> {
    if v.is_instance_of::<pyo3::types::PyString>() || v.cast::<PyDict>().is_ok() || v.len().is_err()
    {
        return Err(wrong_type(field, expected, v));
    }
    v.try_iter()
        .map_err(|_| wrong_type(field, expected, v))?
        .collect()
}

/// A sequence of real numbers; an entry of another type is a `TypeError` naming it
/// (`gravity[0] must be a number, got str 'x'`).
fn reals(v: &Bound<'_, PyAny>, field: &str, expected: &str) -> PyResult<Vec<f64>> {
    items(v, field, expected)?
        .iter()
        .enumerate()
        .map(|(i, item)| real(item, &format!("{field}[{i}]"), "a number"))
        .collect()
}

/// A description: a dict with only the allowed keys.
pub struct Spec<'py> {
    dict: Bound<'py, PyDict>,
    prefix: String,
}

impl<'py> Spec<'py> {
    pub fn new(obj: &Bound<'py, PyAny>, prefix: &str, allowed: &[&str]) -> PyResult<Self> {
        let name = prefix.trim_end_matches('.');
        let dict = obj.cast::<PyDict>().map_err(|_| {
            wrong_type(
                if name.is_empty() {
                    "the description"
                } else {
                    name
                },
                "a dict",
                obj,
            )
        })?;
        for key in dict.keys() {
            let k: String = key
                .extract()
                .map_err(|_| value_error(format!("{name}: keys must be strings, got {key}")))?;
            if !allowed.contains(&k.as_str()) {
                return Err(value_error(format!(
                    "{prefix}{k} is not a known parameter: expected one of {allowed:?}"
                )));
            }
        }
        Ok(Self {
            dict: dict.clone(),
            prefix: prefix.to_string(),
        })
    }

    pub fn has(&self, key: &str) -> PyResult<bool> {
        Ok(self.dict.get_item(key)?.is_some_and(|v| !v.is_none()))
    }

    fn item(&self, key: &str) -> PyResult<Option<Bound<'py, PyAny>>> {
        Ok(self.dict.get_item(key)?.filter(|v| !v.is_none()))
    }

    fn required(&self, key: &str) -> PyResult<Bound<'py, PyAny>> {
        self.item(key)?
            .ok_or_else(|| value_error(format!("{}{key} is missing (required)", self.prefix)))
    }

    /// A float (bools are rejected: `True` is not a length).
    pub fn f64_or(&self, key: &str, default: Option<f64>) -> PyResult<f64> {
        let v = match (self.item(key)?, default) {
            (Some(v), _) => v,
            (None, Some(d)) => return Ok(d),
            (None, None) => return Err(self.required(key).unwrap_err()),
        };
        real(&v, &format!("{}{key}", self.prefix), "a number")
    }

    pub fn f64(&self, key: &str) -> PyResult<f64> {
        self.f64_or(key, None)
    }

    pub fn usize(&self, key: &str) -> PyResult<usize> {
        let v = self.required(key)?;
        let field = format!("{}{key}", self.prefix);
        if v.is_instance_of::<pyo3::types::PyBool>() || !v.hasattr("__index__")? {
            return Err(wrong_type(&field, "an integer >= 0", &v));
        }
        v.extract::<usize>()
            .map_err(|_| invalid(&self.prefix, key, repr(&v), "an integer >= 0"))
    }

    pub fn str_or(&self, key: &str, default: &str) -> PyResult<String> {
        match self.item(key)? {
            None => Ok(default.to_string()),
            Some(v) => v
                .extract::<String>()
                .map_err(|_| wrong_type(&format!("{}{key}", self.prefix), "a string", &v)),
        }
    }

    /// A 1-D float array (any array-like).
    pub fn vector(&self, key: &str) -> PyResult<Vec<f64>> {
        let v = self.required(key)?;
        let (data, shape) = flat_f64(&v, &format!("{}{key}", self.prefix))?;
        if shape.len() != 1 {
            return Err(invalid(
                &self.prefix,
                key,
                format!("an array of shape {shape:?}"),
                "a 1-D array",
            ));
        }
        Ok(data)
    }

    /// A 2-D float array (any array-like), as a matrix.
    pub fn matrix(&self, key: &str) -> PyResult<DMatrix<f64>> {
        let v = self.required(key)?;
        let (data, shape) = flat_f64(&v, &format!("{}{key}", self.prefix))?;
        if shape.len() != 2 {
            return Err(invalid(
                &self.prefix,
                key,
                format!("an array of shape {shape:?}"),
                "a 2-D array",
            ));
        }
        Ok(DMatrix::from_row_slice(shape[0], shape[1], &data))
    }
}

fn repr(v: &Bound<'_, PyAny>) -> String {
    v.repr().map(|r| r.to_string()).unwrap_or_default()
}

/// Keys of a uniform-beam description.
pub const UNIFORM_KEYS: &[&str] = &[
    "length",
    "linear_density",
    "flexural_rigidity",
    "n_modes",
    "boundary",
    "damping_ratio",
];

/// Keys of an explicit modal description (the fields of `flexcore::beam::ModalParts`).
pub const PARTS_KEYS: &[&str] = &[
    "length",
    "mass",
    "first_moment",
    "inertia",
    "modal_integral",
    "modal_first_moment",
    "modal_mass",
    "modal_stiffness",
    "centrifugal_stiffness",
    "slope_gram",
    "tip_deflection",
    "tip_slope",
    "frequencies",
    "damping_ratio",
    "nodes",
    "node_values",
    "node_slopes",
];

/// Modal data from a description: explicit `ModalParts` fields if `modal_mass` is given, else
/// a uniform beam. `tip_mass`/`tip_inertia` are the payload the link carries (used by the
/// `clamped_mass` boundary condition; validated by the caller first).
pub fn modal_data(
    obj: &Bound<'_, PyAny>,
    prefix: &str,
    tip_mass: f64,
    tip_inertia: f64,
) -> PyResult<ModalData> {
    let explicit = obj
        .cast::<PyDict>()
        .map(|d| d.contains("modal_mass").unwrap_or(false))
        .unwrap_or(false);
    if explicit {
        let parts = modal_parts_from_dict(obj, prefix)?;
        return ModalData::from_parts(parts).map_err(|e| prefixed(prefix, e));
    }
    let s = Spec::new(obj, prefix, UNIFORM_KEYS)?;
    let beam = UniformBeam::new(
        s.f64("length")?,
        s.f64("linear_density")?,
        s.f64("flexural_rigidity")?,
    )
    .map_err(|e| prefixed(prefix, e))?;
    let n = s.usize("n_modes")?;
    let boundary = s.str_or("boundary", "clamped_free")?;
    let bc = match boundary.as_str() {
        "clamped_free" => BoundaryCondition::ClampedFree,
        "clamped_mass" => BoundaryCondition::ClampedMass {
            mass: tip_mass,
            inertia: tip_inertia,
        },
        other => {
            return Err(invalid(
                prefix,
                "boundary",
                format!("{other:?}"),
                "'clamped_free' or 'clamped_mass'",
            ))
        }
    };
    // A scalar ratio for every mode, or one per mode.
    let ratios: Vec<f64> = match s.item("damping_ratio")? {
        None => vec![0.0; n],
        Some(v) if v.extract::<f64>().is_ok() && !v.is_instance_of::<pyo3::types::PyBool>() => {
            vec![v.extract::<f64>()?; n]
        }
        Some(_) => s.vector("damping_ratio")?,
    };
    let modal = beam
        .modal_data(n, bc, 0.0)
        .map_err(|e| prefixed(prefix, e))?;
    modal
        .with_damping_ratios(&ratios)
        .map_err(|e| prefixed(prefix, e))
}

/// Explicit modal arrays (the `ModalParts` fields) from a dict; optional fields default to
/// zeros (`centrifugal_stiffness`, `slope_gram`, `frequencies`, `damping_ratio`).
pub fn modal_parts_from_dict(obj: &Bound<'_, PyAny>, prefix: &str) -> PyResult<ModalParts> {
    let s = Spec::new(obj, prefix, PARTS_KEYS)?;
    let n = s.vector("modal_integral")?.len();
    let damping = if s.has("damping_ratio")? {
        s.vector("damping_ratio")?
    } else {
        vec![0.0; n]
    };
    Ok(ModalParts {
        length: s.f64("length")?,
        mass: s.f64("mass")?,
        first_moment: s.f64("first_moment")?,
        inertia: s.f64("inertia")?,
        modal_integral: s.vector("modal_integral")?,
        modal_first_moment: s.vector("modal_first_moment")?,
        modal_mass: s.matrix("modal_mass")?,
        modal_stiffness: s.matrix("modal_stiffness")?,
        centrifugal_stiffness: if s.has("centrifugal_stiffness")? {
            s.matrix("centrifugal_stiffness")?
        } else {
            DMatrix::zeros(n, n)
        },
        slope_gram: if s.has("slope_gram")? {
            s.matrix("slope_gram")?
        } else {
            DMatrix::zeros(n, n)
        },
        tip_deflection: s.vector("tip_deflection")?,
        tip_slope: s.vector("tip_slope")?,
        frequencies: if s.has("frequencies")? {
            s.vector("frequencies")?
        } else {
            vec![0.0; n]
        },
        damping_ratio: damping,
        nodes: s.vector("nodes")?,
        node_values: s.matrix("node_values")?,
        node_slopes: s.matrix("node_slopes")?,
    })
}

/// `ModalParts` as a dict of numpy arrays and floats (the inverse of [`modal_data`]).
pub fn parts_dict<'py>(py: Python<'py>, modal: &ModalData) -> PyResult<Bound<'py, PyDict>> {
    modal_parts_to_dict(py, modal.parts())
}

/// `ModalParts` as a dict of numpy arrays and floats.
pub fn modal_parts_to_dict<'py>(py: Python<'py>, p: &ModalParts) -> PyResult<Bound<'py, PyDict>> {
    use crate::convert::{to_array1, to_array2};
    let d = PyDict::new(py);
    d.set_item("length", p.length)?;
    d.set_item("mass", p.mass)?;
    d.set_item("first_moment", p.first_moment)?;
    d.set_item("inertia", p.inertia)?;
    d.set_item("modal_integral", to_array1(py, p.modal_integral.clone()))?;
    d.set_item(
        "modal_first_moment",
        to_array1(py, p.modal_first_moment.clone()),
    )?;
    d.set_item("modal_mass", to_array2(py, &p.modal_mass)?)?;
    d.set_item("modal_stiffness", to_array2(py, &p.modal_stiffness)?)?;
    d.set_item(
        "centrifugal_stiffness",
        to_array2(py, &p.centrifugal_stiffness)?,
    )?;
    d.set_item("slope_gram", to_array2(py, &p.slope_gram)?)?;
    d.set_item("tip_deflection", to_array1(py, p.tip_deflection.clone()))?;
    d.set_item("tip_slope", to_array1(py, p.tip_slope.clone()))?;
    d.set_item("frequencies", to_array1(py, p.frequencies.clone()))?;
    d.set_item("damping_ratio", to_array1(py, p.damping_ratio.clone()))?;
    d.set_item("nodes", to_array1(py, p.nodes.clone()))?;
    d.set_item("node_values", to_array2(py, &p.node_values)?)?;
    d.set_item("node_slopes", to_array2(py, &p.node_slopes)?)?;
    Ok(d)
}

// ---------------------------------------------------------------------------------------------
// Parameter dicts <-> `flexcore::schema::Params`, directed by the model's schema.

use flexcore::schema::{DefaultRule, Params, Schema, Type, Value};
use pyo3::types::{PyBool, PyList};

fn param_error(e: ParamError) -> PyErr {
    value_error(e.to_string())
}

/// A parameter dict as `Params` (types converted as the schema says; bounds and defaults are
/// left to [`Schema::resolve`]). `None` counts as not given for a parameter whose default is
/// optional or derived.
pub fn params_from_dict(obj: &Bound<'_, PyAny>, schema: &Schema, prefix: &str) -> PyResult<Params> {
    let name = prefix.trim_end_matches('.');
    let dict = obj.cast::<PyDict>().map_err(|_| {
        wrong_type(
            if name.is_empty() { "params" } else { name },
            "a dict of parameters",
            obj,
        )
    })?;
    let mut out = Params::new();
    for (key, value) in dict.iter() {
        let k: String = key.extract().map_err(|_| {
            value_error(format!(
                "{name}: parameter names must be strings, got {key}"
            ))
        })?;
        let Some(p) = schema.param(&k) else {
            return Err(param_error(schema.unknown(prefix, &k, repr(&value))));
        };
        let field = format!("{prefix}{k}");
        if value.is_none() {
            // `None` leaves an optional or derived parameter to its rule; a parameter with a
            // plain default would silently take it, so `None` there is a wrong type.
            if matches!(p.default, DefaultRule::Value(_)) {
                return Err(wrong_type(&field, &p.ty.expected(), &value));
            }
            continue;
        }
        out.set(&k, value_from_py(&value, p.ty, &field)?);
    }
    Ok(out)
}

/// `v` as the schema type `ty` of `field`: a value of the wrong Python type is a `TypeError`
/// naming the field, the type expected and the type given; a container of the wrong size (a
/// 3-vector for a 2-vector, a 2-D array for one number per mode) a `ValueError`. Ranges are
/// [`Schema::resolve`]'s.
fn value_from_py(v: &Bound<'_, PyAny>, ty: Type, field: &str) -> PyResult<Value> {
    let expected = ty.expected();
    let wrong_size = || param_error(ParamError::new(field, repr(v), &expected));
    let is_bool = v.is_instance_of::<PyBool>();
    Ok(match ty {
        Type::Real => Value::Real(real(v, field, &expected)?),
        Type::Integer => {
            if is_bool || !v.hasattr("__index__")? {
                return Err(wrong_type(field, &expected, v));
            }
            // An integer beyond i64 is of the right type and out of range.
            Value::Integer(v.extract::<i64>().map_err(|_| wrong_size())?)
        }
        Type::Bool => Value::Bool(
            v.extract::<bool>()
                .map_err(|_| wrong_type(field, &expected, v))?,
        ),
        Type::Choice(_) => Value::Choice(
            v.extract::<String>()
                .map_err(|_| wrong_type(field, &expected, v))?,
        ),
        Type::Vector2 => {
            let xs = reals(v, field, &expected)?;
            Value::Vector2(xs.try_into().map_err(|_| wrong_size())?)
        }
        Type::BoolList => {
            let flags = items(v, field, &expected)?
                .iter()
                .enumerate()
                .map(|(i, item)| {
                    item.extract::<bool>()
                        .map_err(|_| wrong_type(&format!("{field}[{i}]"), "a bool", item))
                })
                .collect::<PyResult<_>>()?;
            Value::Bools(flags)
        }
        Type::RealOrList => {
            if !is_bool && v.extract::<f64>().is_ok() && v.len().is_err() {
                Value::Real(v.extract::<f64>()?)
            } else {
                let given = items(v, field, &expected)?;
                // A 2-D array (rows that are sequences themselves) is the wrong size, not type.
                if given.iter().any(|item| {
                    item.len().is_ok() && !item.is_instance_of::<pyo3::types::PyString>()
                }) {
                    return Err(wrong_size());
                }
                Value::Reals(reals(v, field, &expected)?)
            }
        }
        Type::Tables(sub) => {
            let items = items(v, field, &expected)?;
            Value::Tables(
                items
                    .iter()
                    .enumerate()
                    .map(|(i, t)| params_from_dict(t, sub, &format!("{field}[{i}].")))
                    .collect::<PyResult<_>>()?,
            )
        }
        Type::Modal => {
            if v.cast::<PyDict>().is_err() {
                return Err(wrong_type(field, &expected, v));
            }
            let prefix = match field.strip_suffix("modal") {
                // The single link's arrays are its own fields; a chain link's are under `modal.`.
                Some("") => String::new(),
                _ => format!("{field}."),
            };
            Value::Modal(Box::new(modal_parts_from_dict(v, &prefix)?))
        }
    })
}

/// A value as plain Python: floats, ints, bools, strings, lists, dicts (modal arrays as numpy).
pub fn value_to_py<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::Real(x) => x.into_pyobject(py)?.into_any(),
        Value::Integer(x) => x.into_pyobject(py)?.into_any(),
        Value::Bool(x) => PyBool::new(py, *x).to_owned().into_any(),
        Value::Choice(x) => x.into_pyobject(py)?.into_any(),
        Value::Vector2(x) => PyList::new(py, x)?.into_any(),
        Value::Bools(x) => PyList::new(py, x)?.into_any(),
        Value::Reals(x) => PyList::new(py, x)?.into_any(),
        Value::Tables(items) => {
            let list = PyList::empty(py);
            for t in items {
                list.append(params_to_dict(py, t)?)?;
            }
            list.into_any()
        }
        Value::Modal(p) => modal_parts_to_dict(py, p)?.into_any(),
    })
}

/// A parameter map as a dict, in schema order.
pub fn params_to_dict<'py>(py: Python<'py>, p: &Params) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in p.iter() {
        d.set_item(k, value_to_py(py, v)?)?;
    }
    Ok(d)
}

/// A schema as a JSON-like dict (see the stub of `flexarm._flexpy.schema`).
pub fn schema_to_dict<'py>(py: Python<'py>, s: &Schema) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("kind", s.kind)?;
    d.set_item("title", s.title)?;
    d.set_item("doc", s.doc)?;
    let presets = PyDict::new(py);
    for p in s.presets {
        presets.set_item(p.name, p.doc)?;
    }
    d.set_item("presets", presets)?;
    d.set_item("input_names", s.input_names.to_vec())?;
    let params = PyList::empty(py);
    for p in s.params {
        let e = PyDict::new(py);
        e.set_item("name", p.name)?;
        e.set_item("unit", p.unit)?;
        e.set_item("doc", p.doc)?;
        e.set_item("type", p.ty.name())?;
        e.set_item("bounds", p.bound.text())?;
        let (default, default_doc, required) = match p.default {
            DefaultRule::Value(v) => (Some(v.value()), None, false),
            DefaultRule::Derived { doc, .. } => (None, Some(doc), false),
            DefaultRule::Optional(doc) => (None, Some(doc), false),
            DefaultRule::Required => (None, None, true),
        };
        match default {
            Some(v) => e.set_item("default", value_to_py(py, &v)?)?,
            None => e.set_item("default", py.None())?,
        }
        e.set_item("default_doc", default_doc)?;
        e.set_item("required", required)?;
        match p.ty {
            Type::Choice(options) => e.set_item("choices", options.to_vec())?,
            _ => e.set_item("choices", py.None())?,
        }
        match p.ty {
            Type::Tables(sub) => e.set_item("schema", schema_to_dict(py, sub)?)?,
            _ => e.set_item("schema", py.None())?,
        }
        params.append(e)?;
    }
    d.set_item("params", params)?;
    Ok(d)
}
