//! flexcore's integration tests, one test binary: one module per topic and one helper module
//! ([`support`]), so `cargo test` links once instead of once per file.
//!
//! To add a test: put it in the module of its topic, or add `tests/flexcore/<topic>.rs` and a
//! `mod <topic>;` line below. Shared helpers go in `support.rs`. A file directly in `tests/`
//! would be a separate binary (another link step): do not add one.

mod support;

mod alloc_free;
mod beam_modes;
mod control_backstepping;
mod control_computed_torque;
mod control_flexible;
mod control_intelligent;
mod control_no_alloc;
mod control_observer;
mod control_params;
mod control_pfl;
mod control_shaping;
mod control_swing_up;
mod drive_inductance;
mod exact_kinematics;
mod flexible_joint;
mod flexible_link;
mod flexible_link_fast;
mod joint_extras;
mod lanes;
mod lanes_chain;
mod lanes_flexible;
mod lanes_flexible_joint;
mod lanes_harness;
mod lanes_laws;
mod lanes_population;
mod motor_inductance;
mod planar_chain;
mod planar_chain_fast;
mod planar_chain_stiffening;
mod second_order;
mod simulator;
mod two_link;
