"""The continuous-torque environments on the engine: a `Task` says what the environment is
(model, timing, torque limit, initial states, observation, reward), `SimEnv` and
`SimVectorEnv` run it on one `flexarm.Simulator` (one rollout, or `num_envs` stepped in one
native call).

Conventions shared by every task (gymnasium's): observations float32; actions float32 in the
normalised `Box(-1, 1, (nu,))`, the torque being `action * u_max` (N m); an action outside
the box is saturated to it (the motor's limit; gymnasium leaves out-of-space actions to the
environment, its MuJoCo environments clip too); a non-finite or wrongly shaped action is a
`ParameterError`. Episodes end by truncation (`TimeLimit` for the single environment, built
in for the vector environment) or by termination when the engine stops the rollout (a state
beyond `state_bound`, a numerical failure; the single environment names why in
`info["status"]`). Seeds: environment `i` of a vector reset with `seed=s` draws its initial
states from `np_random(s + i)`, as gymnasium's `SyncVectorEnv` seeds its copies, so a vector
environment's copy `i` replays the single environment seeded `s + i` exactly.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.error import ResetNeeded
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ..errors import ParameterError
from ..models import Model
from ..simulator import Simulator


class Task:
    """What an environment is. Subclasses set the attributes and implement the methods;
    every method works on batches (rows are environments)."""

    model: Model
    dt: float
    control_every: int
    integrator: str = "rk4"
    outputs: tuple[str, ...] = ()
    #: A state component beyond this ends the episode (terminated, `info["status"]`).
    state_bound: float = 1e6
    u_max: np.ndarray
    max_episode_steps: int
    #: Per-episode parameters drawn at reset (a target, ...), `(n_params,)` per environment.
    n_params: int = 0
    observation_space: spaces.Box

    def sample(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """`(x0 (nx,), params (n_params,))` of a new episode."""
        raise NotImplementedError

    def observe(self, x: np.ndarray, y: np.ndarray, params: np.ndarray) -> np.ndarray:
        """`(n, obs)` float32 observations from the states, outputs and episode parameters."""
        raise NotImplementedError

    def reward(self, x: np.ndarray, y: np.ndarray, u: np.ndarray, params: np.ndarray) -> np.ndarray:
        """`(n,)` rewards of the period that ended at `x` under `u (n, nu)`."""
        raise NotImplementedError

    def points(self, x: np.ndarray) -> tuple[list[tuple[float, float]], float, float | None]:
        """`(polyline (m), half extent of the view (m), target height or None)` of one state."""
        raise NotImplementedError


def _torques(task: Task, actions: Any, n: int, shape: tuple[int, ...]) -> np.ndarray:
    a = np.asarray(actions, dtype=np.float64)
    nu = task.model.nu
    if a.shape != shape and not (a.size == n * nu and a.shape in ((n, nu), (nu,), (n,))):
        raise ParameterError(f"action must have shape {shape}, got {a.shape}")
    a = a.reshape(n, nu)
    bad = ~np.isfinite(a)
    if bad.any():
        i, j = (int(v) for v in np.argwhere(bad)[0])
        raise ParameterError(f"action[{i}, {j}] = {a[i, j]} is not finite")
    return np.ascontiguousarray(np.clip(a, -1.0, 1.0) * task.u_max)


class _Runner:
    """One task on one simulator of `n` rollouts: the shared machinery of both env types."""

    def __init__(self, task: Task, n: int, threads: int | None) -> None:
        self.task = task
        self.n = n
        self.sim = Simulator(
            task.model, np.zeros(task.model.nx), n=n, dt=task.dt,
            control_every=task.control_every, integrator=task.integrator,
            outputs=task.outputs, threads=threads, state_bound=task.state_bound,
        )  # fmt: skip
        self.rngs: list[np.random.Generator | None] = [None] * n
        self.params = np.zeros((n, task.n_params))
        self.x0 = np.zeros((n, task.model.nx))

    def reset(self, seeds: list[int | None], mask: np.ndarray) -> None:
        for i in np.flatnonzero(mask):
            if seeds[i] is not None or self.rngs[i] is None:
                self.rngs[i], _ = seeding.np_random(seeds[i])
            rng = self.rngs[i]
            assert rng is not None
            self.x0[i], self.params[i] = self.task.sample(rng)
        self.sim.reset(self.x0, mask)

    def observe(self) -> np.ndarray:
        return self.task.observe(self.sim.state, self.sim.outputs, self.params)

    def step(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Steps; returns `(rewards, failed)`."""
        ok_before = self.sim.ok
        self.sim.step(u)
        failed = ok_before & ~self.sim.ok
        reward = self.task.reward(self.sim.state, self.sim.outputs, u, self.params)
        return np.where(failed, 0.0, reward), failed


class SimEnv(gym.Env[np.ndarray, np.ndarray]):
    """One environment of a `Task` (see the module docstring)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(self, task: Task, render_mode: str | None = None) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ParameterError(
                f"render_mode = {render_mode!r} is invalid: expected None or 'rgb_array'"
            )
        self.render_mode = render_mode
        self.task = task
        self.observation_space = task.observation_space
        nu = task.model.nu
        self.action_space = spaces.Box(-1.0, 1.0, (nu,), dtype=np.float32)
        self._run = _Runner(task, 1, threads=1)
        self._ready = False
        self.metadata = {**self.metadata, "render_fps": round(1.0 / (task.dt * task.control_every))}

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        if seed is not None or self._run.rngs[0] is None:
            self._run.rngs[0] = self.np_random
        self._run.reset([None], np.ones(1, dtype=np.bool_))
        self._ready = True
        return self._run.observe()[0], {}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if not self._ready:
            raise ResetNeeded(
                "Cannot call env.step() before calling env.reset() (or after the episode "
                "terminated)"
            )
        u = _torques(self.task, action, 1, (self.task.model.nu,))
        reward, failed = self._run.step(u)
        info: dict[str, Any] = {}
        if failed[0]:
            self._ready = False
            info["status"] = str(self._run.sim.status[0])
        return self._run.observe()[0], float(reward[0]), bool(failed[0]), False, info

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        from ._render import render_chain

        points, extent, target = self.task.points(self._run.sim.state[0])
        return render_chain(points, extent, target)


class SimVectorEnv(VectorEnv[np.ndarray, np.ndarray, np.ndarray]):
    """`num_envs` environments of a `Task` stepped in one native call, with gymnasium 1.x's
    next-step autoreset and a built-in time limit of `max_episode_steps` periods."""

    metadata = {
        "render_modes": ["rgb_array"],
        "render_fps": 30,
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    def __init__(
        self,
        task: Task,
        num_envs: int = 1,
        render_mode: str | None = None,
        max_episode_steps: int | None = None,
        threads: int | None = None,
    ) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise ParameterError(f"num_envs = {num_envs!r} is invalid: expected an integer >= 1")
        if render_mode not in (None, "rgb_array"):
            raise ParameterError(
                f"render_mode = {render_mode!r} is invalid: expected None or 'rgb_array'"
            )
        self.task = task
        self.num_envs = num_envs
        self.render_mode = render_mode
        self.max_episode_steps = max_episode_steps or task.max_episode_steps
        nu = task.model.nu
        self.single_observation_space = task.observation_space
        self.single_action_space = spaces.Box(-1.0, 1.0, (nu,), dtype=np.float32)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._run = _Runner(task, num_envs, threads)
        self._elapsed = np.zeros(num_envs, dtype=np.int64)
        self._autoreset = np.zeros(num_envs, dtype=np.bool_)
        self._ready = False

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
        mask = (options or {}).get("reset_mask")
        if mask is None:
            mask = np.ones(n, dtype=np.bool_)
        elif not (isinstance(mask, np.ndarray) and mask.dtype == np.bool_ and mask.shape == (n,)):
            raise TypeError(f"options['reset_mask'] must be a bool numpy array of shape ({n},)")
        self._run.reset(seeds, mask)
        self._elapsed[mask] = 0
        self._autoreset[mask] = False
        self._ready = True
        return self._run.observe(), {}

    def step(
        self, actions: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        if not self._ready:
            raise ResetNeeded("Cannot call env.step() before calling env.reset()")
        n, nu = self.num_envs, self.task.model.nu
        u = _torques(self.task, actions, n, (n, nu))
        resetting = self._autoreset.copy()
        rewards, failed = self._run.step(u)
        self._elapsed += 1
        terminations = failed & ~resetting
        truncations = ~resetting & ~terminations & (self._elapsed >= self.max_episode_steps)
        if resetting.any():
            self._run.reset([None] * n, resetting)
            self._elapsed[resetting] = 0
            rewards[resetting] = 0.0
        self._autoreset = terminations | truncations
        obs = self._run.observe()
        return obs, rewards, terminations, truncations, {}

    def render(self) -> tuple[np.ndarray, ...] | None:
        if self.render_mode != "rgb_array":
            return None
        from ._render import render_chain

        return tuple(render_chain(*self.task.points(x)) for x in self._run.sim.state)
