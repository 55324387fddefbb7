//! The general planar chain against the closed-form models, Lagrange's equations, energy and
//! power balance.
#![allow(clippy::needless_range_loop)]

use crate::support::{
    bias_from_lagrange, chain_state, clamped_free_modal as modal, power_balance, rel_diff,
    rk4_step, symmetric_positive_definite, SplitMix,
};
use flexcore::model::chain_link::Link;
use flexcore::model::flexible_link::{FlexibleLink, FlexibleLinkParams};
use flexcore::model::planar_chain::PlanarChain;
use flexcore::{Mechanism, OutputKind};
use nalgebra::DMatrix;

fn mass_and_bias<M: Mechanism>(m: &M, q: &[f64], qd: &[f64]) -> (DMatrix<f64>, Vec<f64>) {
    let mut d = m.make_data::<f64>();
    let mut mm = DMatrix::zeros(m.nq(), m.nq());
    m.mass_matrix(&mut d, q, &mut mm);
    let mut h = vec![0.0; m.nq()];
    m.bias(&mut d, q, qd, &mut h);
    (mm, h)
}

/// n = 1: the chain equals the closed-form flexible link in `M`, `h` and the energies to 1e-12
/// (relative to the largest entry; the two codes sum the same terms in different orders), for
/// gravity down, tilted and sideways.
#[test]
fn one_link_chain_equals_closed_form_link() {
    for gravity in [[0.0, -9.81], [0.7, -9.81], [-2.0, 0.0]] {
        one_link_chain_equals_closed_form_link_under(gravity);
    }
}

fn one_link_chain_equals_closed_form_link_under(gravity: [f64; 2]) {
    let md = modal(1.2, 0.8, 12.0, 4, 0.02);
    let (jh, mp, jp, b) = (0.15, 0.3, 0.004, 0.05);
    let link = FlexibleLink::new(
        md.clone(),
        FlexibleLinkParams {
            hub_inertia: jh,
            tip_mass: mp,
            tip_inertia: jp,
            gravity,
            hub_friction: b,
            centrifugal_stiffening: false,
            second_order: false,
            exact_kinematics: false,
        },
    )
    .unwrap();
    let chain = PlanarChain::new(
        vec![Link::flexible(md)
            .with_joint_inertia(jh)
            .with_tip(mp, jp)
            .with_friction(b)],
        gravity,
    )
    .unwrap();
    assert_eq!(chain.nq(), link.nq());
    let mut rng = SplitMix::new(1);
    let mut worst: f64 = 0.0;
    for _ in 0..200 {
        let (q, qd) = chain_state(&mut rng, 1, 5);
        let (m1, h1) = mass_and_bias(&link, &q, &qd);
        let (m2, h2) = mass_and_bias(&chain, &q, &qd);
        let em = rel_diff(m2.as_slice(), m1.as_slice());
        let eh = rel_diff(&h2, &h1);
        worst = worst.max(em).max(eh);
        assert!(em < 1e-12 && eh < 1e-12, "M {em:e}, h {eh:e}");
        let e1 = link.energy(&mut link.make_data(), &q, &qd);
        let e2 = chain.energy(&mut chain.make_data(), &q, &qd);
        let ee = rel_diff(&[e2.kinetic, e2.potential], &[e1.kinetic, e1.potential]);
        assert!(ee < 1e-12, "energy {ee:e} under gravity {gravity:?}");
        for kind in [
            OutputKind::Joint,
            OutputKind::TipPosition,
            OutputKind::Point(0.5),
        ] {
            let n = link.output_len(kind).unwrap();
            let (mut a, mut c) = (vec![0.0; n], vec![0.0; n]);
            link.output(&mut link.make_data(), kind, &q, &mut a);
            chain.output(&mut chain.make_data(), kind, &q, &mut c);
            assert!(rel_diff(&a, &c) < 1e-14);
        }
    }
    println!("worst relative difference chain vs closed form: {worst:.2e}");
}

/// The rigid two-link arm formulas of the brief (angles from hanging down), transcribed
/// independently: returns `(M, h)`.
#[allow(clippy::too_many_arguments)]
fn two_link_formulas(p: &[f64; 9], q: &[f64], qd: &[f64]) -> ([[f64; 2]; 2], [f64; 2]) {
    let [m1, m2, l1, lc1, lc2, i1, i2, g, _] = *p;
    let (b1, b2) = (p[8], 0.7 * p[8]);
    let (th1, th2, th1d, th2d) = (q[0], q[1], qd[0], qd[1]);
    let c2 = th2.cos();
    let s2 = th2.sin();
    let m11 = i1 + i2 + m1 * lc1 * lc1 + m2 * (l1 * l1 + lc2 * lc2 + 2.0 * l1 * lc2 * c2);
    let m12 = i2 + m2 * (lc2 * lc2 + l1 * lc2 * c2);
    let m22 = i2 + m2 * lc2 * lc2;
    let h1 = -m2 * l1 * lc2 * s2 * (2.0 * th1d * th2d + th2d * th2d)
        + (m1 * lc1 + m2 * l1) * g * th1.sin()
        + m2 * lc2 * g * (th1 + th2).sin()
        + b1 * th1d;
    let h2 = m2 * l1 * lc2 * s2 * th1d * th1d + m2 * lc2 * g * (th1 + th2).sin() + b2 * th2d;
    ([[m11, m12], [m12, m22]], [h1, h2])
}

/// Both links rigid: the chain equals the two-link formulas to 1e-12.
#[test]
fn rigid_two_link_chain_equals_formulas() {
    let p = [1.3, 0.9, 0.8, 0.35, 0.55, 0.07, 0.11, 9.81, 0.1];
    let [m1, m2, l1, lc1, lc2, i1, i2, g, b1] = p;
    let chain = PlanarChain::new(
        vec![
            Link::rigid(m1, l1, lc1, i1).with_friction(b1),
            Link::rigid(m2, 1.1, lc2, i2)
                .with_friction(0.7 * b1)
                .passive(),
        ],
        [0.0, -g],
    )
    .unwrap();
    assert_eq!((chain.nq(), chain.nu()), (2, 1));
    let mut rng = SplitMix::new(2);
    for _ in 0..200 {
        let (q, qd) = chain_state(&mut rng, 2, 2);
        let (m, h) = mass_and_bias(&chain, &q, &qd);
        let (mw, hw) = two_link_formulas(&p, &q, &qd);
        let mw_flat = [mw[0][0], mw[1][0], mw[0][1], mw[1][1]];
        assert!(rel_diff(m.as_slice(), &mw_flat) < 1e-12, "{m} vs {mw:?}");
        assert!(rel_diff(&h, &hw) < 1e-12, "{h:?} vs {hw:?}");
    }
    let mut b = DMatrix::zeros(2, 1);
    chain.input_matrix(&mut chain.make_data(), &[0.0, 0.0], &mut b);
    assert_eq!(b.as_slice(), &[1.0, 0.0]);
}

/// A three-link mixed chain (flexible, rigid with payload, flexible) with gravity along an
/// oblique direction.
fn mixed_chain(zeta: f64, friction: f64, gravity: [f64; 2]) -> PlanarChain {
    PlanarChain::new(
        vec![
            Link::flexible(modal(1.0, 1.0, 15.0, 2, zeta))
                .with_joint_inertia(0.1)
                .with_tip(0.2, 0.003)
                .with_friction(friction),
            Link::rigid(0.7, 0.6, 0.25, 0.02)
                .with_tip(0.1, 0.001)
                .with_friction(friction)
                .passive(),
            Link::flexible(modal(0.8, 0.6, 6.0, 3, zeta))
                .with_joint_inertia(0.02)
                .with_tip(0.15, 0.002)
                .with_friction(friction),
        ],
        gravity,
    )
    .unwrap()
}

/// `h` equals the bias rebuilt from the energies by Lagrange's equations (Christoffel form by
/// exact dual derivatives of `M`, `T`, `V`, `P`): an independent check of the Kane-form
/// Coriolis, centrifugal and gravity terms of a flexible multi-link chain. Tolerance 1e-11
/// relative: rounding.
#[test]
fn bias_matches_lagrange_equations() {
    let chain = mixed_chain(0.03, 0.2, [1.5, -9.81]);
    let mut rng = SplitMix::new(3);
    let mut worst: f64 = 0.0;
    for _ in 0..100 {
        let (q, qd) = chain_state(&mut rng, 3, chain.nq());
        let (_, h) = mass_and_bias(&chain, &q, &qd);
        let want = bias_from_lagrange(&chain, &q, &qd);
        let e = rel_diff(&h, &want);
        worst = worst.max(e);
        assert!(e < 1e-11, "{h:?} vs {want:?}");
    }
    println!("worst relative difference h vs Lagrange: {worst:.2e}");
}

/// `M(q)` symmetric (exactly) and positive definite at random states.
#[test]
fn mass_matrix_is_spd() {
    let chain = mixed_chain(0.0, 0.0, [0.0, -9.81]);
    let mut rng = SplitMix::new(4);
    let mut d = chain.make_data::<f64>();
    let mut m = DMatrix::zeros(chain.nq(), chain.nq());
    for _ in 0..500 {
        let (q, _) = chain_state(&mut rng, 3, chain.nq());
        chain.mass_matrix(&mut d, &q, &mut m);
        let (asym, pd) = symmetric_positive_definite(&m);
        assert!(asym == 0.0 && pd);
    }
}

/// `dE/dt = qdot^T B u - P_diss` (dual-number `dE/dt`), tolerance 1e-10 relative: rounding.
#[test]
fn power_balance_holds() {
    let chain = mixed_chain(0.03, 0.2, [0.4, -9.81]);
    let mut rng = SplitMix::new(6);
    for _ in 0..100 {
        let (q, qd) = chain_state(&mut rng, 3, chain.nq());
        let u: Vec<f64> = (0..chain.nu()).map(|_| rng.uniform(-4.0, 4.0)).collect();
        let (de, rhs) = power_balance(&chain, &q, &qd, &u);
        assert!(
            (de - rhs).abs() < 1e-10 * (1.0 + rhs.abs()),
            "{de} vs {rhs}"
        );
    }
}

/// Undamped, unforced, zero-gravity two-link flexible chain with two modes per link: energy is
/// conserved by RK4 with a small step. RK4's energy error per step is `O((h omega)^5)`; with
/// `h = 1e-4` s and the highest coupled frequency ~`2e2` rad/s the measured drift over 10 s is
/// far below the 1e-8 bound.
#[test]
fn energy_is_conserved() {
    let chain = PlanarChain::new(
        vec![
            Link::flexible(modal(1.0, 1.0, 10.0, 2, 0.0))
                .with_joint_inertia(0.1)
                .with_tip(0.1, 0.0),
            Link::flexible(modal(0.8, 0.7, 8.0, 2, 0.0)).with_tip(0.2, 0.001),
        ],
        [0.0, 0.0],
    )
    .unwrap();
    let mut d = chain.make_data::<f64>();
    let nq = chain.nq();
    let mut x = vec![0.0; 2 * nq];
    x[..nq].copy_from_slice(&[0.3, 1.2, 0.01, -0.002, 0.015, 0.001]);
    x[nq..].copy_from_slice(&[2.0, -3.0, 0.1, 0.0, -0.2, 0.05]);
    let e0 = chain.energy(&mut d, &x[..nq], &x[nq..]).total();
    let u = [0.0, 0.0];
    let h = 1e-4;
    let mut drift: f64 = 0.0;
    for step in 1..=100_000 {
        rk4_step(&chain, &mut d, &mut x, &u, h);
        if step % 1000 == 0 {
            let e = chain.energy(&mut d, &x[..nq], &x[nq..]).total();
            drift = drift.max((e - e0).abs() / e0.abs());
        }
    }
    println!("RK4 h = 1e-4, 10 s: max relative energy drift {drift:.2e} (E0 = {e0:.6} J)");
    assert!(drift < 1e-8);
}

/// Outputs and the deformed shape agree: the last shape point of the last link is the tip
/// position; each link's first point is its joint.
#[test]
fn outputs_and_shape_agree() {
    let chain = mixed_chain(0.0, 0.0, [0.0, -9.81]);
    let mut rng = SplitMix::new(9);
    let (q, _) = chain_state(&mut rng, 3, chain.nq());
    let mut d = chain.make_data::<f64>();
    let mut tip = [0.0; 2];
    chain.output(&mut d, OutputKind::TipPosition, &q, &mut tip);
    let shape = chain.deformed_shape(&q, 17);
    assert_eq!(shape.len(), 3);
    let last = shape[2][16];
    assert!((last[0] - tip[0]).abs() < 1e-14 && (last[1] - tip[1]).abs() < 1e-14);
    for i in 0..2 {
        let (end, start) = (shape[i][16], shape[i + 1][0]);
        assert!((end[0] - start[0]).abs() < 1e-14 && (end[1] - start[1]).abs() < 1e-14);
    }
    let mut pts = [0.0; 3];
    chain.output(&mut d, OutputKind::TIP_ANGLE, &q, &mut pts);
    assert_eq!(pts[1], q[1]);
}

#[test]
fn invalid_parameters_are_reported() {
    let err = |links: Vec<Link>| PlanarChain::new(links, [0.0, -9.81]).unwrap_err().field;
    assert_eq!(
        err(vec![Link::rigid(1.0, 0.0, 0.5, 0.1)]),
        "links[0].length"
    );
    assert_eq!(
        err(vec![
            Link::rigid(1.0, 1.0, 0.5, 0.1),
            Link::rigid(-1.0, 1.0, 0.5, 0.1)
        ]),
        "links[1].mass"
    );
    assert_eq!(
        err(vec![Link::rigid(1.0, 1.0, f64::NAN, 0.1)]),
        "links[0].com"
    );
    assert_eq!(
        err(vec![Link::rigid(1.0, 1.0, 0.5, 0.1).with_tip(-0.1, 0.0)]),
        "links[0].tip_mass"
    );
    assert_eq!(err(vec![]), "links");
    assert_eq!(
        PlanarChain::new(vec![Link::rigid(1.0, 1.0, 0.5, 0.1)], [f64::NAN, 0.0])
            .unwrap_err()
            .field,
        "gravity[0]"
    );
}

/// Against main's closed-form `TwoLinkArm` (after merging main): `M`, `h`, `B`, energy and
/// outputs to 1e-12 at random states, for the seed, Spong 1995 and gymnasium parameter sets,
/// each with an oblique gravity and friction added.
#[test]
fn rigid_two_link_chain_equals_two_link_module() {
    use flexcore::model::two_link::{TwoLinkArm, TwoLinkParams};
    let mut rng = SplitMix::new(12);
    for base in [
        TwoLinkParams::seed(),
        TwoLinkParams::spong1995(),
        TwoLinkParams::gymnasium_acrobot(),
    ] {
        let p = TwoLinkParams {
            gravity: [0.7, -9.81],
            b1: 0.05,
            b2: 0.03,
            actuated: [true, false],
            ..base
        };
        let arm = TwoLinkArm::new(p.clone()).unwrap();
        let mut l1 = Link::rigid(p.m1, p.l1, p.lc1, p.i1).with_friction(p.b1);
        let l2 = Link::rigid(p.m2, p.l2, p.lc2, p.i2)
            .with_friction(p.b2)
            .passive();
        l1.actuated = true;
        let chain = PlanarChain::new(vec![l1, l2], p.gravity).unwrap();
        assert_eq!((chain.nq(), chain.nu()), (arm.nq(), arm.nu()));
        for _ in 0..100 {
            let (q, qd) = chain_state(&mut rng, 2, 2);
            let (m1, h1) = mass_and_bias(&arm, &q, &qd);
            let (m2, h2) = mass_and_bias(&chain, &q, &qd);
            assert!(rel_diff(m2.as_slice(), m1.as_slice()) < 1e-12);
            assert!(rel_diff(&h2, &h1) < 1e-12, "{h2:?} vs {h1:?}");
            let (e1, e2) = (
                arm.energy(&mut (), &q, &qd),
                chain.energy(&mut chain.make_data(), &q, &qd),
            );
            assert!(rel_diff(&[e2.kinetic, e2.potential], &[e1.kinetic, e1.potential]) < 1e-12);
            let (mut a, mut c) = ([0.0; 2], [0.0; 2]);
            arm.output(&mut (), OutputKind::TipPosition, &q, &mut a);
            chain.output(&mut chain.make_data(), OutputKind::TipPosition, &q, &mut c);
            assert!(rel_diff(&c, &a) < 1e-14);
            let (mut b1, mut b2) = (DMatrix::zeros(2, 1), DMatrix::zeros(2, 1));
            arm.input_matrix(&mut (), &q, &mut b1);
            chain.input_matrix(&mut chain.make_data(), &q, &mut b2);
            assert_eq!(b1, b2);
        }
    }
}

/// Energy conservation with the project's Dormand-Prince 5(4) (after merging main): undamped,
/// unforced, zero-gravity two-link flexible chain, two modes per link, 10 s sampled every 10 ms at
/// `rtol = atol = 1e-12`: relative drift below 1e-8.
#[test]
fn energy_is_conserved_by_dormand_prince() {
    use flexcore::integrate::{DopriOptions, Integrator, IntegratorKind};
    let chain = PlanarChain::new(
        vec![
            Link::flexible(modal(1.0, 1.0, 10.0, 2, 0.0))
                .with_joint_inertia(0.1)
                .with_tip(0.1, 0.0),
            Link::flexible(modal(0.8, 0.7, 8.0, 2, 0.0)).with_tip(0.2, 0.001),
        ],
        [0.0, 0.0],
    )
    .unwrap();
    let nq = chain.nq();
    let mut x = vec![0.0; 2 * nq];
    x[..nq].copy_from_slice(&[0.3, 1.2, 0.01, -0.002, 0.015, 0.001]);
    x[nq..].copy_from_slice(&[2.0, -3.0, 0.1, 0.0, -0.2, 0.05]);
    let mut d = chain.make_data::<f64>();
    let e0 = chain.energy(&mut d, &x[..nq], &x[nq..]).total();
    let opts = DopriOptions {
        rtol: 1e-12,
        atol: 1e-12,
        max_steps: 100_000,
    };
    let mut integ = Integrator::new(IntegratorKind::DormandPrince(opts), nq, 2 * nq);
    let u = [0.0, 0.0];
    let mut evals = 0;
    let mut drift: f64 = 0.0;
    for _ in 0..1000 {
        let mut rhs = |x: &[f64], xdot: &mut [f64]| chain.state_derivative(&mut d, x, &u, xdot);
        evals += integ.advance(&mut rhs, &mut x, 0.01).unwrap();
        let e = chain
            .energy(&mut chain.make_data(), &x[..nq], &x[nq..])
            .total();
        drift = drift.max((e - e0).abs() / e0.abs());
    }
    println!("Dormand-Prince rtol 1e-12, 10 s: max relative energy drift {drift:.2e}, {evals} evaluations");
    assert!(drift < 1e-8);
}
