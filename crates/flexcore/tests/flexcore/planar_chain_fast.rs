//! The planar chain's fast assembly (constant blocks computed once, active columns only,
//! payloads folded into the next body) against the reference assembly it replaces in the hot
//! path (`PlanarChain::*_reference`, the term-by-term formulas over the full width of `q`).
//!
//! The two sum the same terms in different orders, so they agree to rounding: the tolerance
//! 1e-13 of the largest entry (at least 1) is ~500 ulp, room for the dozen-term sums of a
//! three-link chain; a missing or wrong term shows up at 1e-3 or more.
#![allow(clippy::needless_range_loop)]

use crate::support::{clamped_free_modal as modal, rel_diff, SplitMix};
use flexcore::model::chain_link::Link;
use flexcore::model::flexible_joint::{ElasticJoint, FlexibleJointArm};
use flexcore::model::planar_chain::PlanarChain;
use flexcore::model::spd::solve_spd_in_place;
use flexcore::Mechanism;
use nalgebra::DMatrix;
use num_dual::Dual64;

const TOL: f64 = 1e-13;

/// Chains covering every branch of the assembly: one flexible link, the two-link flexible
/// example, a rigid two-link arm with payloads, a mixed three-link chain (flexible, rigid,
/// flexible; passive middle joint; payloads everywhere; oblique gravity) and one where a
/// flexible link follows a rigid one with no payload at the end.
fn chains() -> Vec<(&'static str, PlanarChain)> {
    vec![
        (
            "one flexible link",
            PlanarChain::new(
                vec![Link::flexible(modal(1.2, 0.8, 12.0, 4, 0.02))
                    .with_joint_inertia(0.15)
                    .with_tip(0.3, 0.004)
                    .with_friction(0.05)],
                [0.7, -9.81],
            )
            .unwrap(),
        ),
        (
            "two flexible links",
            PlanarChain::new(
                vec![
                    Link::flexible(modal(1.0, 1.0, 50.0, 2, 0.01)).with_joint_inertia(0.1),
                    Link::flexible(modal(0.8, 0.8, 25.0, 2, 0.01))
                        .with_joint_inertia(0.05)
                        .with_tip(0.1, 0.0),
                ],
                [0.0, -9.81],
            )
            .unwrap(),
        ),
        (
            "rigid two-link",
            PlanarChain::new(
                vec![
                    Link::rigid(1.3, 0.8, 0.35, 0.07)
                        .with_tip(0.2, 0.01)
                        .with_friction(0.1),
                    Link::rigid(0.9, 1.1, 0.55, 0.11)
                        .with_tip(0.3, 0.02)
                        .passive(),
                ],
                [0.0, -9.81],
            )
            .unwrap(),
        ),
        (
            "mixed three-link",
            PlanarChain::new(
                vec![
                    Link::flexible(modal(1.0, 1.0, 15.0, 2, 0.03))
                        .with_joint_inertia(0.1)
                        .with_tip(0.2, 0.003)
                        .with_friction(0.2),
                    Link::rigid(0.7, 0.6, 0.25, 0.02)
                        .with_tip(0.1, 0.001)
                        .with_friction(0.2)
                        .passive(),
                    Link::flexible(modal(0.8, 0.6, 6.0, 3, 0.03))
                        .with_joint_inertia(0.02)
                        .with_tip(0.15, 0.002)
                        .with_friction(0.2),
                ],
                [1.5, -9.81],
            )
            .unwrap(),
        ),
        (
            "rigid then flexible, no end payload",
            PlanarChain::new(
                vec![
                    Link::rigid(0.5, 0.4, 0.2, 0.01).with_tip(0.05, 0.0),
                    Link::flexible(modal(0.9, 0.7, 8.0, 3, 0.0)).with_joint_inertia(0.01),
                ],
                [-2.0, 0.0],
            )
            .unwrap(),
        ),
    ]
}

fn state(rng: &mut SplitMix, chain: &PlanarChain) -> (Vec<f64>, Vec<f64>) {
    let n = chain.n_links();
    let q = (0..chain.nq())
        .map(|i| {
            if i < n {
                rng.uniform(-3.2, 3.2)
            } else {
                rng.uniform(-0.05, 0.05)
            }
        })
        .collect();
    let qd = (0..chain.nq()).map(|_| rng.uniform(-3.0, 3.0)).collect();
    (q, qd)
}

/// `M`, `h` and `qdd` of the fast path (the `Mechanism` calls and the one-pass
/// `mass_and_bias`) equal the reference assembly to `TOL`; `M` comes out exactly symmetric.
#[test]
fn fast_assembly_equals_the_reference() {
    let mut rng = SplitMix::new(41);
    for (name, chain) in chains() {
        let nq = chain.nq();
        let mut data = chain.make_data::<f64>();
        let mut worst: f64 = 0.0;
        for _ in 0..300 {
            let (q, qd) = state(&mut rng, &chain);
            let (mut m_fast, mut m_ref) = (DMatrix::zeros(nq, nq), DMatrix::zeros(nq, nq));
            chain.mass_matrix(&mut data, &q, &mut m_fast);
            chain.mass_matrix_reference(&q, &mut m_ref);
            assert_eq!(m_fast, m_fast.transpose(), "{name}: M not symmetric");
            let (mut h_fast, mut h_ref) = (vec![0.0; nq], vec![0.0; nq]);
            chain.bias(&mut data, &q, &qd, &mut h_fast);
            chain.bias_reference(&q, &qd, &mut h_ref);
            let (mut m_one, mut h_one) = (DMatrix::zeros(nq, nq), vec![0.0; nq]);
            chain.mass_and_bias(&mut data, &q, &qd, &mut m_one, &mut h_one);
            assert_eq!(
                (&m_one, &h_one),
                (&m_fast, &h_fast),
                "{name}: one pass differs"
            );
            let u: Vec<f64> = (0..chain.nu()).map(|_| rng.uniform(-5.0, 5.0)).collect();
            let (mut a_fast, mut a_ref) = (vec![0.0; nq], vec![0.0; nq]);
            chain
                .forward_dynamics(&mut data, &q, &qd, &u, &mut a_fast)
                .unwrap();
            chain
                .forward_dynamics_reference(&q, &qd, &u, &mut a_ref)
                .unwrap();
            let e = [
                rel_diff(m_fast.as_slice(), m_ref.as_slice()),
                rel_diff(&h_fast, &h_ref),
                rel_diff(&a_fast, &a_ref),
            ];
            worst = e.iter().fold(worst, |w, &v| w.max(v));
            // The solve multiplies the rounding of M and h by cond(M) (up to ~1e3 here).
            assert!(
                e[0] < TOL && e[1] < TOL && e[2] < 10.0 * TOL,
                "{name}: M, h, qdd differ by {e:?}"
            );
        }
        eprintln!("{name}: fast vs reference, largest relative difference {worst:.1e}");
    }
}

/// Dual numbers through the fast path give the reference path's derivatives (the
/// linearization and the implicit integrator's Jacobian see the same model either way).
#[test]
fn fast_assembly_derivatives_equal_the_reference() {
    let mut rng = SplitMix::new(43);
    for (name, chain) in chains() {
        let nq = chain.nq();
        let mut data = chain.make_data::<Dual64>();
        for k in 0..2 * nq {
            let (q, qd) = state(&mut rng, &chain);
            let seed = |v: &[f64], off: usize| -> Vec<Dual64> {
                v.iter()
                    .enumerate()
                    .map(|(i, &x)| Dual64::new(x, if i + off == k { 1.0 } else { 0.0 }))
                    .collect()
            };
            let (q, qd) = (seed(&q, 0), seed(&qd, nq));
            let u = vec![Dual64::new(0.7, 0.0); chain.nu()];
            let zero = Dual64::new(0.0, 0.0);
            let (mut fast, mut reference) = (vec![zero; nq], vec![zero; nq]);
            chain
                .forward_dynamics(&mut data, &q, &qd, &u, &mut fast)
                .unwrap();
            chain
                .forward_dynamics_reference(&q, &qd, &u, &mut reference)
                .unwrap();
            let (df, dr): (Vec<f64>, Vec<f64>) = fast
                .iter()
                .zip(&reference)
                .map(|(a, b)| (a.eps, b.eps))
                .unzip();
            let e = rel_diff(&df, &dr);
            assert!(e < 1e-11, "{name}: d qdd / d x[{k}] differs by {e:e}");
        }
    }
}

/// The flexible-joint arm's one-pass forward dynamics equals the Mechanism calls it is built
/// from, solved densely: `[M 0; 0 J] qdd = [-h - tau; u + tau - B_m qd2]`.
#[test]
fn flexible_joint_arm_equals_its_two_pass_form() {
    let chain = PlanarChain::new(
        vec![
            Link::rigid(1.0, 0.8, 0.4, 0.05).with_friction(0.1),
            Link::rigid(0.6, 0.6, 0.3, 0.02).with_tip(0.2, 0.001),
        ],
        [0.0, -9.81],
    )
    .unwrap();
    let joints = vec![
        ElasticJoint {
            motor_inertia: 0.3,
            stiffness: 80.0,
            damping: 0.5,
            motor_friction: 0.05,
        },
        ElasticJoint::new(0.1, 40.0),
    ];
    let arm = FlexibleJointArm::new(chain, joints).unwrap();
    let nq = arm.nq();
    let mut data = arm.make_data::<f64>();
    let mut rng = SplitMix::new(47);
    for _ in 0..200 {
        let q: Vec<f64> = (0..nq).map(|_| rng.uniform(-3.2, 3.2)).collect();
        let qd: Vec<f64> = (0..nq).map(|_| rng.uniform(-3.0, 3.0)).collect();
        let u: Vec<f64> = (0..arm.nu()).map(|_| rng.uniform(-5.0, 5.0)).collect();
        let mut qdd = vec![0.0; nq];
        arm.forward_dynamics(&mut data, &q, &qd, &u, &mut qdd)
            .unwrap();
        let (mut m, mut h, mut b) = (
            DMatrix::zeros(nq, nq),
            vec![0.0; nq],
            DMatrix::zeros(nq, arm.nu()),
        );
        arm.mass_matrix(&mut data, &q, &mut m);
        arm.bias(&mut data, &q, &qd, &mut h);
        arm.input_matrix(&mut data, &q, &mut b);
        let rhs = nalgebra::DVector::from_iterator(
            nq,
            (0..nq).map(|i| (0..arm.nu()).map(|j| b[(i, j)] * u[j]).sum::<f64>() - h[i]),
        );
        let want = m.lu().solve(&rhs).unwrap();
        let e = rel_diff(&qdd, want.as_slice());
        assert!(e < 1e-12, "flexible-joint qdd differs by {e:e}");
    }
}

/// The chain's flat Cholesky solve gives `solve_spd_in_place`'s bits and errors: on the mass
/// matrices of every test chain, on random SPD matrices of 1..12 rows (past the 8-term blocks
/// of the dot product), and on indefinite and non-finite ones.
#[test]
fn flat_solve_is_solve_spd_in_place_bit_for_bit() {
    let mut rng = SplitMix::new(53);
    let mut cases: Vec<DMatrix<f64>> = Vec::new();
    for (_, chain) in chains() {
        let (q, _) = state(&mut rng, &chain);
        let mut m = DMatrix::zeros(chain.nq(), chain.nq());
        chain.mass_matrix(&mut chain.make_data(), &q, &mut m);
        cases.push(m);
    }
    for n in 1..=12 {
        let a = DMatrix::from_fn(n, n, |_, _| rng.uniform(-1.0, 1.0));
        cases.push(&a * a.transpose() + DMatrix::identity(n, n) * 0.1);
    }
    cases.push(DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]));
    cases.push(DMatrix::from_row_slice(
        2,
        2,
        &[f64::INFINITY, 1.0, 1.0, 3.0],
    ));
    for m in cases {
        let n = m.nrows();
        let b: Vec<f64> = (0..n).map(|_| rng.uniform(-2.0, 2.0)).collect();
        let (mut m1, mut b1) = (m.clone(), b.clone());
        let (mut m2, mut b2) = (m.clone(), b.clone());
        let r1 = PlanarChain::solve_mass(&mut m1, &mut b1);
        let r2 = solve_spd_in_place(&mut m2, &mut b2);
        assert_eq!(r1, r2, "{m}");
        if r1.is_ok() {
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&b1), bits(&b2), "{m}");
        }
    }
}
