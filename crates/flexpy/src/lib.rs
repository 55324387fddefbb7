//! Python bindings of flexcore: the native module `flexarm._flexpy`.
//!
//! A thin layer: argument conversion and checks, errors mapped to Python exceptions, the
//! interpreter released during rollouts. No physics lives here.

// Closed-form models have a unit workspace (`Data = ()`); the generic dispatch still binds it.
#![allow(clippy::let_unit_value)]

mod controller;
mod controllers_lib;
mod convert;
mod errors;
mod model;
mod rollout;
mod spec;

use pyo3::prelude::*;

#[pymodule]
fn _flexpy(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("NumericalError", py.get_type::<errors::NumericalError>())?;
    m.add("InternalError", py.get_type::<errors::InternalError>())?;
    m.add_class::<model::Model>()?;
    m.add_class::<controller::Controller>()?;
    m.add_function(wrap_pyfunction!(model::two_link_arm, m)?)?;
    m.add_function(wrap_pyfunction!(model::flexible_link, m)?)?;
    m.add_function(wrap_pyfunction!(model::planar_chain, m)?)?;
    m.add_function(wrap_pyfunction!(model::flexible_joint_arm, m)?)?;
    m.add_function(wrap_pyfunction!(model::modal_parts, m)?)?;
    m.add_function(wrap_pyfunction!(controller::zero_input, m)?)?;
    m.add_function(wrap_pyfunction!(controller::open_loop, m)?)?;
    m.add_function(wrap_pyfunction!(controller::state_feedback, m)?)?;
    m.add_class::<controllers_lib::PyReference>()?;
    m.add_class::<controllers_lib::PyShaper>()?;
    m.add_class::<controllers_lib::PySwitchCondition>()?;
    m.add_function(wrap_pyfunction!(controllers_lib::joint_pd, m)?)?;
    m.add_function(wrap_pyfunction!(controllers_lib::computed_torque, m)?)?;
    m.add_function(wrap_pyfunction!(controllers_lib::collocated_pfl, m)?)?;
    m.add_function(wrap_pyfunction!(controllers_lib::non_collocated_pfl, m)?)?;
    m.add_function(wrap_pyfunction!(controllers_lib::energy_swing_up, m)?)?;
    m.add_function(wrap_pyfunction!(
        controllers_lib::swing_up_target_energy,
        m
    )?)?;
    m.add_function(wrap_pyfunction!(controllers_lib::saturated, m)?)?;
    m.add_function(wrap_pyfunction!(controllers_lib::switching, m)?)?;
    m.add_function(wrap_pyfunction!(controllers_lib::seed_backstepping, m)?)?;
    m.add_function(wrap_pyfunction!(
        controllers_lib::flexible_joint_backstepping,
        m
    )?)?;
    m.add_function(wrap_pyfunction!(controllers_lib::luenberger_observer, m)?)?;
    m.add_function(wrap_pyfunction!(rollout::rollout, m)?)?;
    m.add_function(wrap_pyfunction!(rollout::recorded_bytes, m)?)?;
    m.add_function(wrap_pyfunction!(rollout::split_output, m)?)?;
    m.add_function(wrap_pyfunction!(rollout::output_labels, m)?)?;
    Ok(())
}
