"""`flexarm/Acrobot-v1` against the installed gymnasium's own `Acrobot-v1`: observations,
rewards, terminations and truncations equal bit for bit over many seeds and random actions,
through termination, truncation at 500 steps and autoreset."""

from __future__ import annotations

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")
import flexarm.envs  # noqa: E402,F401  (registers the ids)
from flexarm.envs import AcrobotV1VectorEnv  # noqa: E402


def _vector_pair(n: int):  # type: ignore[no-untyped-def]
    ours = gym.make_vec("flexarm/Acrobot-v1", num_envs=n, vectorization_mode="vector_entry_point")
    theirs = gym.make_vec("Acrobot-v1", num_envs=n, vectorization_mode="sync")
    return ours, theirs


def test_vector_env_matches_gymnasium_bit_for_bit() -> None:
    # 8 copies for 1100 steps with random actions: every copy terminates or reaches the
    # 500-step limit at least twice, so termination, truncation and the next-step autoreset
    # (reset observation, reward 0, no flags, the action ignored) are all compared.
    n, steps = 8, 1100
    ours, theirs = _vector_pair(n)
    assert isinstance(ours.unwrapped, AcrobotV1VectorEnv)
    obs_a, info_a = ours.reset(seed=123)
    obs_b, info_b = theirs.reset(seed=123)
    assert obs_a.dtype == obs_b.dtype == np.float32
    assert np.array_equal(obs_a, obs_b) and info_a == info_b == {}
    rng = np.random.default_rng(0)
    ends = np.zeros(n, dtype=int)
    truncated_seen = terminated_seen = False
    for _ in range(steps):
        # Mostly pushing one way for a while, so that the tip actually gets up sometimes.
        actions = rng.choice(3, size=n, p=[0.3, 0.1, 0.6])
        a = ours.step(actions)
        b = theirs.step(actions)
        assert np.array_equal(a[0], b[0])
        assert a[1].dtype == b[1].dtype and np.array_equal(a[1], b[1])
        assert np.array_equal(a[2], b[2]) and np.array_equal(a[3], b[3])
        assert a[4] == b[4] == {}
        ends += a[2] | a[3]
        terminated_seen |= bool(a[2].any())
        truncated_seen |= bool(a[3].any())
    assert terminated_seen and truncated_seen and (ends >= 2).all()


@pytest.mark.parametrize("seed", [0, 42, 2024])
def test_single_env_matches_gymnasium_bit_for_bit(seed: int) -> None:
    ours = gym.make("flexarm/Acrobot-v1")
    theirs = gym.make("Acrobot-v1")
    assert ours.spec.max_episode_steps == theirs.spec.max_episode_steps == 500
    obs_a, _ = ours.reset(seed=seed, options={"low": -0.2, "high": 0.2})
    obs_b, _ = theirs.reset(seed=seed, options={"low": -0.2, "high": 0.2})
    assert np.array_equal(obs_a, obs_b)
    ours.action_space.seed(seed)
    for _ in range(520):
        action = ours.action_space.sample()
        a = ours.step(action)
        b = theirs.step(action)
        assert np.array_equal(a[0], b[0]) and a[1:4] == b[1:4]
        if a[2] or a[3]:
            assert np.array_equal(ours.reset()[0], theirs.reset()[0])
    assert np.array_equal(ours.unwrapped.state, theirs.unwrapped.state)


def test_vector_copy_replays_the_seeded_single_env() -> None:
    vec = AcrobotV1VectorEnv(num_envs=3)
    obs, _ = vec.reset(seed=[5, None, 9])
    single = gym.make("flexarm/Acrobot-v1")
    assert np.array_equal(single.reset(seed=9)[0], obs[2])
    for k in range(40):
        actions = np.array([k % 3, 1, (2 * k) % 3])
        obs = vec.step(actions)[0]
        assert np.array_equal(single.step(actions[2])[0], obs[2])


def test_partial_reset_with_reset_mask_matches_gymnasium() -> None:
    ours, theirs = _vector_pair(4)
    ours.reset(seed=3)
    theirs.reset(seed=3)
    for _ in range(5):
        ours.step(np.array([2, 0, 1, 2]))
        theirs.step(np.array([2, 0, 1, 2]))
    mask = np.array([True, False, True, False])
    a = ours.reset(seed=[11, 12, 13, 14], options={"reset_mask": mask.copy()})
    b = theirs.reset(seed=[11, 12, 13, 14], options={"reset_mask": mask.copy()})
    assert np.array_equal(a[0], b[0])
    assert np.array_equal(
        ours.step(np.array([0, 1, 2, 0]))[0], theirs.step(np.array([0, 1, 2, 0]))[0]
    )


def test_engine_acrobot_is_the_same_physics_to_rounding() -> None:
    # The engine's `Acrobot.gymnasium()` with RK4 over one 0.2 s step (no wrapping, no
    # clipping needed at these speeds) gives gymnasium's state to 1e-12: the same model, in
    # other arithmetic (a Cholesky solve of M(q) instead of the book's closed form).
    import flexarm as fa
    from flexarm.envs.acrobot_v1 import step_states

    rng = np.random.default_rng(5)
    s = rng.uniform(-1.0, 1.0, (200, 4))
    torque = rng.choice([-1.0, 0.0, 1.0], size=200)
    sim = fa.Simulator(fa.Acrobot.gymnasium(), s, dt=0.2, integrator="rk4")
    engine = sim.step(torque[:, None]).copy()
    book = step_states(s, torque)
    wrapped = np.arctan2(np.sin(engine[:, :2]), np.cos(engine[:, :2]))
    assert np.abs(wrapped - book[:, :2]).max() < 1e-12
    assert np.abs(engine[:, 2:] - book[:, 2:]).max() < 1e-12
