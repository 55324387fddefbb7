//! Centrifugal stiffening of the planar chain's flexible links (`PlanarChain::
//! with_centrifugal_stiffening`): the single link's result for one link, Lagrange's equations
//! of the stiffened kinetic energy, energy conservation at RK4's order, and the fast assembly
//! against the reference one.
#![allow(clippy::needless_range_loop)]

use crate::support::{
    bias_from_lagrange, chain_state, clamped_free_modal as modal, rel_diff, rk4_step, SplitMix,
};
use flexcore::model::chain_link::Link;
use flexcore::model::flexible_link::{FlexibleLink, FlexibleLinkParams};
use flexcore::model::planar_chain::PlanarChain;
use flexcore::Mechanism;
use nalgebra::DMatrix;

/// Two flexible links with payloads, undamped, frictionless.
fn two_links() -> Vec<Link> {
    vec![
        Link::flexible(modal(1.0, 1.0, 10.0, 3, 0.0))
            .with_joint_inertia(0.1)
            .with_tip(0.1, 0.0),
        Link::flexible(modal(0.8, 0.7, 8.0, 2, 0.0)).with_tip(0.2, 0.001),
    ]
}

/// One link: the stiffened chain equals the single flexible link with its (default)
/// stiffening in `M`, `h` and the energies, to 1e-12 of the largest entry (the two codes sum
/// the same terms in different orders), under gravity down and tilted.
#[test]
fn one_link_chain_equals_the_stiffened_single_link() {
    for gravity in [[0.0, -9.81], [0.7, -9.81]] {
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
                centrifugal_stiffening: true,
                second_order: false,
                exact_kinematics: false,
            },
        )
        .unwrap();
        let chain = PlanarChain::with_centrifugal_stiffening(
            vec![Link::flexible(md)
                .with_joint_inertia(jh)
                .with_tip(mp, jp)
                .with_friction(b)],
            gravity,
        )
        .unwrap();
        assert!(chain.centrifugal_stiffening());
        let (mut dl, mut dc) = (link.make_data::<f64>(), chain.make_data::<f64>());
        let mut rng = SplitMix::new(5);
        for _ in 0..200 {
            let (q, qd) = chain_state(&mut rng, 1, 5);
            let (mut m1, mut m2) = (DMatrix::zeros(5, 5), DMatrix::zeros(5, 5));
            let (mut h1, mut h2) = (vec![0.0; 5], vec![0.0; 5]);
            link.mass_matrix(&mut dl, &q, &mut m1);
            chain.mass_matrix(&mut dc, &q, &mut m2);
            link.bias(&mut dl, &q, &qd, &mut h1);
            chain.bias(&mut dc, &q, &qd, &mut h2);
            let em = rel_diff(m2.as_slice(), m1.as_slice());
            let eh = rel_diff(&h2, &h1);
            assert!(em < 1e-12 && eh < 1e-12, "M {em:e}, h {eh:e}");
            let (e1, e2) = (
                link.energy(&mut dl, &q, &qd),
                chain.energy(&mut dc, &q, &qd),
            );
            let ee = rel_diff(&[e2.kinetic, e2.potential], &[e1.kinetic, e1.potential]);
            assert!(ee < 1e-12, "energy {ee:e}");
        }
    }
}

/// Two links: `h` equals the bias rebuilt by Lagrange's equations from the stiffened energies
/// (exact dual derivatives of `M`, `T`, `V`), to 1e-11 relative (rounding); the stiffened `h`
/// differs from the plain one (the term is there), and fast equals reference to 1e-13.
#[test]
fn stiffened_bias_matches_lagrange_and_the_reference() {
    let gravity = [1.5, -9.81];
    let chain = PlanarChain::with_centrifugal_stiffening(two_links(), gravity).unwrap();
    let plain = PlanarChain::new(two_links(), gravity).unwrap();
    let nq = chain.nq();
    let mut data = chain.make_data::<f64>();
    let mut rng = SplitMix::new(7);
    let mut smallest_change = f64::INFINITY;
    for _ in 0..100 {
        let (q, qd) = chain_state(&mut rng, 2, nq);
        let mut h = vec![0.0; nq];
        chain.bias(&mut data, &q, &qd, &mut h);
        let want = bias_from_lagrange(&chain, &q, &qd);
        let e = rel_diff(&h, &want);
        assert!(e < 1e-11, "Lagrange {e:e}");
        let mut h_ref = vec![0.0; nq];
        chain.bias_reference(&q, &qd, &mut h_ref);
        assert!(rel_diff(&h, &h_ref) < 1e-13);
        let (mut m, mut m_ref) = (DMatrix::zeros(nq, nq), DMatrix::zeros(nq, nq));
        chain.mass_matrix(&mut data, &q, &mut m);
        chain.mass_matrix_reference(&q, &mut m_ref);
        assert!(rel_diff(m.as_slice(), m_ref.as_slice()) < 1e-13);
        let mut h_plain = vec![0.0; nq];
        plain.bias(&mut plain.make_data(), &q, &qd, &mut h_plain);
        smallest_change = smallest_change.min(rel_diff(&h, &h_plain));
    }
    assert!(
        smallest_change > 1e-6,
        "stiffening changes h by {smallest_change:e}"
    );
}

/// Undamped, unforced two-link chain in the horizontal plane, stiffened: RK4's energy error
/// shrinks at its order. Over 1 s from a spinning, deflected state the drift at h = 0.25 ms (highest mode
/// ~1.3e3 rad/s, h omega ~ 0.3: RK4's asymptotic range) is below 1e-6 of the energy, and halving the step divides it by 2^4 = 16 (accepted 10..24: the error
/// constant is only asymptotically fixed).
#[test]
fn stiffened_energy_is_conserved_to_rk4_order() {
    let chain = PlanarChain::with_centrifugal_stiffening(two_links(), [0.0, 0.0]).unwrap();
    let nq = chain.nq();
    let mut d = chain.make_data::<f64>();
    let drift = |h: f64, d: &mut <PlanarChain as Mechanism>::Data<f64>| -> f64 {
        let mut x = vec![0.0; 2 * nq];
        x[..nq].copy_from_slice(&[0.3, 1.2, 0.01, -0.002, 0.0005, 0.015, 0.001]);
        x[nq..].copy_from_slice(&[2.0, -3.0, 0.1, 0.0, 0.0, -0.2, 0.05]);
        let e0 = chain.energy(d, &x[..nq], &x[nq..]).total();
        let mut worst: f64 = 0.0;
        let steps = (1.0 / h).round() as usize;
        for _ in 0..steps {
            rk4_step(&chain, d, &mut x, &[0.0, 0.0], h);
            let e = chain.energy(d, &x[..nq], &x[nq..]).total();
            worst = worst.max((e - e0).abs());
        }
        worst / e0.abs()
    };
    let (coarse, fine) = (drift(2.5e-4, &mut d), drift(1.25e-4, &mut d));
    eprintln!(
        "stiffened chain, RK4: energy drift {coarse:.2e} (h = 0.25 ms), {fine:.2e} (0.125 ms)"
    );
    assert!(coarse < 1e-6, "drift {coarse:e}");
    let ratio = coarse / fine;
    assert!((10.0..24.0).contains(&ratio), "order ratio {ratio}");
}
