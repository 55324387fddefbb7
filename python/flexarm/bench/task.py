"""A benchmark task: what every controller in a comparison is tuned and judged on.

A `Task` fixes the nominal model (what controllers are designed for), the plant distribution
(`sample(rng, n)`: uncertain plants and initial states), the actuator (torque limit `u_max`,
sample period `dt * control_every`), what the controller measures, the horizon, the metrics
and the objective (a weighted sum of metrics, failed rollouts penalised). Its plant sets are
seeded: the training set (`split="train"`) from `SeedSequence([seed, 0])`, the evaluation set
(`split="eval"`) from `SeedSequence([seed, 1])`, drawn independently, so a tuner that only
asks for the training set cannot fit the evaluation set.

Sensors: the controllers read the state at each control sample (zero-order hold on the
input), exactly unless the task has `sensor_noise`: then every controller runs inside the
native `Disturbed` wrapper with band-limited Gaussian measurement noise on the listed state
components, seeded by the task's `seed` and the rollout index: every controller evaluated
on its own sees the same noise on the same plant (in a tuning generation, member `j` gets the
realizations of rollouts `j n .. (j + 1) n - 1`, also when the generation is split over a
cluster: a part starting at member `a` runs with the noise's rollout offset `a n`).
`quantization` (a step per state component, e.g. an encoder's count) and `input_delay`
(whole control periods) put the controller behind the native `SensorActuator` wrapper: it
measures `round(x_i / q_i) * q_i` of the (noisy) state and its input reaches the plant
`input_delay` periods later (zero before), for every model.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from ..controllers import (
    Controller,
    Disturbed,
    Noise,
    Population,
    Saturated,
    SensorActuator,
)
from ..models import Model
from ..rollout import RolloutResult, rollout

SPLITS = ("train", "eval")


@dataclasses.dataclass(frozen=True)
class PlantSet:
    """`models` (one per rollout), initial states `x0 (n, nx)` and a table of the sampled
    parameters `params` (name -> `(n,)`)."""

    models: tuple[Model, ...]
    x0: np.ndarray
    params: Mapping[str, np.ndarray]

    def __len__(self) -> int:
        return len(self.models)


@dataclasses.dataclass(frozen=True)
class Evaluation:
    """One batch: `metrics` name -> `(n,)` per rollout, `cost (n,)` (the task's objective per
    rollout, failures penalised), `success (n,)` bool, `result` the rollout record."""

    metrics: dict[str, np.ndarray]
    cost: np.ndarray
    success: np.ndarray
    result: RolloutResult


@dataclasses.dataclass(frozen=True, eq=False)
class Task:
    """A named, versioned benchmark task (see the module docstring).

    `sample(rng, n) -> PlantSet`; `metrics(result, plants) -> {name: (n,)}`; `weights`:
    metric name -> weight of the objective; `failure_penalty`: the cost of a rollout that
    failed (not `ok`, or a weighted metric not finite); `succeeded(metrics) -> (n,) bool`.
    `dt` (s), `steps`, `control_every` (the controller's sample period is `dt *
    control_every`), `u_max` (N m, per input), `outputs`: recorded model outputs.
    `sensor_noise`: `(state index, std, bandwidth)` rows, measurement noise of standard
    deviation `std` (the component's unit) and corner frequency `bandwidth` (rad/s) added to
    what the controller measures. `quantization`: `(state index, step)` rows, the measured
    component rounded to a multiple of `step` (its unit) after the noise; `input_delay`:
    control periods between computing an input and applying it."""

    name: str
    version: int
    doc: str
    nominal: Model
    sample: Callable[[np.random.Generator, int], PlantSet]
    metrics: Callable[[RolloutResult, PlantSet], dict[str, np.ndarray]]
    weights: Mapping[str, float]
    succeeded: Callable[[dict[str, np.ndarray]], np.ndarray]
    dt: float
    steps: int
    u_max: float
    x_ref: np.ndarray
    control_every: int = 1
    record_every: int = 10
    integrator: str = "rk4"
    outputs: Sequence[str] = ()
    failure_penalty: float = 100.0
    n_train: int = 16
    n_eval: int = 64
    seed: int = 0
    sensor_noise: tuple[tuple[int, float, float], ...] = ()
    quantization: tuple[tuple[int, float], ...] = ()
    input_delay: int = 0

    @property
    def label(self) -> str:
        """`name@vVERSION`."""
        return f"{self.name}@v{self.version}"

    def replace(self, **changes: Any) -> Task:
        """A copy with fields changed (sizes, seeds, horizon for quick runs)."""
        return dataclasses.replace(self, **changes)

    def plants(self, split: str) -> PlantSet:
        """The seeded training or evaluation set (`split` = `"train"` or `"eval"`)."""
        if split not in SPLITS:
            raise ValueError(f"split = {split!r} is invalid: expected one of {SPLITS}")
        return _plants(self, split)

    def _sensed(self, controller: Controller, rollout_offset: int = 0) -> Controller:
        """`controller` reading the state through the task's sensors and acting through its
        actuator; the noise of rollout `r` is that of rollout `r + rollout_offset`."""
        if self.quantization or self.input_delay:
            steps = {int(i): float(q) for i, q in self.quantization}
            controller = SensorActuator(controller, steps, input_delay=self.input_delay)
        if not self.sensor_noise:
            return controller
        noise = [Noise(std, bandwidth, index=int(i), channel="measurement")
                 for i, std, bandwidth in self.sensor_noise]  # fmt: skip
        return Disturbed(controller, noise, seed=self.seed, rollout_offset=rollout_offset)

    def cost(self, metrics: Mapping[str, np.ndarray], ok: np.ndarray) -> np.ndarray:
        """`(n,)` objective per rollout: `sum_k weights[k] * metrics[k]`, or `failure_penalty`
        where the rollout failed or a weighted metric is not finite."""
        total = np.zeros(ok.shape[0])
        for name, w in self.weights.items():
            total = total + w * np.asarray(metrics[name], dtype=np.float64)
        bad = ~ok | ~np.isfinite(total)
        return np.where(bad, self.failure_penalty, total)

    def run(
        self,
        controllers: Controller | Sequence[Controller],
        split: str,
        *,
        threads: int | None = None,
        first_member: int = 0,
    ) -> Evaluation:
        """Runs one controller, or a population (each member on every plant of `split`, member
        `j` on rollouts `j * n .. (j + 1) * n - 1`), in one batch rollout call. Controllers
        are built for the nominal model and limited to `|u| <= u_max`. `first_member`: the
        members are those of a larger population from member `first_member` on (a part of a
        generation run elsewhere): the sensor noise is the one they get in the whole."""
        plants = self.plants(split)
        members = [controllers] if isinstance(controllers, Controller) else list(controllers)
        if not members:
            raise ValueError("controllers is empty: expected at least one controller")
        n = len(plants)
        offset = first_member * n
        # The actuator's limit belongs to the task: every controller runs saturated.
        limited = [Saturated(self._sensed(m, offset), [self.u_max] * self.nominal.nu)
                   for m in members]  # fmt: skip
        ctrl = Population(limited, n, design_model=self.nominal)
        models = list(plants.models) * len(members)
        x0 = np.tile(plants.x0, (len(members), 1))
        res = rollout(
            models,
            ctrl,
            x0,
            dt=self.dt,
            steps=self.steps,
            integrator=self.integrator,
            control_every=self.control_every,
            record_every=self.record_every,
            threads=threads,
            outputs=list(self.outputs),
        )
        tiled = PlantSet(
            tuple(models), x0, {k: np.tile(v, len(members)) for k, v in plants.params.items()}
        )
        metrics = self.metrics(res, tiled)
        return Evaluation(metrics, self.cost(metrics, res.ok), self.succeeded(metrics), res)


@functools.lru_cache(maxsize=32)
def _cached(task: Task, split: str) -> PlantSet:
    index = SPLITS.index(split)
    n = task.n_train if split == "train" else task.n_eval
    rng = np.random.default_rng(np.random.SeedSequence([task.seed, index]))
    return task.sample(rng, n)


def _plants(task: Task, split: str) -> PlantSet:
    return _cached(task, split)


__all__ = ["SPLITS", "Evaluation", "PlantSet", "Task"]
