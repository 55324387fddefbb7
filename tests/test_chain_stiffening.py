"""`fa.PlanarChain(..., centrifugal_stiffening=True)`: the option reaches the engine, survives
`replace` and a results file's rebuild, and a one-link chain with it equals the single
`FlexibleLink` with its default stiffening (the Rust tests check the physics:
`tests/flexcore/planar_chain_stiffening.rs`)."""

from __future__ import annotations

import numpy as np

import flexarm as fa
from flexarm.results import model_from_parameters


def one_link(**options: object) -> fa.PlanarChain:
    link = fa.Link.flexible(1.0, 1.0, 10.0, modes=3, joint_inertia=0.1, tip_mass=0.1)
    return fa.PlanarChain([link], gravity=(0.0, -9.81), **options)


def test_one_link_chain_with_stiffening_equals_the_single_link() -> None:
    single = fa.FlexibleLink(
        length=1.0, linear_density=1.0, flexural_rigidity=10.0, hub_inertia=0.1, tip_mass=0.1,
        modes=3, boundary="clamped_free", gravity=(0.0, -9.81),
    )  # fmt: skip
    chain = one_link(centrifugal_stiffening=True)
    plain = one_link()
    rng = np.random.default_rng(3)
    q = rng.uniform(-0.05, 0.05, (20, 4))
    q[:, 0] = rng.uniform(-3.0, 3.0, 20)
    qd = rng.uniform(-3.0, 3.0, (20, 4))
    h_single, h_chain = single.bias_batch(q, qd), chain.bias_batch(q, qd)
    m_single, m_chain = single.mass_matrix_batch(q), chain.mass_matrix_batch(q)
    # Rounding: the two codes sum the same terms in different orders.
    scale = max(1.0, np.abs(h_single).max())
    assert np.abs(h_chain - h_single).max() < 1e-12 * scale
    assert np.abs(m_chain - m_single).max() < 1e-12 * max(1.0, np.abs(m_single).max())
    # Off (the default) it is a different model: the stiffening term is there.
    assert np.abs(plain.bias_batch(q, qd) - h_single).max() > 1e-6


def test_option_round_trips() -> None:
    chain = one_link(centrifugal_stiffening=True)
    assert chain.parameters()["centrifugal_stiffening"] is True
    assert one_link().parameters()["centrifugal_stiffening"] is False
    assert chain.replace(gravity=(0.0, 0.0)).centrifugal_stiffening
    assert not chain.replace(centrifugal_stiffening=False).parameters()["centrifugal_stiffening"]
    rebuilt = model_from_parameters("planar_chain", chain.parameters())
    x = np.full(chain.nx, 0.02)
    assert np.array_equal(rebuilt.forward_dynamics(x, [0.3]), chain.forward_dynamics(x, [0.3]))
