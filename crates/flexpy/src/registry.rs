//! The generic controller binding: any kind of the registry (`flexcore::control::KINDS`) built
//! from `(kind, params, model)` through one path, and the registry's descriptions as dicts.
//!
//! Python values are converted by the declared `ParamType` (a wrong type is a `TypeError`
//! naming the parameter); the registry then checks names, defaults, choices and bounds, and
//! the law its sizes (a `ValueError` naming the field and the value).

use crate::controller::Controller;
use crate::controllers_lib::{PyReference, PyShaper, PySwitchCondition};
use crate::convert::flat_f64;
use crate::dispatch;
use crate::errors::{guard, param_err};
use crate::errors::{type_error, value_error};
use crate::model::Model;
use flexcore::control::registry::{
    Bound as LowerBound, KindSpec, ParamDefault, ParamType, Params, Value,
};
use flexcore::control::{self};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString};

fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "object".into())
}

fn wrong_type(name: &str, what: &str, obj: &Bound<'_, PyAny>) -> PyErr {
    type_error(format!("{name} must be {what}, got {}", type_name(obj)))
}

/// The items of a list-like `obj` (a string is not one).
fn items<'py>(name: &str, what: &str, obj: &Bound<'py, PyAny>) -> PyResult<Vec<Bound<'py, PyAny>>> {
    if obj.is_instance_of::<PyString>() {
        return Err(wrong_type(name, what, obj));
    }
    obj.try_iter()
        .map_err(|_| wrong_type(name, what, obj))?
        .collect()
}

/// One row of a `Rows` parameter: as many cells as `columns` declares, each converted.
fn row(
    name: &str,
    columns: &[(&'static str, ParamType)],
    obj: &Bound<'_, PyAny>,
) -> PyResult<Vec<Value>> {
    let names: Vec<&str> = columns.iter().map(|(c, _)| *c).collect();
    let expected = format!("a row ({})", names.join(", "));
    let cells = items(name, &expected, obj)?;
    if cells.len() != columns.len() {
        return Err(value_error(format!(
            "{name} = {} is invalid: expected {expected}",
            obj.repr()?
        )));
    }
    columns
        .iter()
        .zip(&cells)
        .map(|((cell, ty), v)| convert(&format!("{name}.{cell}"), *ty, v))
        .collect()
}

/// Whether `obj` is a single number: a Python `int` or `float`, or a 0-d numpy value.
fn is_number(obj: &Bound<'_, PyAny>) -> PyResult<bool> {
    if obj.is_instance_of::<PyFloat>() || obj.is_instance_of::<PyInt>() {
        return Ok(true);
    }
    match obj.getattr("ndim") {
        Ok(ndim) => Ok(ndim.extract::<usize>().is_ok_and(|n| n == 0)),
        Err(_) => Ok(false),
    }
}

/// `obj` as a value of type `ty`; `name` names it in errors.
fn convert(name: &str, ty: ParamType, obj: &Bound<'_, PyAny>) -> PyResult<Value> {
    let is_bool = obj.is_instance_of::<PyBool>();
    Ok(match ty {
        ParamType::Real => {
            if is_bool || obj.is_instance_of::<PyString>() {
                return Err(wrong_type(name, "a number", obj));
            }
            Value::Real(
                obj.extract::<f64>()
                    .map_err(|_| wrong_type(name, "a number", obj))?,
            )
        }
        ParamType::Count => {
            if is_bool {
                return Err(wrong_type(name, "an integer", obj));
            }
            let v: i128 = obj
                .extract()
                .map_err(|_| wrong_type(name, "an integer", obj))?;
            let v = u64::try_from(v).map_err(|_| {
                value_error(format!("{name} = {v} is invalid: expected an integer >= 0"))
            })?;
            Value::Count(v)
        }
        ParamType::Bool => Value::Bool(
            obj.extract::<bool>()
                .map_err(|_| wrong_type(name, "a bool", obj))?,
        ),
        ParamType::Choice(_) => Value::Text(
            obj.extract::<String>()
                .map_err(|_| wrong_type(name, "a string", obj))?,
        ),
        ParamType::PerInput
        | ParamType::Gain
        | ParamType::Vector
        | ParamType::Matrix
        | ParamType::Array => {
            if obj.is_instance_of::<PyString>() {
                return Err(wrong_type(name, "an array of numbers", obj));
            }
            let (d, mut s) =
                flat_f64(obj, name).map_err(|_| wrong_type(name, "an array of numbers", obj))?;
            // numpy gives a number the shape (1,); a broadcast parameter keeps it a number
            // (shape ()), which `Params::per_input` spreads over the inputs.
            let broadcast = matches!(ty, ParamType::PerInput | ParamType::Gain);
            if broadcast && is_number(obj)? {
                s.clear();
            }
            Value::Array(d, s)
        }
        ParamType::Flags => Value::Flags(
            obj.extract::<Vec<bool>>()
                .map_err(|_| wrong_type(name, "a list of bools", obj))?,
        ),
        ParamType::Reference => Value::Reference(
            obj.cast::<PyReference>()
                .map_err(|_| wrong_type(name, "a native Reference", obj))?
                .get()
                .inner
                .clone(),
        ),
        ParamType::Shaper => Value::Shaper(
            obj.cast::<PyShaper>()
                .map_err(|_| wrong_type(name, "a native Shaper", obj))?
                .get()
                .inner
                .clone(),
        ),
        ParamType::Controller => Value::Controller(
            obj.cast::<Controller>()
                .map_err(|_| wrong_type(name, "a native controller", obj))?
                .get()
                .inner
                .clone(),
        ),
        ParamType::Controllers => {
            let list = obj
                .cast::<PyList>()
                .map_err(|_| wrong_type(name, "a list of native controllers", obj))?;
            let mut members = Vec::with_capacity(list.len());
            for item in list.iter() {
                members.push(
                    item.cast::<Controller>()
                        .map_err(|_| wrong_type(name, "a list of native controllers", obj))?
                        .get()
                        .inner
                        .clone(),
                );
            }
            Value::Controllers(members)
        }
        ParamType::ArrayList => {
            let what = "a list of arrays of numbers";
            let mut list = Vec::new();
            for (k, item) in items(name, what, obj)?.iter().enumerate() {
                let entry = format!("{name}[{k}]");
                if item.is_instance_of::<PyString>() {
                    return Err(wrong_type(&entry, "an array of numbers", item));
                }
                list.push(
                    flat_f64(item, &entry)
                        .map_err(|_| wrong_type(&entry, "an array of numbers", item))?,
                );
            }
            Value::Arrays(list)
        }
        ParamType::Rows(columns) => {
            let what = "a list of rows";
            let mut rows = Vec::new();
            for (r, item) in items(name, what, obj)?.iter().enumerate() {
                rows.push(row(&format!("{name}[{r}]"), columns, item)?);
            }
            Value::Rows(rows)
        }
        ParamType::Region => Value::Region(
            obj.cast::<PySwitchCondition>()
                .map_err(|_| wrong_type(name, "a native SwitchCondition", obj))?
                .get()
                .inner
                .clone(),
        ),
    })
}

/// The values of a dict as `kind` declares them. `None` omits an optional parameter (and is
/// a type error for the others).
fn values(kind: &'static KindSpec, given: &Bound<'_, PyDict>) -> PyResult<Vec<(String, Value)>> {
    let mut values = Vec::with_capacity(given.len());
    for (key, obj) in given.iter() {
        let name: String = key.extract()?;
        match kind.param(&name) {
            Some(p) if obj.is_none() && p.default == ParamDefault::Optional => {}
            Some(p) => values.push((name, convert(p.name, p.ty, &obj)?)),
            // Unknown names are reported by the registry, with the list of known ones.
            None => values.push((name, Value::Bool(false))),
        }
    }
    Ok(values)
}

/// The validated parameters of `kind` from a dict.
fn params(kind: &'static KindSpec, given: &Bound<'_, PyDict>) -> PyResult<Params> {
    Params::new(kind, values(kind, given)?).map_err(param_err)
}

/// Checks the parameters in `params` for `kind` (types, choices, bounds) without building:
/// what a controller description can check before it meets a model.
#[pyfunction]
pub fn check_controller_params(kind: &str, params: &Bound<'_, PyDict>) -> PyResult<()> {
    let spec = control::kind(kind).map_err(param_err)?;
    Params::check_given(spec, &values(spec, params)?).map_err(param_err)
}

/// Builds the registered controller `kind` from `params` (a dict of its parameters, see
/// `controller_schema(kind)`), for `model` if the kind is model-based.
#[pyfunction]
#[pyo3(signature = (kind, params, model=None))]
pub fn build_controller(
    kind: &str,
    params: &Bound<'_, PyDict>,
    model: Option<&Model>,
) -> PyResult<Controller> {
    let spec = control::kind(kind).map_err(param_err)?;
    let p = self::params(spec, params)?;
    guard(|| {
        let built = match model {
            Some(model) => dispatch!(&*model.inner, m => control::build_for(m, &p)),
            None if spec.needs_model => {
                return Err(type_error(format!("controller kind {kind} needs a model")))
            }
            None => control::build_free(&p),
        }
        .map_err(param_err)?;
        let mut c = Controller::from_arc(built.controller, spec.name);
        c.lyapunov = built.lyapunov;
        c.errors = built.errors;
        Ok(c)
    })
}

/// The names of the registered controller kinds.
#[pyfunction]
pub fn controller_kinds() -> Vec<&'static str> {
    control::KINDS.iter().map(|k| k.name).collect()
}

fn default_value<'py>(py: Python<'py>, d: ParamDefault) -> PyResult<Bound<'py, PyAny>> {
    Ok(match d {
        ParamDefault::Required | ParamDefault::Optional => py.None().into_bound(py),
        ParamDefault::Real(x) => x.into_pyobject(py)?.into_any(),
        ParamDefault::Count(x) => x.into_pyobject(py)?.into_any(),
        ParamDefault::Bool(x) => PyBool::new(py, x).to_owned().into_any(),
        ParamDefault::Choice(x) => PyString::new(py, x).into_any(),
    })
}

/// The description of `kind`: `{"name", "doc", "needs_model", "params": [{"name", "unit",
/// "doc", "type", "required", "default", "choices", "bound"}]}` (`bound` is `None` or
/// `{"min": x, "strict": bool}`, `min` `None` for "any finite number").
#[pyfunction]
pub fn controller_schema<'py>(py: Python<'py>, kind: &str) -> PyResult<Bound<'py, PyDict>> {
    let spec = control::kind(kind).map_err(param_err)?;
    let out = PyDict::new(py);
    out.set_item("name", spec.name)?;
    out.set_item("doc", spec.doc)?;
    out.set_item("needs_model", spec.needs_model)?;
    let list = PyList::empty(py);
    for p in spec.params {
        let d = PyDict::new(py);
        d.set_item("name", p.name)?;
        d.set_item("unit", p.unit)?;
        d.set_item("doc", p.doc)?;
        d.set_item("type", p.ty.name())?;
        d.set_item("required", p.default == ParamDefault::Required)?;
        d.set_item("default", default_value(py, p.default)?)?;
        match p.ty {
            ParamType::Choice(options) => d.set_item("choices", options.to_vec())?,
            _ => d.set_item("choices", py.None())?,
        }
        match p.bound {
            None => d.set_item("bound", py.None())?,
            Some(b) => {
                let bd = PyDict::new(py);
                let (min, strict) = match b {
                    LowerBound::Finite => (None, false),
                    LowerBound::AtLeast(x) => (Some(x), false),
                    LowerBound::Above(x) => (Some(x), true),
                };
                bd.set_item("min", min)?;
                bd.set_item("strict", strict)?;
                d.set_item("bound", bd)?;
            }
        }
        list.append(d)?;
    }
    out.set_item("params", list)?;
    Ok(out)
}
