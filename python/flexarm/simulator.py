"""`flexarm.Simulator`: `N` rollouts stepped one control period per call, at batch speed.

```python
sim = fa.Simulator(model, x0, dt=0.002, control_every=10, outputs=["tip_position"])
for k in range(500):
    x = sim.state                  # (N, nx) read-only live view, no copy
    sim.step(policy(x))            # u (N, nu), held over control_every * dt (zero-order hold)
sim.reset(x0, mask=done)           # restart some rollouts
sim.outputs, sim.status            # (N, ny) outputs at the current states, (N,) statuses
```

The engine (Rust) owns the model workspaces, integrators and buffers, made once here; every
argument is checked once, here, and a step checks only the shape of `u`. A float64
C-contiguous `u (N, nu)` is read in place; anything numpy converts works at the cost of one
conversion. Small batches step on the calling thread; from about 16k state updates per step
(4096 for two-link arms under RK4) the interpreter is released and the rollouts run on all
cores (the same bits either way).

`T` steps with inputs `u_k` give the states `fa.rollout` gives for the same inputs (an
open-loop controller, `control_every` the same) bit for bit, for every integrator and for
per-rollout models; `reset` starts a rollout as a new rollout starts (the adaptive
integrator's step size forgotten).

Status per rollout as in `fa.rollout` (`STATUS_NAMES`): a rollout whose input is not finite,
whose state is not finite or beyond `state_bound`, or whose model fails stops, keeps its last
good state and NaN outputs, and waits for a `reset`; `fail_step` is the sample index (since
its last reset) where it stopped.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from . import _flexpy
from ._validation import as_float_array, positive_float, positive_int
from .controllers import Controller
from .models import Model, native_models
from .rollout import INTEGRATORS, STATUS_NAMES


class Simulator:
    """`N` persistent rollouts of `model` (one model, shared, or a list of `N` models of one
    kind) from `x0` (`(nx,)` or `(N, nx)`; `n` repeats a single state `n` times).

    `dt` (s) is the sample interval, `control_every` the number of sample intervals per
    `step` (the input is held over them), `integrator` one of `INTEGRATORS` (`rtol`, `atol`
    for `"dopri5"`), `state_bound` the divergence bound of `fa.rollout`, `threads` the worker
    count for large batches (`None`: every core), `outputs` the model outputs evaluated after
    every step (names as in `fa.rollout`, `energy` included), read from `outputs`.
    `controller` (a native flexarm controller) makes `step()` without `u` run its law: the
    trajectories are `fa.rollout(model, controller, ...)`'s, with one controller instance per
    rollout kept between steps and reset by `reset`.
    """

    def __init__(
        self,
        model: Model | Sequence[Model],
        x0: Any,
        *,
        dt: float,
        control_every: int = 1,
        integrator: str = "rk4",
        rtol: float = 1e-8,
        atol: float = 1e-10,
        state_bound: float = 1e6,
        threads: int | None = None,
        outputs: Sequence[str] = (),
        n: int | None = None,
        controller: Controller | None = None,
    ) -> None:
        natives = native_models(model)
        first = model if isinstance(model, Model) else model[0]
        nx = natives[0].nx
        x0 = as_float_array(x0, "x0")
        if x0.ndim == 1:
            count = len(natives) if n is None else positive_int(n, "n")
            x0 = np.repeat(x0[None, :], count, axis=0)
        if not isinstance(integrator, str) or integrator not in INTEGRATORS:
            raise ValueError(
                f"integrator = {integrator!r} is unknown: expected one of {INTEGRATORS}"
            )
        if isinstance(outputs, str):
            outputs = [outputs]
        dt = positive_float(dt, "dt")
        control_every = positive_int(control_every, "control_every")
        native_ctrl = None
        if controller is not None:
            if not isinstance(controller, Controller):
                raise TypeError(
                    f"controller must be a flexarm controller, got {type(controller).__name__}"
                )
            controller.check_period(control_every * dt)
            native_ctrl = controller.build(first)
        self._sim = _flexpy.Simulator(
            natives, x0,
            dt=dt,
            control_every=control_every,
            integrator=integrator,
            rtol=positive_float(rtol, "rtol"),
            atol=positive_float(atol, "atol"),
            state_bound=positive_float(state_bound, "state_bound"),
            threads=None if threads is None else positive_int(threads, "threads"),
            outputs=list(outputs),
            controller=native_ctrl,
        )  # fmt: skip
        self._nx = nx
        # The native method itself: no Python frame between the caller and the engine.
        self.step = self._sim.step  # type: ignore[method-assign]

    def step(self, u: Any = None, out: np.ndarray | None = None) -> np.ndarray:
        """Advances every live rollout by one control period under `u (N, nu)` (N m; `(N,)`
        when `nu = 1`), or, without `u`, under the built-in `controller` (evaluated in Rust
        for every rollout, as `fa.rollout` evaluates it); returns the `(N, nx)` states: the
        read-only live view `state`, or `out` (float64, C-contiguous) filled with a copy."""
        return self._sim.step(u, out)

    def reset(self, x0: Any, mask: Any = None) -> None:
        """Starts every rollout (or those where the `(N,)` bool `mask` is true) afresh from
        `x0` (`(nx,)` for all, or `(N, nx)`; the selected rows finite)."""
        x0 = as_float_array(x0, "x0")
        if x0.ndim == 1 and x0.shape == (self._nx,):
            x0 = np.broadcast_to(x0, (self.n, self._nx))
        if mask is not None:
            m = np.asarray(mask)
            if m.dtype != np.bool_:
                raise TypeError(f"mask must be an array of bools, got dtype {m.dtype}")
            if m.shape != (self.n,):
                raise ValueError(f"mask must have shape ({self.n},), got {m.shape}")
            mask = m.tolist()
        self._sim.reset(x0, mask)

    @property
    def state(self) -> np.ndarray:
        """`(N, nx)` current states: a read-only view updated in place (copy it to keep it)."""
        return self._sim.state

    def copy_state_into(self, out: np.ndarray) -> None:
        """Copies the states into `out (N, nx)` (float64, C-contiguous)."""
        self._sim.copy_state_into(out)

    @property
    def outputs(self) -> np.ndarray:
        """`(N, ny)` outputs at the current states (NaN for a stopped rollout): a read-only
        view updated in place."""
        return self._sim.outputs

    @property
    def output_names(self) -> tuple[str, ...]:
        return tuple(self._sim.output_names)

    @property
    def status(self) -> np.ndarray:
        """`(N,)` status names (`STATUS_NAMES`)."""
        return np.asarray(STATUS_NAMES, dtype=object)[self._sim.status].astype(str)

    @property
    def ok(self) -> np.ndarray:
        """`(N,)` bool: rollouts still running."""
        return self._sim.status == 0

    @property
    def fail_step(self) -> np.ndarray:
        """`(N,)` sample index (since the last reset) where each rollout stopped, -1 if live."""
        return self._sim.fail_step

    @property
    def steps_taken(self) -> np.ndarray:
        """`(N,)` sample intervals since each rollout's last reset."""
        return self._sim.steps_taken

    @property
    def n(self) -> int:
        return self._sim.n

    @property
    def nx(self) -> int:
        return self._sim.nx

    @property
    def nu(self) -> int:
        return self._sim.nu

    @property
    def dt(self) -> float:
        """Sample interval (s)."""
        return self._sim.dt

    @property
    def control_every(self) -> int:
        return self._sim.control_every

    @property
    def has_controller(self) -> bool:
        """Whether `step()` without `u` runs a built-in controller."""
        return self._sim.has_controller

    @property
    def period(self) -> float:
        """Control period `control_every * dt` (s): the time one `step` advances."""
        return self._sim.control_every * self._sim.dt

    def __repr__(self) -> str:
        return (
            f"Simulator(N={self.n}, nx={self.nx}, nu={self.nu}, dt={self.dt}, "
            f"control_every={self.control_every})"
        )


__all__ = ["Simulator"]
