//! The per-joint drive layer (`flexcore::model::joint_extras`): the single flexible link's
//! hub drive against a second implementation (the planar chain's joint drive on the same
//! link), the fast path and SIMD eligibility kept without a drive, and no allocation with one.

use flexcore::model::chain_link::Link;
use flexcore::model::flexible_joint::{ElasticJoint, FlexibleJointArm};
use flexcore::model::flexible_link::{FlexibleLink, FLEXIBLE_LINK};
use flexcore::model::joint_extras::JointDrive;
use flexcore::model::planar_chain::{PlanarChain, PLANAR_CHAIN};
use flexcore::model::{friction::JointFriction, limits::JointLimit, motor::DcMotor, preset};
use flexcore::schema::{Params, Value};
use flexcore::Mechanism;
use nalgebra::DMatrix;
use num_dual::Dual64;

use crate::alloc_free::{count_hot_path, state};
use crate::support::SplitMix;

/// Every drive term on: gear, rotor, friction, a damped stop, a voltage-driven motor.
fn drive() -> Vec<(&'static str, Value)> {
    vec![
        ("gear", Value::Real(3.0)),
        ("rotor_inertia", Value::Real(0.01)),
        ("coulomb", Value::Real(0.2)),
        ("stribeck", Value::Real(0.1)),
        ("limit_upper", Value::Real(0.3)),
        ("limit_stiffness", Value::Real(1e3)),
        ("limit_damping", Value::Real(1.0)),
        ("torque_constant", Value::Real(0.2)),
        ("back_emf", Value::Real(0.15)),
        ("resistance", Value::Real(2.0)),
    ]
}

fn classic_with(changes: &[(&str, Value)]) -> FlexibleLink {
    let mut p = preset("flexible_link", "classic").unwrap();
    for (k, v) in changes {
        p.set(k, v.clone());
    }
    FlexibleLink::from_params(&FLEXIBLE_LINK.resolve(&p, "").unwrap()).unwrap()
}

/// The classic link as a one-link chain (no centrifugal stiffening in either), with `drive`.
fn pair(drive: &[(&str, Value)]) -> (FlexibleLink, PlanarChain) {
    let mut single: Vec<(&str, Value)> = vec![
        ("centrifugal_stiffening", Value::Bool(false)),
        ("hub_friction", Value::Real(0.05)),
        ("input_type", Value::Choice("voltage".into())),
    ];
    single.extend(drive.iter().cloned());
    let link = classic_with(&single);
    let mut table = Params::new()
        .with("body", Value::Choice("flexible".into()))
        .with("length", Value::Real(1.0))
        .with("linear_density", Value::Real(1.0))
        .with("flexural_rigidity", Value::Real(10.0))
        .with("modes", Value::Integer(3))
        .with("boundary", Value::Choice("clamped_mass".into()))
        .with("damping_ratio", Value::Real(0.01))
        .with("joint_inertia", Value::Real(0.1))
        .with("tip_mass", Value::Real(0.1))
        .with("joint_friction", Value::Real(0.05));
    for (k, v) in drive {
        table.set(k, v.clone());
    }
    let p = Params::new()
        .with("links", Value::Tables(vec![table]))
        .with("gravity", Value::Vector2([0.0, 0.0]))
        .with("input_type", Value::Choice("voltage".into()));
    let chain = PlanarChain::from_params(&PLANAR_CHAIN.resolve(&p, "").unwrap()).unwrap();
    (link, chain)
}

fn close(a: f64, b: f64, scale: f64) -> bool {
    (a - b).abs() <= 1e-10 * scale.max(1.0)
}

#[test]
fn hub_drive_equals_the_chain_joint_drive_on_the_same_link() {
    // Two implementations of the link (closed form, and the chain's general assembly) carry
    // the same layer; with every term on they agree as the plain models do (1e-10), at states
    // inside the stop and outside it; the link's fast path with the drive folded in is its
    // dense assembly to rounding (1e-12).
    let (link, chain) = pair(&drive());
    assert!(link.fast_path().is_some() && link.as_flexible_link().is_none());
    let nq = link.nq();
    assert_eq!(chain.nq(), nq);
    let (mut dl, mut dc) = (link.make_data::<f64>(), chain.make_data::<f64>());
    let mut rng = SplitMix::new(12);
    for k in 0..8 {
        let mut q: Vec<f64> = (0..nq).map(|_| 0.2 * rng.uniform(-1.0, 1.0)).collect();
        let qd: Vec<f64> = (0..nq).map(|_| rng.uniform(-1.0, 1.0)).collect();
        if k % 2 == 0 {
            q[0] = 0.35; // 0.05 rad into the stop
        }
        let u = [rng.uniform(-5.0, 5.0)];
        let (mut a, mut b) = (vec![0.0; nq], vec![0.0; nq]);
        link.forward_dynamics(&mut dl, &q, &qd, &u, &mut a).unwrap();
        chain
            .forward_dynamics(&mut dc, &q, &qd, &u, &mut b)
            .unwrap();
        let mut dense = vec![0.0; nq];
        link.forward_dynamics_dense(&mut dl, &q, &qd, &u, &mut dense)
            .unwrap();
        let scale = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for i in 0..nq {
            assert!(close(a[i], b[i], scale), "qdd[{i}]: {} vs {}", a[i], b[i]);
            assert!((a[i] - dense[i]).abs() <= 1e-12 * scale.max(1.0), "{i}");
        }
        let (mut ml, mut mc) = (DMatrix::zeros(nq, nq), DMatrix::zeros(nq, nq));
        link.mass_matrix(&mut dl, &q, &mut ml);
        chain.mass_matrix(&mut dc, &q, &mut mc);
        assert!((&ml - &mc).amax() <= 1e-12 * ml.amax());
        let (mut bl, mut bc) = (DMatrix::zeros(nq, 1), DMatrix::zeros(nq, 1));
        link.input_matrix(&mut dl, &q, &mut bl);
        chain.input_matrix(&mut dc, &q, &mut bc);
        assert_eq!(bl, bc);
        assert_eq!(bl[(0, 0)], 3.0 * 0.2 / 2.0);
        let (el, ec) = (
            link.energy(&mut dl, &q, &qd),
            chain.energy(&mut dc, &q, &qd),
        );
        assert!(close(el.total(), ec.total(), el.total().abs()));
        let (pl, pc) = (
            link.dissipated_power(&mut dl, &q, &qd),
            chain.dissipated_power(&mut dc, &q, &qd),
        );
        assert!(close(pl, pc, pl.abs()), "{pl} vs {pc}");
    }
}

#[test]
fn the_lanes_stay_without_a_drive() {
    let plain = classic_with(&[]);
    assert!(plain.fast_path().is_some());
    assert!(plain.as_flexible_link().is_some());
    assert!(plain.actuation().is_none() && plain.extras().is_none());
    // Each dynamic term alone keeps the (exact) fast path and leaves the SIMD lanes.
    for term in drive() {
        if matches!(term.0, "limit_stiffness" | "limit_damping") {
            continue; // no stop without a limit
        }
        let link = classic_with(std::slice::from_ref(&term));
        assert!(link.fast_path().is_some(), "{}", term.0);
        let lanes = link.as_flexible_link().is_some();
        let expect = matches!(term.0, "torque_constant" | "back_emf" | "resistance");
        assert_eq!(lanes, expect, "{}", term.0);
    }
    // An input limit is the engine's: the fast path stays, the SIMD lanes (which apply no
    // limit) do not.
    let limited = classic_with(&[("input_max", Value::Real(1.0))]);
    assert!(limited.fast_path().is_some());
    assert!(limited.as_flexible_link().is_none());
    assert_eq!(limited.actuation().unwrap().upper, vec![1.0]);
}

#[test]
fn drives_do_not_allocate_in_the_hot_path() {
    let (link, chain) = pair(&drive());
    let d = JointDrive {
        gear: 2.0,
        rotor_inertia: 0.01,
        friction: JointFriction {
            coulomb: 0.2,
            ..JointFriction::NONE
        },
        limit: JointLimit {
            upper: 0.01,
            ..JointLimit::NONE
        },
        motor: Some(DcMotor {
            torque_constant: 0.1,
            back_emf: 0.1,
            resistance: 1.0,
        }),
        ..JointDrive::NONE
    };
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
    .unwrap()
    .with_drives(&[d, d], 0)
    .unwrap();
    assert!(!arm.extras().is_none());
    assert_eq!(count_hot_path::<_, f64>(&link, &state(link.nq())), 0);
    assert_eq!(count_hot_path::<_, Dual64>(&link, &state(link.nq())), 0);
    assert_eq!(count_hot_path::<_, f64>(&chain, &state(chain.nq())), 0);
    assert_eq!(count_hot_path::<_, Dual64>(&chain, &state(chain.nq())), 0);
    assert_eq!(count_hot_path::<_, f64>(&arm, &state(arm.nq())), 0);
    assert_eq!(count_hot_path::<_, Dual64>(&arm, &state(arm.nq())), 0);
}

#[test]
fn flexible_joint_drive_acts_on_the_motor_and_the_link() {
    // Gear and rotor on the motor angle (q[n + i]), friction and stops on the link angle.
    let d = JointDrive {
        gear: 4.0,
        rotor_inertia: 0.002,
        friction: JointFriction {
            coulomb: 0.3,
            ..JointFriction::NONE
        },
        limit: JointLimit {
            upper: 0.2,
            ..JointLimit::NONE
        },
        ..JointDrive::NONE
    };
    let joint = ElasticJoint::new(0.05, 20.0);
    let plain = FlexibleJointArm::single_link(1.0, 0.5, 0.25, 0.02, [0.0, 0.0], joint).unwrap();
    let driven = plain.clone().with_drives(&[d], 0).unwrap();
    let (q, qd) = ([0.25, 0.1], [0.5, -0.2]);
    let (mut dp, mut dd) = (plain.make_data::<f64>(), driven.make_data::<f64>());
    let (mut mp, mut md) = (DMatrix::zeros(2, 2), DMatrix::zeros(2, 2));
    plain.mass_matrix(&mut dp, &q, &mut mp);
    driven.mass_matrix(&mut dd, &q, &mut md);
    assert_eq!(md[(1, 1)], 0.05 + 16.0 * 0.002);
    assert_eq!(md[(0, 0)], mp[(0, 0)]);
    let (mut hp, mut hd) = ([0.0; 2], [0.0; 2]);
    plain.bias(&mut dp, &q, &qd, &mut hp);
    driven.bias(&mut dd, &q, &qd, &mut hd);
    let stop = 1e4 * 0.05;
    let expect = hp[0] + 0.3 * (0.5f64 / 1e-3).tanh() + stop;
    assert!((hd[0] - expect).abs() <= 1e-12 * expect.abs());
    assert_eq!(hd[1], hp[1]);
    // qdd from the layer's generic path equals M^-1 (B u - h) with the layer's own M, h, B.
    let u = [0.7];
    let mut qdd = [0.0; 2];
    driven
        .forward_dynamics(&mut dd, &q, &qd, &u, &mut qdd)
        .unwrap();
    let mut b = DMatrix::zeros(2, 1);
    driven.input_matrix(&mut dd, &q, &mut b);
    assert_eq!(b[(1, 0)], 4.0);
    let rhs = nalgebra::DVector::from_fn(2, |i, _| b[(i, 0)] * u[0] - hd[i]);
    let exact = md.clone().lu().solve(&rhs).unwrap();
    for i in 0..2 {
        assert!((qdd[i] - exact[i]).abs() <= 1e-12 * exact.amax(), "{i}");
    }
}
