//! Python bindings of flexcore: the native module `flexarm._flexpy`.
//!
//! A thin layer: argument conversion and checks, errors mapped to Python exceptions, the
//! interpreter released during rollouts. No physics lives here.

// Closed-form models have a unit workspace (`Data = ()`); the generic dispatch still binds it.
#![allow(clippy::let_unit_value)]

mod build_info;
mod controller;
mod controllers_lib;
mod convert;
mod errors;
mod model;
mod records;
mod registry;
mod rollout;
mod shapes;
mod simulator;
mod spec;

use pyo3::prelude::*;

#[pymodule]
fn _flexpy(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    errors::register(m)?;
    m.add_class::<model::Model>()?;
    m.add_class::<controller::Controller>()?;
    m.add_class::<simulator::Simulator>()?;
    m.add_function(wrap_pyfunction!(model::model_kinds, m)?)?;
    m.add_function(wrap_pyfunction!(model::schema, m)?)?;
    m.add_function(wrap_pyfunction!(model::preset, m)?)?;
    m.add_function(wrap_pyfunction!(model::build_model, m)?)?;
    m.add_function(wrap_pyfunction!(model::modal_parts, m)?)?;
    m.add_class::<controllers_lib::PyReference>()?;
    m.add_class::<controllers_lib::PyShaper>()?;
    m.add_class::<controllers_lib::PySwitchCondition>()?;
    m.add_function(wrap_pyfunction!(
        controllers_lib::swing_up_target_energy,
        m
    )?)?;
    m.add_function(wrap_pyfunction!(registry::build_controller, m)?)?;
    m.add_function(wrap_pyfunction!(registry::controller_kinds, m)?)?;
    m.add_function(wrap_pyfunction!(registry::check_controller_params, m)?)?;
    m.add_function(wrap_pyfunction!(registry::controller_schema, m)?)?;
    m.add_function(wrap_pyfunction!(shapes::deformed_shapes, m)?)?;
    m.add_function(wrap_pyfunction!(build_info::build_info, m)?)?;
    m.add_function(wrap_pyfunction!(rollout::rollout, m)?)?;
    m.add_function(wrap_pyfunction!(rollout::recorded_bytes, m)?)?;
    m.add_function(wrap_pyfunction!(records::release_record_memory, m)?)?;
    m.add_function(wrap_pyfunction!(records::record_cache_bytes, m)?)?;
    m.add_class::<records::RecordMemory>()?;
    m.add_function(wrap_pyfunction!(rollout::rollout_settings, m)?)?;
    m.add_function(wrap_pyfunction!(rollout::split_output, m)?)?;
    m.add_function(wrap_pyfunction!(rollout::output_labels, m)?)?;
    Ok(())
}
