//! The hot path allocates nothing: the counting global allocator of [`crate::support`] (per
//! thread, so parallel tests do not interfere) must see zero allocations in `forward_dynamics`,
//! `mass_matrix`, `bias`, `energy` and `output` once the workspace exists.

use flexcore::beam::{BoundaryCondition, UniformBeam};
use flexcore::model::chain_link::Link;
use flexcore::model::flexible_joint::{ElasticJoint, FlexibleJointArm};
use flexcore::model::flexible_link::{FlexibleLink, FlexibleLinkParams};
use flexcore::model::planar_chain::PlanarChain;
use flexcore::{Mechanism, OutputKind};
use nalgebra::DMatrix;
use num_dual::Dual64;

use crate::support::allocations;

/// Calls every hot method `reps` times on preallocated buffers; returns the allocation count.
pub(crate) fn count_hot_path<M: Mechanism, T: flexcore::Real>(m: &M, x: &[f64]) -> usize {
    let nq = m.nq();
    let mut data = m.make_data::<T>();
    let q: Vec<T> = x[..nq].iter().map(|&v| T::c(v)).collect();
    let qd: Vec<T> = x[nq..].iter().map(|&v| T::c(v)).collect();
    let u: Vec<T> = (0..m.nu()).map(|i| T::c(0.3 * i as f64 + 0.1)).collect();
    let mut qdd = vec![T::zero(); nq];
    let mut xdot = vec![T::zero(); 2 * nq];
    let xs: Vec<T> = x.iter().map(|&v| T::c(v)).collect();
    let mut mass = DMatrix::from_element(nq, nq, T::zero());
    let mut h = vec![T::zero(); nq];
    let mut out = [T::zero(); 8];
    let before = allocations();
    for _ in 0..10 {
        m.forward_dynamics(&mut data, &q, &qd, &u, &mut qdd)
            .unwrap();
        m.state_derivative(&mut data, &xs, &u, &mut xdot).unwrap();
        m.mass_matrix(&mut data, &q, &mut mass);
        m.bias(&mut data, &q, &qd, &mut h);
        let e = m.energy(&mut data, &q, &qd);
        std::hint::black_box(e.total());
        std::hint::black_box(m.dissipated_power(&mut data, &q, &qd));
        m.output(&mut data, OutputKind::TipPosition, &q, &mut out[..2]);
        m.output(
            &mut data,
            OutputKind::TIP_ANGLE,
            &q,
            &mut out[..m.n_joints()],
        );
    }
    allocations() - before
}

pub(crate) fn state(nq: usize) -> Vec<f64> {
    (0..2 * nq)
        .map(|i| 0.01 * (i as f64 + 1.0) * if i % 2 == 0 { 1.0 } else { -1.0 })
        .collect()
}

#[test]
fn hot_paths_do_not_allocate() {
    let md = UniformBeam::new(1.0, 1.0, 10.0)
        .unwrap()
        .modal_data(4, BoundaryCondition::ClampedFree, 0.02)
        .unwrap();
    let link = FlexibleLink::new(
        md.clone(),
        FlexibleLinkParams {
            hub_inertia: 0.1,
            tip_mass: 0.1,
            // The linear link: the test state is beyond the stiffened model's definite range.
            centrifugal_stiffening: false,
            ..Default::default()
        },
    )
    .unwrap();
    let second_order = FlexibleLink::new(
        md.clone(),
        FlexibleLinkParams {
            hub_inertia: 0.1,
            tip_mass: 0.1,
            second_order: true,
            ..Default::default()
        },
    )
    .unwrap();
    let chain = PlanarChain::new(
        vec![
            Link::flexible(md.clone()).with_tip(0.1, 0.001),
            Link::rigid(0.5, 0.5, 0.25, 0.01).passive(),
            Link::flexible(md),
        ],
        [0.0, -9.81],
    )
    .unwrap();
    let arm = FlexibleJointArm::new(
        PlanarChain::new(
            vec![
                Link::rigid(1.0, 1.0, 0.5, 0.1),
                Link::rigid(1.0, 1.0, 0.5, 0.1),
            ],
            [0.0, -9.81],
        )
        .unwrap(),
        vec![ElasticJoint::new(0.1, 50.0); 2],
    )
    .unwrap();
    assert_eq!(count_hot_path::<_, f64>(&link, &state(link.nq())), 0);
    assert_eq!(
        count_hot_path::<_, f64>(&second_order, &state(second_order.nq())),
        0
    );
    assert_eq!(
        count_hot_path::<_, Dual64>(&second_order, &state(second_order.nq())),
        0
    );
    assert_eq!(count_hot_path::<_, f64>(&chain, &state(chain.nq())), 0);
    assert_eq!(count_hot_path::<_, f64>(&arm, &state(arm.nq())), 0);
    assert_eq!(count_hot_path::<_, Dual64>(&link, &state(link.nq())), 0);
    assert_eq!(count_hot_path::<_, Dual64>(&chain, &state(chain.nq())), 0);
    assert_eq!(count_hot_path::<_, Dual64>(&arm, &state(arm.nq())), 0);
    // The counter works: a Vec allocates.
    let before = allocations();
    std::hint::black_box(vec![1u8; 16]);
    assert!(allocations() > before);
}

/// A whole rollout through main's engine (`rollout::run_one`, every integrator, recording)
/// allocates nothing once the stepper exists, for the two-link arm under state feedback, the
/// flexible chain, the flexible link and the flexible-joint arm.
#[test]
fn rollouts_do_not_allocate() {
    use flexcore::control::disturbance::{Channel, Disturbance, Disturbed, Signal};
    use flexcore::control::{Controller, StateFeedback, ZeroInput};
    use flexcore::integrate::{DopriOptions, IntegratorKind};
    use flexcore::model::two_link::{TwoLinkArm, TwoLinkParams};
    use flexcore::rollout::{run_one, RolloutConfig, RolloutSlot, RolloutStatus, Stepper};
    use std::sync::atomic::AtomicBool;
    use std::sync::Arc;

    fn check<M: Mechanism>(model: &M) {
        let ctrl = ZeroInput::new(model.nx(), model.nu());
        check_with(model, &ctrl, &state(model.nq()));
    }

    fn check_with<M: Mechanism>(model: &M, ctrl: &dyn Controller, x0: &[f64]) {
        let (nx, nu) = (model.nx(), model.nu());
        for kind in [
            IntegratorKind::Euler,
            IntegratorKind::SemiImplicitEuler,
            IntegratorKind::Rk4,
            IntegratorKind::DormandPrince(DopriOptions::default()),
            IntegratorKind::Rosenbrock,
        ] {
            let cfg = RolloutConfig::new(0.001, 50, kind);
            let t = cfg.n_records();
            let (mut rec_x, mut rec_u) = (vec![0.0; t * nx], vec![0.0; t * nu]);
            let mut x_final = vec![0.0; nx];
            let mut status = RolloutStatus::OK;
            let mut stepper = Stepper::new(model, kind);
            let mut instance = ctrl.instance();
            let (mut x, mut u, mut scratch) = (vec![0.0; nx], vec![0.0; nu], vec![0.0; nx]);
            let cancel = AtomicBool::new(false);
            let before = allocations();
            run_one(
                &mut stepper,
                instance.as_mut(),
                &cfg,
                0,
                x0,
                RolloutSlot {
                    x: &mut rec_x,
                    u: &mut rec_u,
                    x_final: &mut x_final,
                    status: &mut status,
                    y: &mut [],
                },
                &mut x,
                &mut u,
                &mut scratch,
                &cancel,
            );
            assert_eq!(allocations() - before, 0, "{kind:?}");
            assert_eq!(status, RolloutStatus::OK);
        }
    }
    // The closed-form two-link arm under a saturated state feedback with angle wrapping.
    let arm = TwoLinkArm::new(TwoLinkParams::seed()).unwrap();
    let feedback = StateFeedback::new(
        4,
        1,
        vec![-1000.0, -400.0, -400.0, -200.0],
        vec![std::f64::consts::PI, 0.0, 0.0, 0.0],
        vec![0.0],
        vec![-50.0],
        vec![50.0],
        vec![true, true, false, false],
    )
    .unwrap();
    check_with(&arm, &feedback, &[3.1, 0.05, 0.0, 0.0]);
    let md = UniformBeam::new(1.0, 1.0, 10.0)
        .unwrap()
        .modal_data(2, BoundaryCondition::ClampedFree, 0.02)
        .unwrap();
    check(
        &FlexibleLink::new(
            md.clone(),
            FlexibleLinkParams {
                hub_inertia: 0.1,
                ..Default::default()
            },
        )
        .unwrap(),
    );
    let chain = PlanarChain::new(
        vec![Link::flexible(md.clone()), Link::flexible(md).passive()],
        [0.0, -9.81],
    )
    .unwrap();
    check(&chain);
    // A generalized-force disturbance on a modal coordinate (the engine's extra solve).
    let forced = Disturbed::new(
        Arc::new(ZeroInput::new(chain.nx(), chain.nu())),
        vec![Disturbance {
            channel: Channel::Coordinate,
            index: 3,
            signal: Signal::Step {
                t_on: 0.0,
                amplitude: 0.5,
            },
        }],
        0,
    )
    .unwrap();
    check_with(&chain, &forced, &state(chain.nq()));
    check(
        &FlexibleJointArm::new(
            PlanarChain::new(vec![Link::rigid(1.0, 1.0, 0.5, 0.1)], [0.0, -9.81]).unwrap(),
            vec![ElasticJoint::new(0.1, 50.0)],
        )
        .unwrap(),
    );
}
