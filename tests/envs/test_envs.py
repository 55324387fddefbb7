"""The continuous-torque environments: gymnasium's checker, the vector-environment contract
(spaces, seeding, next-step autoreset, wrappers), rendering, and bad input as gymnasium
documents it."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")
from gymnasium.error import ResetNeeded  # noqa: E402
from gymnasium.utils.env_checker import check_env  # noqa: E402

import flexarm as fa  # noqa: E402
import flexarm.envs  # noqa: E402,F401  (registers the ids)
from flexarm.envs import SimEnv, SwingUp  # noqa: E402

CONTINUOUS = [
    "flexarm/AcrobotSwingUp-v0",
    "flexarm/PendubotSwingUp-v0",
    "flexarm/FlexibleLinkTip-v0",
    "flexarm/FlexibleLinkTipSensor-v0",
]
# The only recommendations the checker makes: velocities and positions are unbounded.
ALLOWED = (
    "observation space minimum value is -infinity",
    "observation space maximum value is infinity",
)


@pytest.mark.parametrize("env_id", [*CONTINUOUS, "flexarm/Acrobot-v1"])
def test_gymnasium_env_checker_passes(env_id: str) -> None:
    env = gym.make(env_id, render_mode="rgb_array")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    messages = [str(w.message) for w in caught]
    assert all(any(a in m for a in ALLOWED) for m in messages), messages
    env.reset(seed=0)
    image = env.render()
    assert image.shape == (256, 256, 3) and image.dtype == np.uint8
    assert len(np.unique(image.reshape(-1, 3), axis=0)) >= 3  # background, links, joints


@pytest.mark.parametrize("env_id", CONTINUOUS)
def test_vector_env_contract_and_replay_of_the_single_env(env_id: str) -> None:
    # Spaces and dtypes as the single environment's batched; copy i of a vector reset with
    # seed s replays the single environment reset with seed s + i, through a time-limit
    # truncation and the next-step autoreset (reset observation, reward 0, no flags).
    n, limit = 3, 6
    vec = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point",
                       max_episode_steps=limit)  # fmt: skip
    single = gym.make(env_id, max_episode_steps=limit)
    assert vec.single_action_space == single.action_space
    assert vec.single_observation_space == single.observation_space
    obs, info = vec.reset(seed=10)
    assert info == {} and obs in vec.observation_space
    obs_1, _ = single.reset(seed=11)
    assert np.array_equal(obs[1], obs_1)
    rng = np.random.default_rng(0)
    for k in range(2 * limit + 2):
        actions = rng.uniform(-1, 1, vec.action_space.shape).astype(np.float32)
        obs, rew, term, trunc, _ = vec.step(actions)
        assert obs.dtype == np.float32 and obs in vec.observation_space
        assert rew.dtype == np.float64 and rew.shape == (n,)
        assert term.dtype == trunc.dtype == np.bool_ and not term.any()
        if k in (limit, 2 * limit + 1):
            # the autoreset step: the action is ignored
            assert not trunc.any() and (rew == 0).all()
            obs_1, _ = single.reset()
        else:
            assert trunc.all() == (k in (limit - 1, 2 * limit)), k
            obs_1, r1, t1, tr1, _ = single.step(actions[1])
            assert rew[1] == r1 and (t1, tr1) == (term[1], trunc[1])
        assert np.array_equal(obs[1], obs_1)


def test_same_seed_same_episode_and_wrappers() -> None:
    def episode(seed: int) -> tuple[np.ndarray, dict]:
        env = gym.wrappers.RecordEpisodeStatistics(
            gym.make("flexarm/AcrobotSwingUp-v0", max_episode_steps=25)
        )
        env.reset(seed=seed)
        env.action_space.seed(seed)
        observations = []
        while True:
            obs, _, term, trunc, info = env.step(env.action_space.sample())
            observations.append(obs)
            if term or trunc:
                return np.array(observations), info

    a, info = episode(3)
    b, _ = episode(3)
    c, _ = episode(4)
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    assert info["episode"]["l"] == 25 and info["episode"]["r"] < 0
    vec = gym.wrappers.vector.RecordEpisodeStatistics(
        gym.make_vec("flexarm/PendubotSwingUp-v0", num_envs=4, max_episode_steps=5)
    )
    vec.reset(seed=0)
    for _ in range(5):
        *_, info = vec.step(np.zeros((4, 1), dtype=np.float32))
    assert (info["episode"]["l"] == 5).all() and info["_episode"].all()


def test_time_limit_wrapper_on_the_single_env() -> None:
    env = gym.wrappers.TimeLimit(flexarm.envs.FlexibleLinkTipEnv(tip_sensor=True), 3)
    obs, _ = env.reset(seed=1)
    assert obs.shape == (4,) and obs[3] == 0.0  # at rest: no deflection
    flags = [env.step(np.array([1.0], dtype=np.float32))[3] for _ in range(3)]
    assert flags == [False, False, True]
    # Torque on the hub bends the link: the tip sensor sees it.
    assert env.step(np.array([1.0], dtype=np.float32))[0][3] != 0.0


def test_bad_actions_and_order() -> None:
    env = gym.make("flexarm/AcrobotSwingUp-v0").unwrapped
    with pytest.raises(ResetNeeded):
        env.step(np.zeros(1, dtype=np.float32))
    env.reset(seed=0)
    with pytest.raises(fa.ParameterError, match=r"action must have shape \(1,\), got \(2,\)"):
        env.step(np.zeros(2))
    with pytest.raises(fa.ParameterError, match=r"action\[0, 0\] = nan is not finite"):
        env.step(np.array([np.nan]))
    # Out of the box: saturated at the torque limit, the same step as the limit itself.
    a, b = (gym.make("flexarm/AcrobotSwingUp-v0").unwrapped for _ in range(2))
    a.reset(seed=5)
    b.reset(seed=5)
    assert np.array_equal(a.step(np.array([7.0]))[0], b.step(np.array([1.0]))[0])
    vec = gym.make_vec("flexarm/AcrobotSwingUp-v0", num_envs=2)
    with pytest.raises(ResetNeeded):
        vec.step(np.zeros((2, 1)))
    vec.reset(seed=0)
    with pytest.raises(fa.ParameterError, match=r"action must have shape \(2, 1\)"):
        vec.step(np.zeros((3, 1)))
    with pytest.raises(fa.ParameterError, match=r"action\[1, 0\] = inf is not finite"):
        vec.step(np.array([[0.0], [np.inf]]))


def test_a_failed_rollout_terminates_and_a_finished_env_needs_a_reset() -> None:
    task = SwingUp(fa.Acrobot.gymnasium(), u_max=4.0)
    task.state_bound = 1.0  # the elbow swings beyond 1 rad under full torque
    env = SimEnv(task)
    env.reset(seed=0)
    for _ in range(100):
        obs, reward, terminated, truncated, info = env.step(np.ones(1, dtype=np.float32))
        if terminated:
            break
    assert terminated and info["status"] == "diverged" and reward == 0.0
    with pytest.raises(ResetNeeded):
        env.step(np.ones(1, dtype=np.float32))
    env.reset()
    env.step(np.ones(1, dtype=np.float32))


def test_parity_env_bad_input() -> None:
    ours, theirs = gym.make("flexarm/Acrobot-v1").unwrapped, gym.make("Acrobot-v1").unwrapped
    with pytest.raises(ResetNeeded):
        ours.step(0)
    ours.reset(seed=0)
    theirs.reset(seed=0)
    # gymnasium's raises IndexError for 3 and silently applies +1 N m for -1; ours refuses both.
    with pytest.raises(IndexError):
        theirs.step(3)
    for bad in (3, -1):
        with pytest.raises(fa.ParameterError, match=rf"action\[0\] = {bad} is invalid"):
            ours.step(bad)
    with pytest.raises(fa.ParameterError, match="integer"):
        ours.step(0.5)
    vec = flexarm.envs.AcrobotV1VectorEnv(num_envs=2)
    vec.reset(seed=0)
    with pytest.raises(fa.ParameterError, match=r"actions must be 2 integer"):
        vec.step(np.array([0, 1, 2]))
