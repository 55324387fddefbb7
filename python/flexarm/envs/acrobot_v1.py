"""`flexarm/Acrobot-v1`: gymnasium's `Acrobot-v1`, as a single environment and as a vector
environment that steps all its copies in one set of array operations.

The dynamics are the task's definition (Sutton and Barto 1998; Sutton 1996): the "book"
equations of motion of two unit links (mass 1 kg, length 1 m, centre of mass 0.5 m, moment of
inertia 1 kg m^2 about it, g = 9.8 m/s^2), one classical Runge-Kutta step of 0.2 s per action
with the torque (-1, 0 or +1 N m at the elbow) held, the angles wrapped into [-pi, pi], the
velocities clipped to 4 pi and 9 pi rad/s, termination when the tip rises one link length above
the shoulder, reward -1 per step before that, truncation after 500 steps. Every expression is
evaluated in the order gymnasium evaluates it, in float64 (the observation cast to float32 at
the end), so observations, rewards, terminations and truncations equal gymnasium's bit for bit
for the same seeds and actions (`tests/envs/test_acrobot_parity.py`). Seeding follows
gymnasium's: environment `i` of a vector reset with `seed=s` draws from `np_random(s + i)`.

The state `(theta1, theta2, dtheta1, dtheta2)` uses the flexarm convention (angles from the
downward vertical, the elbow angle relative to the first link), so the same physics is
`fa.Acrobot.gymnasium()`-like two-link arm in the engine; this module keeps gymnasium's
arithmetic instead of the engine's so that the parity is exact rather than to rounding (the
two differ in the last bits, and the acrobot's chaotic motion amplifies that within an
episode).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.envs.classic_control import utils as classic_control_utils
from gymnasium.error import ResetNeeded
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ..errors import ParameterError
from ._render import render_chain

PI = np.pi
DT = 0.2
MAX_VEL_1 = 4 * PI
MAX_VEL_2 = 9 * PI
AVAIL_TORQUE = np.array([-1.0, 0.0, +1.0])
MAX_EPISODE_STEPS = 500

_HIGH = np.array([1.0, 1.0, 1.0, 1.0, MAX_VEL_1, MAX_VEL_2], dtype=np.float32)
OBSERVATION_SPACE = spaces.Box(low=-_HIGH, high=_HIGH, dtype=np.float32)


def _sq(x: np.ndarray) -> np.ndarray:
    """`x**2` as gymnasium's scalar `np.float64 ** 2` computes it: the C library's `pow`,
    which is not always the correctly rounded `x * x` that numpy's array power gives (about 1
    in 1000 values differ in the last bit)."""
    # Python floats' `**` is the C library's `pow`, like numpy's scalar power.
    return (x.astype(object) ** 2).astype(np.float64)


def _dsdt(theta1: Any, theta2: Any, dtheta1: Any, dtheta2: Any, a: Any) -> tuple[Any, ...]:
    """gymnasium's `AcrobotEnv._dsdt` ("book"), elementwise over arrays, same operation order."""
    m1 = 1.0
    m2 = 1.0
    l1 = 1.0
    lc1 = 0.5
    lc2 = 0.5
    I1 = 1.0  # noqa: N806 (the textbook's symbol)
    I2 = 1.0  # noqa: N806
    g = 9.8
    d1 = m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * np.cos(theta2)) + I1 + I2
    d2 = m2 * (lc2**2 + l1 * lc2 * np.cos(theta2)) + I2
    phi2 = m2 * lc2 * g * np.cos(theta1 + theta2 - PI / 2.0)
    phi1 = (
        -m2 * l1 * lc2 * _sq(dtheta2) * np.sin(theta2)
        - 2 * m2 * l1 * lc2 * dtheta2 * dtheta1 * np.sin(theta2)
        + (m1 * lc1 + m2 * l1) * g * np.cos(theta1 - PI / 2)
        + phi2
    )
    ddtheta2 = (a + d2 / d1 * phi1 - m2 * l1 * lc2 * _sq(dtheta1) * np.sin(theta2) - phi2) / (
        m2 * lc2**2 + I2 - _sq(d2) / d1
    )
    ddtheta1 = -(d2 * ddtheta2 + phi1) / d1
    return dtheta1, dtheta2, ddtheta1, ddtheta2


def _wrap(x: np.ndarray, m: float, big_m: float) -> np.ndarray:
    """gymnasium's `wrap` (repeated subtraction of the period, not a modulo: same bits)."""
    diff = big_m - m
    x = x.copy()
    while (above := x > big_m).any():
        x[above] = x[above] - diff
    while (below := x < m).any():
        x[below] = x[below] + diff
    return x


def step_states(s: np.ndarray, torque: np.ndarray) -> np.ndarray:
    """One action period of gymnasium's Acrobot-v1 for every row of `s (N, 4)` (float64)
    under `torque (N,)` (N m): RK4 over 0.2 s, wrapping and velocity clipping. Returns the
    new `(N, 4)` states."""
    dt = DT - 0
    dt2 = dt / 2.0
    y0 = [s[:, 0], s[:, 1], s[:, 2], s[:, 3]]
    # The torque is the augmented fifth state component of gymnasium's RK4, constant.
    k1 = _dsdt(*y0, torque)
    k2 = _dsdt(*[y + dt2 * k for y, k in zip(y0, k1, strict=True)], torque)
    k3 = _dsdt(*[y + dt2 * k for y, k in zip(y0, k2, strict=True)], torque)
    k4 = _dsdt(*[y + dt * k for y, k in zip(y0, k3, strict=True)], torque)
    ns = np.empty_like(s)
    for j in range(4):
        ns[:, j] = y0[j] + dt / 6.0 * (k1[j] + 2 * k2[j] + 2 * k3[j] + k4[j])
    ns[:, 0] = _wrap(ns[:, 0], -PI, PI)
    ns[:, 1] = _wrap(ns[:, 1], -PI, PI)
    # `min(max(x, m), M)` of gymnasium's `bound`, in that order.
    ns[:, 2] = np.minimum(np.maximum(ns[:, 2], -MAX_VEL_1), MAX_VEL_1)
    ns[:, 3] = np.minimum(np.maximum(ns[:, 3], -MAX_VEL_2), MAX_VEL_2)
    return ns


def terminal(s: np.ndarray) -> np.ndarray:
    """`(N,)` bool: the tip is more than one link length above the shoulder."""
    return -np.cos(s[:, 0]) - np.cos(s[:, 1] + s[:, 0]) > 1.0


def observe(s: np.ndarray) -> np.ndarray:
    """`(N, 6)` float32 `[cos t1, sin t1, cos t2, sin t2, dt1, dt2]`, evaluated in the state's
    own precision (float32 right after a reset, as gymnasium stores it)."""
    return np.stack(
        [np.cos(s[:, 0]), np.sin(s[:, 0]), np.cos(s[:, 1]), np.sin(s[:, 1]), s[:, 2], s[:, 3]],
        axis=1,
    ).astype(np.float32)


def _reset_bounds(options: dict[str, Any] | None) -> tuple[float, float]:
    low, high = classic_control_utils.maybe_parse_reset_bounds(options, -0.1, 0.1)
    return low, high


def _torques(actions: Any, n: int) -> np.ndarray:
    """The torques (N m) of `n` discrete actions; `ParameterError` for anything but integers
    in `{0, 1, 2}`."""
    a = np.asarray(actions)
    if a.shape != (n,) or a.dtype.kind not in "iu":
        raise ParameterError(
            f"actions must be {n} integer(s) in {{0, 1, 2}}, got shape {a.shape} of {a.dtype}"
        )
    bad = (a < 0) | (a > 2)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ParameterError(f"action[{i}] = {a[i]} is invalid: expected an integer in {{0, 1, 2}}")
    return AVAIL_TORQUE[a]


def _render_acrobot(s: np.ndarray) -> np.ndarray:
    theta1, theta2 = float(s[0]), float(s[1])
    p1 = (np.sin(theta1), -np.cos(theta1))
    p2 = (p1[0] + np.sin(theta1 + theta2), p1[1] - np.cos(theta1 + theta2))
    return render_chain([(0.0, 0.0), p1, p2], extent=2.2, target_height=1.0)


class AcrobotV1Env(gym.Env[np.ndarray, np.int64]):
    """gymnasium's `Acrobot-v1` (see the module docstring), bit for bit. Registered as
    `flexarm/Acrobot-v1` with the 500-step `TimeLimit`, as gymnasium registers its own.

    Observation `(6,)` float32, action `Discrete(3)` (torque -1, 0, +1 N m), reward -1 per
    step until the tip is up. Like gymnasium's, stepping on after termination goes on
    integrating; stepping before `reset` raises `ResetNeeded`; an action outside `{0, 1, 2}`
    raises `ParameterError` (gymnasium's raises `IndexError` or silently uses torque +1 for
    -1)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 15}

    def __init__(self, render_mode: str | None = None) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ParameterError(
                f"render_mode = {render_mode!r} is invalid: expected None or 'rgb_array'"
            )
        self.render_mode = render_mode
        self.observation_space = OBSERVATION_SPACE
        self.action_space = spaces.Discrete(3)
        self.state: np.ndarray | None = None

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        low, high = _reset_bounds(options)
        self.state = self.np_random.uniform(low=low, high=high, size=(4,)).astype(np.float32)
        return observe(self.state[None, :])[0], {}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self.state is None:
            raise ResetNeeded("Cannot call env.step() before calling env.reset()")
        torque = _torques([action], 1)
        ns = step_states(self.state[None, :].astype(np.float64), torque)
        self.state = ns[0]
        term = bool(terminal(ns)[0])
        return observe(ns)[0], -1.0 if not term else 0.0, term, False, {}

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array" or self.state is None:
            return None
        return _render_acrobot(self.state)


class AcrobotV1VectorEnv(VectorEnv[np.ndarray, np.ndarray, np.ndarray]):
    """`num_envs` copies of `Acrobot-v1` stepped together, equal to gymnasium's
    `SyncVectorEnv` of `Acrobot-v1` (with its `TimeLimit`) bit for bit: next-step autoreset
    (gymnasium 1.x's default: the step after an episode ends resets that copy, ignoring its
    action, with reward 0 and no termination), seeds `s + i`, `info` empty, and
    `options["reset_mask"]` for partial resets."""

    metadata = {
        "render_modes": ["rgb_array"],
        "render_fps": 15,
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    def __init__(
        self,
        num_envs: int = 1,
        render_mode: str | None = None,
        max_episode_steps: int = MAX_EPISODE_STEPS,
    ) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise ParameterError(f"num_envs = {num_envs!r} is invalid: expected an integer >= 1")
        if render_mode not in (None, "rgb_array"):
            raise ParameterError(
                f"render_mode = {render_mode!r} is invalid: expected None or 'rgb_array'"
            )
        self.num_envs = num_envs
        self.render_mode = render_mode
        self.max_episode_steps = max_episode_steps
        self.single_observation_space = OBSERVATION_SPACE
        self.single_action_space = spaces.Discrete(3)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._rngs: list[np.random.Generator | None] = [None] * num_envs
        self._states: np.ndarray | None = None
        self._obs = np.zeros((num_envs, 6), dtype=np.float32)
        self._elapsed = np.zeros(num_envs, dtype=np.int64)
        self._autoreset = np.zeros(num_envs, dtype=np.bool_)

    def _reset_one(self, i: int, seed: int | None, low: float, high: float) -> np.ndarray:
        if seed is not None or self._rngs[i] is None:
            self._rngs[i], _ = seeding.np_random(seed)
        rng = self._rngs[i]
        assert rng is not None
        s = rng.uniform(low=low, high=high, size=(4,)).astype(np.float32)
        self._elapsed[i] = 0
        return s

    def reset(
        self,
        *,
        seed: int | list[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        n = self.num_envs
        if seed is None:
            seeds: list[int | None] = [None] * n
        elif isinstance(seed, int):
            seeds = [seed + i for i in range(n)]
        else:
            seeds = list(seed)
            if len(seeds) != n:
                raise ValueError(
                    f"If seeds are passed as a list the length must match num_envs={n} but got "
                    f"length={len(seeds)}."
                )
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if mask is None:
            mask = np.ones(n, dtype=np.bool_)
        elif not (isinstance(mask, np.ndarray) and mask.dtype == np.bool_ and mask.shape == (n,)):
            raise TypeError(f"options['reset_mask'] must be a bool numpy array of shape ({n},)")
        low, high = _reset_bounds(options)
        if self._states is None:
            self._states = np.zeros((n, 4), dtype=np.float64)
        for i in np.flatnonzero(mask):
            s = self._reset_one(int(i), seeds[i], low, high)
            self._states[i] = s
            self._obs[i] = observe(s[None, :])[0]
        self._autoreset[mask] = False
        return self._obs.copy(), {}

    def step(
        self, actions: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        if self._states is None:
            raise ResetNeeded("Cannot call env.step() before calling env.reset()")
        n = self.num_envs
        torque = _torques(actions, n)
        live = ~self._autoreset
        # Resetting copies are not stepped (their states would only be thrown away).
        ns = step_states(self._states[live], torque[live])
        self._states[live] = ns
        terminations = np.zeros(n, dtype=np.bool_)
        terminations[live] = terminal(ns)
        rewards = np.where(terminations, 0.0, -1.0)
        self._obs[live] = observe(ns)
        self._elapsed[live] += 1
        truncations = live & (self._elapsed >= self.max_episode_steps)
        for i in np.flatnonzero(self._autoreset):
            s = self._reset_one(int(i), None, -0.1, 0.1)
            self._states[i] = s
            self._obs[i] = observe(s[None, :])[0]
        rewards[self._autoreset] = 0.0
        self._autoreset = terminations | truncations
        return self._obs.copy(), rewards, terminations, truncations, {}

    def render(self) -> tuple[np.ndarray, ...] | None:
        if self.render_mode != "rgb_array" or self._states is None:
            return None
        return tuple(_render_acrobot(s) for s in self._states)
