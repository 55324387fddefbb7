//! No controller allocates in `control()`: the counting global allocator of [`crate::support`]
//! (per thread: `control()` runs on the test's thread) watches 2000 calls of each controller's
//! instance (after `instance()` and `reset`), at states that move around.

use flexcore::control::{
    AntiWindup, Channel, CollocatedPfl, ComputedTorque, Controller, Disturbance, Disturbed,
    EnergySwingUp, FlexibleJointBackstepping, FlexibleJointParams, JointPd, Lqi,
    LuenbergerObserver, NonCollocatedPfl, ObserverSpec, OutputLinearization, Pid, Reference,
    Saturated, SeedBackstepping, Shaper, Signal, SingularPolicy, StateFeedback, SwitchCondition,
    Switching, TrajectoryTracking,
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

/// The tip-tracking family (issue 16): trajectory tracking with a time-varying gain, LQI,
/// PID (filtered and measured rates), the disturbance wrapper (steps, pulses, noise on both
/// channels) and output linearization.
#[test]
fn tracking_controllers_do_not_allocate_in_control() {
    let (nx, nu, n) = (4, 2, 50);
    let x_d: Vec<f64> = (0..n * nx).map(|i| (i as f64 * 0.01).sin()).collect();
    let u_ff: Vec<f64> = (0..n * nu).map(|i| (i as f64 * 0.02).cos()).collect();
    let gain: Vec<f64> = (0..n * nu * nx).map(|i| 1.0 + (i % 7) as f64).collect();
    let inf = vec![f64::INFINITY; nu];
    let ninf = vec![f64::NEG_INFINITY; nu];
    count(
        "TrajectoryTracking",
        &TrajectoryTracking::new(
            nx,
            nu,
            -0.3,
            0.02,
            x_d,
            u_ff,
            gain,
            vec![-3.0; nu],
            vec![3.0; nu],
        )
        .unwrap(),
    );
    count(
        "Lqi",
        &Lqi::new(
            nx,
            nu,
            1,
            vec![1.0; nu * nx],
            vec![2.0; nu],
            vec![1.0, 0.0, 0.5, 0.0],
            vec![0.0; nx],
            vec![0.3],
            vec![0.0; nu],
            vec![-1.0; nu],
            vec![1.0; nu],
            AntiWindup::Clamp,
        )
        .unwrap(),
    );
    let c = vec![1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0];
    let c_rate = vec![0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0];
    for rate in [None, Some(c_rate)] {
        count(
            "Pid",
            &Pid::new(
                nx,
                nu,
                c.clone(),
                rate,
                vec![0.5, -0.5],
                vec![10.0; nu],
                vec![5.0; nu],
                vec![1.0; nu],
                vec![0.01; nu],
                vec![0.0; nu],
                vec![-2.0; nu],
                vec![2.0; nu],
                AntiWindup::Clamp,
            )
            .unwrap(),
        );
    }
    let inner: Arc<dyn Controller> = Arc::new(
        StateFeedback::new(
            nx,
            nu,
            vec![1.0; nu * nx],
            vec![0.0; nx],
            vec![0.0; nu],
            ninf,
            inf,
            vec![false; nx],
        )
        .unwrap(),
    );
    let items = vec![
        Disturbance {
            channel: Channel::Input,
            index: 1,
            signal: Signal::Step {
                t_on: 0.5,
                amplitude: 0.2,
            },
        },
        Disturbance {
            channel: Channel::Measurement,
            index: 2,
            signal: Signal::Pulse {
                t_on: 0.2,
                duration: 0.1,
                amplitude: 1.0,
            },
        },
        Disturbance {
            channel: Channel::Input,
            index: 0,
            signal: Signal::Noise {
                std: 0.1,
                bandwidth: 50.0,
            },
        },
        Disturbance {
            channel: Channel::Measurement,
            index: 0,
            signal: Signal::Noise {
                std: 0.01,
                bandwidth: 200.0,
            },
        },
    ];
    count("Disturbed", &Disturbed::new(inner, items, 7).unwrap());
    let mut p = TwoLinkParams::spong1995();
    p.actuated = [true, true];
    let full = TwoLinkArm::new(p).unwrap();
    let quintic = Reference::quintic(vec![0.0, 0.0], vec![1.0, -1.0], 0.0, 1.0).unwrap();
    count(
        "OutputLinearization",
        &OutputLinearization::new(
            full,
            vec![1.0, 0.0, 0.3, 1.0],
            quintic,
            vec![100.0; 2],
            vec![20.0; 2],
        )
        .unwrap(),
    );
}
