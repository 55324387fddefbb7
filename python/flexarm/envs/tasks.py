"""The continuous-torque tasks: swing-up and balance of the Acrobot and the Pendubot, and tip
positioning of a flexible single link with or without a tip-deflection sensor.

Rewards are per control period, shaped to lie in about `[-1, 1]`:

- swing-up (`SwingUp`): `h / (l1 + l2) - effort * (u / u_max)^2`, `h` the tip's height above
  the shoulder (m), so hanging scores -1 and balancing upright +1 per period.
- tip positioning (`TipPositioning`): `-((y - r) / r_max)^2 - vibration * (w / l)^2 * 100 -
  effort * (u / u_max)^2`, `y` the tip angle seen from the hub (`point:1`, rad), `r` the
  episode's target (rad), `w / l` the tip deflection over the length: the residual vibration
  is what the penalty targets.

Without the tip sensor the flexible link's observation holds what a hub encoder and
tachometer measure (hub angle, hub rate, target); with it, also the deflection ratio `w / l`
(a strain gauge or tip camera), to study observation spillover: a policy that sees only the
hub cannot tell residual vibration from rest.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from ..models import Acrobot, FlexibleLink, Pendubot
from ._sim_env import Task


class SwingUp(Task):
    """Swing-up and balance of a two-link arm from hanging (`model` an `Acrobot` or a
    `Pendubot`), torque limit `u_max` (N m), 0.05 s control period (RK4, 10 ms samples),
    `max_episode_steps` periods. Observation `[cos t1, sin t1, cos t2, sin t2, dt1, dt2]`."""

    def __init__(
        self,
        model: Acrobot | Pendubot,
        u_max: float,
        max_episode_steps: int = 200,
        effort: float = 0.01,
        start_noise: float = 0.05,
    ) -> None:
        self.model = model
        self.dt = 0.01
        self.control_every = 5
        self.u_max = np.full(model.nu, float(u_max))
        self.max_episode_steps = max_episode_steps
        self.effort = effort
        self.start_noise = start_noise
        p = model.parameters()
        self.l1, self.l2 = float(p["l1"]), float(p["l2"])
        high = np.array([1, 1, 1, 1, np.inf, np.inf], dtype=np.float32)
        self.observation_space = spaces.Box(-high, high, dtype=np.float32)

    def sample(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        x0 = rng.uniform(-self.start_noise, self.start_noise, size=4)
        return x0, np.zeros(0)

    def observe(self, x: np.ndarray, y: np.ndarray, params: np.ndarray) -> np.ndarray:
        t1, t2 = x[:, 0], x[:, 1]
        return np.stack(
            [np.cos(t1), np.sin(t1), np.cos(t2), np.sin(t2), x[:, 2], x[:, 3]], axis=1
        ).astype(np.float32)

    def height(self, x: np.ndarray) -> np.ndarray:
        """`(n,)` tip height above the shoulder (m)."""
        return -self.l1 * np.cos(x[:, 0]) - self.l2 * np.cos(x[:, 0] + x[:, 1])

    def reward(self, x: np.ndarray, y: np.ndarray, u: np.ndarray, params: np.ndarray) -> np.ndarray:
        effort = np.sum((u / self.u_max) ** 2, axis=1)
        return self.height(x) / (self.l1 + self.l2) - self.effort * effort

    def points(self, x: np.ndarray) -> tuple[list[tuple[float, float]], float, float | None]:
        t1, t12 = float(x[0]), float(x[0] + x[1])
        p1 = (self.l1 * np.sin(t1), -self.l1 * np.cos(t1))
        p2 = (p1[0] + self.l2 * np.sin(t12), p1[1] - self.l2 * np.cos(t12))
        reach = self.l1 + self.l2
        return [(0.0, 0.0), p1, p2], 1.1 * reach, reach


class TipPositioning(Task):
    """Rest-to-rest tip positioning of the horizontal flexible link (`FlexibleLink.classic()`
    unless `model` is given): from rest at hub angle 0 to a target tip angle drawn uniformly in
    `[-r_max, r_max]` (rad) each episode; torque limit `u_max` (N m); 0.02 s control period
    (RK4, 1 ms samples); `tip_sensor` adds the deflection ratio `w / l` to the observation
    `[hub angle - target, hub rate, target]`."""

    outputs = ("point:1", "joint")
    n_params = 1

    def __init__(
        self,
        tip_sensor: bool = False,
        model: FlexibleLink | None = None,
        u_max: float = 2.0,
        r_max: float = 1.0,
        max_episode_steps: int = 150,
        effort: float = 0.01,
        vibration: float = 1.0,
    ) -> None:
        self.model = model if model is not None else FlexibleLink.classic()
        self.dt = 0.001
        self.control_every = 20
        self.u_max = np.full(1, float(u_max))
        self.r_max = float(r_max)
        self.max_episode_steps = max_episode_steps
        self.effort = effort
        self.vibration = vibration
        self.tip_sensor = bool(tip_sensor)
        self.length = float(self.model.modal_info()[0]["length"])
        n_obs = 4 if tip_sensor else 3
        high = np.full(n_obs, np.inf, dtype=np.float32)
        self.observation_space = spaces.Box(-high, high, dtype=np.float32)

    def sample(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        target = rng.uniform(-self.r_max, self.r_max)
        return np.zeros(self.model.nx), np.array([target])

    def observe(self, x: np.ndarray, y: np.ndarray, params: np.ndarray) -> np.ndarray:
        nq = self.model.nq
        cols = [x[:, 0] - params[:, 0], x[:, nq], params[:, 0]]
        if self.tip_sensor:
            cols.append(y[:, 0] - y[:, 1])
        return np.stack(cols, axis=1).astype(np.float32)

    def reward(self, x: np.ndarray, y: np.ndarray, u: np.ndarray, params: np.ndarray) -> np.ndarray:
        error = (y[:, 0] - params[:, 0]) / self.r_max
        deflection = y[:, 0] - y[:, 1]
        effort = np.sum((u / self.u_max) ** 2, axis=1)
        return -(error**2) - self.vibration * 100.0 * deflection**2 - self.effort * effort

    def points(self, x: np.ndarray) -> tuple[list[tuple[float, float]], float, float | None]:
        shape = self.model.deformed_shape(x, 12)[0]
        return [(float(p[0]), float(p[1])) for p in shape], 1.2 * self.length, None


def acrobot_swing_up(max_episode_steps: int = 200) -> SwingUp:
    """The gymnasium acrobot's physics (`Acrobot.gymnasium()`) with a continuous elbow
    torque of at most 4 N m."""
    return SwingUp(Acrobot.gymnasium(), u_max=4.0, max_episode_steps=max_episode_steps)


def pendubot_swing_up(max_episode_steps: int = 200) -> SwingUp:
    """The same links actuated at the shoulder (`Pendubot.gymnasium()`), at most 4 N m."""
    return SwingUp(Pendubot.gymnasium(), u_max=4.0, max_episode_steps=max_episode_steps)
