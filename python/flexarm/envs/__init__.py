"""`flexarm.envs`: gymnasium environments on flexarm (gymnasium is an optional dependency:
`pip install flexarm[envs]`). Importing the package registers them under the `flexarm/`
namespace:

- `flexarm/Acrobot-v1`: gymnasium's `Acrobot-v1`, bit for bit (`AcrobotV1Env`,
  `AcrobotV1VectorEnv`);
- `flexarm/AcrobotSwingUp-v0`: acrobot swing-up and balance, elbow torque at most 4 N m
  (`AcrobotSwingUpEnv`, `AcrobotSwingUpVectorEnv`);
- `flexarm/PendubotSwingUp-v0`: the same links actuated at the shoulder
  (`PendubotSwingUpEnv`, `PendubotSwingUpVectorEnv`);
- `flexarm/FlexibleLinkTip-v0`: flexible-link tip positioning with hub sensors only
  (`FlexibleLinkTipEnv`, `FlexibleLinkTipVectorEnv`);
- `flexarm/FlexibleLinkTipSensor-v0`: the same with a tip-deflection sensor (`tip_sensor=True`).

```python
import gymnasium as gym
import flexarm.envs  # registers the ids
env = gym.make("flexarm/AcrobotSwingUp-v0", render_mode="rgb_array")
envs = gym.make_vec("flexarm/AcrobotSwingUp-v0", num_envs=256)  # one native call per step
```

The vector environments follow gymnasium 1.x's `VectorEnv` API with next-step autoreset; the
continuous ones step all copies in one `flexarm.Simulator` call. See `acrobot_v1` for the
parity environment and `_sim_env` and `tasks` for the conventions of the continuous ones.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym

from ._sim_env import SimEnv, SimVectorEnv, Task
from .acrobot_v1 import AcrobotV1Env, AcrobotV1VectorEnv
from .tasks import SwingUp, TipPositioning, acrobot_swing_up, pendubot_swing_up


class AcrobotSwingUpEnv(SimEnv):
    """Acrobot swing-up and balance (`tasks.acrobot_swing_up`)."""

    def __init__(self, render_mode: str | None = None) -> None:
        super().__init__(acrobot_swing_up(), render_mode)


class AcrobotSwingUpVectorEnv(SimVectorEnv):
    """`num_envs` acrobot swing-ups in one simulator."""

    def __init__(
        self,
        num_envs: int = 1,
        render_mode: str | None = None,
        max_episode_steps: int | None = None,
        threads: int | None = None,
    ) -> None:
        super().__init__(acrobot_swing_up(), num_envs, render_mode, max_episode_steps, threads)


class PendubotSwingUpEnv(SimEnv):
    """Pendubot swing-up and balance (`tasks.pendubot_swing_up`)."""

    def __init__(self, render_mode: str | None = None) -> None:
        super().__init__(pendubot_swing_up(), render_mode)


class PendubotSwingUpVectorEnv(SimVectorEnv):
    """`num_envs` pendubot swing-ups in one simulator."""

    def __init__(
        self,
        num_envs: int = 1,
        render_mode: str | None = None,
        max_episode_steps: int | None = None,
        threads: int | None = None,
    ) -> None:
        super().__init__(pendubot_swing_up(), num_envs, render_mode, max_episode_steps, threads)


class FlexibleLinkTipEnv(SimEnv):
    """Flexible-link tip positioning (`tasks.TipPositioning`), with or without the tip
    deflection in the observation."""

    def __init__(self, render_mode: str | None = None, tip_sensor: bool = False) -> None:
        super().__init__(TipPositioning(tip_sensor=tip_sensor), render_mode)


class FlexibleLinkTipVectorEnv(SimVectorEnv):
    """`num_envs` flexible-link tip positionings in one simulator."""

    def __init__(
        self,
        num_envs: int = 1,
        render_mode: str | None = None,
        max_episode_steps: int | None = None,
        threads: int | None = None,
        tip_sensor: bool = False,
    ) -> None:
        super().__init__(
            TipPositioning(tip_sensor=tip_sensor), num_envs, render_mode, max_episode_steps, threads
        )


_ENVS: list[tuple[str, type, type, int, dict[str, Any]]] = [
    ("flexarm/Acrobot-v1", AcrobotV1Env, AcrobotV1VectorEnv, 500, {}),
    ("flexarm/AcrobotSwingUp-v0", AcrobotSwingUpEnv, AcrobotSwingUpVectorEnv, 200, {}),
    ("flexarm/PendubotSwingUp-v0", PendubotSwingUpEnv, PendubotSwingUpVectorEnv, 200, {}),
    ("flexarm/FlexibleLinkTip-v0", FlexibleLinkTipEnv, FlexibleLinkTipVectorEnv, 150, {}),
    ("flexarm/FlexibleLinkTipSensor-v0", FlexibleLinkTipEnv, FlexibleLinkTipVectorEnv, 150,
     {"tip_sensor": True}),
]  # fmt: skip


def register_envs() -> None:
    """Registers every `flexarm/` id with gymnasium (done on import; idempotent)."""
    for env_id, single, vector, steps, kwargs in _ENVS:
        if env_id in gym.registry:
            continue
        gym.register(
            id=env_id,
            entry_point=single,
            vector_entry_point=vector,
            max_episode_steps=steps,
            reward_threshold=-100.0 if env_id == "flexarm/Acrobot-v1" else None,
            kwargs=kwargs,
        )


register_envs()

__all__ = [
    "AcrobotSwingUpEnv",
    "AcrobotSwingUpVectorEnv",
    "AcrobotV1Env",
    "AcrobotV1VectorEnv",
    "FlexibleLinkTipEnv",
    "FlexibleLinkTipVectorEnv",
    "PendubotSwingUpEnv",
    "PendubotSwingUpVectorEnv",
    "SimEnv",
    "SimVectorEnv",
    "SwingUp",
    "Task",
    "TipPositioning",
    "acrobot_swing_up",
    "pendubot_swing_up",
    "register_envs",
]
