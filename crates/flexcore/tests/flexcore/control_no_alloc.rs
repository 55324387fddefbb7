//! No controller allocates in `control()`: the counting global allocator of [`crate::support`]
//! (per thread: `control()` runs on the test's thread) watches 2000 calls of each controller's
//! instance (after `instance()` and `reset`), at states that move around.

use flexcore::control::{
    CollocatedPfl, ComputedTorque, Controller, EnergySwingUp, FlexibleJointBackstepping,
    FlexibleJointParams, JointPd, LuenbergerObserver, NonCollocatedPfl, ObserverSpec, Reference,
    Saturated, SeedBackstepping, Shaper, SingularPolicy, StateFeedback, SwitchCondition, Switching,
};
use flexcore::model::two_link::{TwoLinkArm, TwoLinkParams};
use std::f64::consts::PI;
use std::sync::Arc;

use crate::support::allocations;

fn count(name: &str, c: &dyn Controller) {
    let mut inst = c.instance();
    let nx = c.nx();
    let mut u = vec![0.0; c.nu()];
    let mut x = vec![0.0; nx];
    inst.reset(3, &x);
    let before = allocations();
    for k in 0..2000 {
        let t = k as f64 * 1e-3;
        for (i, v) in x.iter_mut().enumerate() {
            *v =
                0.5 * (t * (i as f64 + 1.0)).sin() + if i == 0 { PI * (k % 2) as f64 } else { 0.0 };
        }
        inst.control(k, t, &x, &mut u);
    }
    let after = allocations();
    assert_eq!(
        after - before,
        0,
        "{name} allocated {} times",
        after - before
    );
}

#[test]
fn no_controller_allocates_in_control() {
    let acro = TwoLinkArm::new(TwoLinkParams::spong1995()).unwrap();
    let mut p = TwoLinkParams::spong1995();
    p.actuated = [true, true];
    let full = TwoLinkArm::new(p).unwrap();
    let quintic = Reference::quintic(vec![0.0, 0.0], vec![1.0, -1.0], 0.0, 1.0).unwrap();
    let shaped = Reference::shaped(quintic.clone(), Shaper::zvd(10.0, 0.05).unwrap());
    let pwl = Reference::piecewise_linear(vec![0.0, 0.5, 1.0], vec![0.0, 0.0, 1.0, 1.0, 0.0, 0.5])
        .unwrap();

    count(
        "JointPd",
        &JointPd::new(full.clone(), pwl, vec![10.0; 2], vec![1.0; 2], true).unwrap(),
    );
    count(
        "ComputedTorque",
        &ComputedTorque::new(full.clone(), shaped, vec![10.0; 2], vec![5.0; 2]).unwrap(),
    );
    let one = Reference::sinusoid(vec![0.0], vec![0.5], vec![2.0], vec![0.0]).unwrap();
    count(
        "CollocatedPfl",
        &CollocatedPfl::new(acro.clone(), one.clone(), vec![10.0], vec![5.0]).unwrap(),
    );
    count(
        "NonCollocatedPfl",
        &NonCollocatedPfl::new(
            acro.clone(),
            one,
            vec![10.0],
            vec![5.0],
            1e-9,
            SingularPolicy::ZeroAndReport,
        )
        .unwrap(),
    );
    let swing: Arc<dyn Controller> =
        Arc::new(EnergySwingUp::new(acro.clone(), &[PI, 0.0], 20.0, 5.0, 10.0, 20.0).unwrap());
    count("EnergySwingUp", swing.as_ref());
    let lqr: Arc<dyn Controller> = Arc::new(
        StateFeedback::new(
            4,
            1,
            vec![-266.0, -107.0, -115.0, -54.0],
            vec![PI, 0.0, 0.0, 0.0],
            vec![0.0],
            vec![-20.0],
            vec![20.0],
            vec![true, true, false, false],
        )
        .unwrap(),
    );
    let region = SwitchCondition::quadratic(
        vec![PI, 0.0, 0.0, 0.0],
        (0..16)
            .map(|i| if i % 5 == 0 { 1.0 } else { 0.1 })
            .collect(),
        vec![true, true, false, false],
        0.3,
    )
    .unwrap();
    count(
        "Switching",
        &Switching::new(swing.clone(), lqr, region).unwrap(),
    );
    count("Saturated", &Saturated::symmetric(swing, 5.0).unwrap());
    count(
        "SeedBackstepping",
        &SeedBackstepping::new(acro, 1.0, 1.0, 10.0, 10.0).unwrap(),
    );
    count(
        "FlexibleJointBackstepping",
        &FlexibleJointBackstepping::new(
            FlexibleJointParams {
                link_inertia: 1.0,
                motor_inertia: 0.1,
                stiffness: 50.0,
                mgl: 5.0,
            },
            [2.0, 3.0, 4.0, 5.0],
            0.5,
        )
        .unwrap(),
    );
    let mut spec = ObserverSpec::full_order(
        4,
        1,
        2,
        (0..16)
            .map(|i| if i % 5 == 0 { -1.0 } else { 0.1 })
            .collect(),
        vec![0.0, 0.0, 1.0, 0.5],
        vec![1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0],
        vec![1.0; 8],
        vec![1.0, 2.0, 0.5, 0.3],
        0.005,
    );
    spec.noise_std = vec![0.01, 0.02];
    spec.wrap = vec![true, true, false, false];
    spec.u_max = vec![3.0];
    count(
        "LuenbergerObserver",
        &LuenbergerObserver::new(spec).unwrap(),
    );
}
