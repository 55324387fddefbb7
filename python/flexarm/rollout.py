"""`flexarm.rollout`: batch simulation on all cores.

```python
res = fa.rollout(model, controller, x0, dt=0.002, steps=2500)
res.t, res.x, res.u, res.status      # (T,), (N, T, nx), (N, T, nu), (N,)
res = fa.rollout(model, controller, x0, dt=0.002, steps=2500, outputs=["tip_position", "energy"])
res.y, res.output_names              # (N, T, ny) recorded outputs, their ny labels
```

`model` is one model (shared by the batch) or a list of `N` models of one kind (per-rollout
parameters, for Monte Carlo studies). `x0` is `(nx,)` or `(N, nx)`. Timing: the state advances
in sample intervals `dt` (s); the controller is evaluated every `control_every` intervals and
held (zero-order hold); every `record_every` intervals the state and input are recorded
(`record_every=0`: only `x_final`, in constant memory). `x[:, 0]` is `x0`.

`outputs` are recorded by the engine at the same records as `x` (MuJoCo's `sensordata`):
any model output (`joint`, `tip_position`, `tip_angle`, `reflected_tip`, `point:<alpha>`)
and `energy` (kinetic, potential; J), each with an optional component `:<i>`
(`"tip_angle:0"`). `y[i, k]` equals `model.output(x[i, k], name)` (and `model.energy(x[i, k])`)
bit for bit; labels as `Model.output_names` gives them (`tip_x`, `tip_y`, `tip_angle[0]`,
`kinetic_energy`, `potential_energy`).

A rollout that fails (non-finite values, a state beyond `state_bound`, a mass matrix that
lost definiteness, an adaptive-step failure) stops with its `status` set and the step index in
`fail_step`; its remaining records are NaN, `x_final` is its last good state, and the batch
carries on. Results are bit-identical for any `threads`.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from . import _flexpy
from ._validation import as_float_array, positive_float, positive_int, require_finite
from .controllers import Controller
from .models import Model, native_models
from .results import RolloutResult

STATUS_NAMES = ("ok", "non_finite", "diverged", "model_error", "step_failure", "cancelled")
INTEGRATORS = ("euler", "semi_implicit_euler", "rk4", "dopri5", "rosenbrock")


def _tqdm_bar(total: int) -> tuple[Any, Callable[[int, int], None]]:
    from tqdm import tqdm

    bar = tqdm(total=total, unit="rollout", desc="rollouts")

    def update(done: int, _total: int) -> None:
        bar.n = done
        bar.refresh()

    return bar, update


def _available_memory() -> int | None:
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def rollout(
    model: Model | Sequence[Model],
    controller: Controller | Callable[[float, np.ndarray], Any],
    x0: Any,
    *,
    dt: float,
    steps: int,
    integrator: str = "rk4",
    record_every: int = 1,
    control_every: int = 1,
    rtol: float = 1e-8,
    atol: float = 1e-10,
    state_bound: float = 1e6,
    threads: int | None = None,
    progress: bool | Callable[[int, int], Any] | None = None,
    outputs: Sequence[str] = (),
) -> RolloutResult:
    """Runs a batch of rollouts (see the module docstring). `dt` in s; `rtol`/`atol` are the
    tolerances of `integrator="dopri5"`; `threads=None` uses every core; `progress(done,
    total)` is called from time to time (`progress=True`: a tqdm bar on stderr).
    `integrator="rosenbrock"` (RODAS3, L-stable) takes one linearly implicit step per `dt` and
    stays stable for stiff flexible modes. `outputs`: names of the outputs recorded into `y`."""
    natives = native_models(model)
    first = model if isinstance(model, Model) else model[0]
    dt = positive_float(dt, "dt")
    steps = positive_int(steps, "steps")
    record_every = positive_int(record_every, "record_every", minimum=0)
    control_every = positive_int(control_every, "control_every")
    if not isinstance(integrator, str) or integrator not in INTEGRATORS:
        raise ValueError(f"integrator = {integrator!r} is unknown: expected one of {INTEGRATORS}")
    rtol = positive_float(rtol, "rtol")
    atol = positive_float(atol, "atol")
    state_bound = positive_float(state_bound, "state_bound")
    if threads is not None:
        threads = positive_int(threads, "threads")

    x0 = as_float_array(x0, "x0")
    if x0.ndim == 1:
        x0 = x0[None, :]
    if x0.ndim != 2 or x0.shape[1] != first.nx or x0.shape[0] == 0:
        raise ValueError(
            f"x0 must have shape ({first.nx},) or (N >= 1, {first.nx}), got {x0.shape}"
        )
    require_finite(x0, "x0")
    n = x0.shape[0]
    if len(natives) not in (1, n):
        raise ValueError(f"got {len(natives)} models for {n} initial states: pass 1 or {n}")

    if isinstance(outputs, str):
        outputs = [outputs]
    outputs = list(outputs)
    ny = len(_flexpy.output_labels(natives[0], outputs))
    needed = _flexpy.recorded_bytes(n, steps, record_every, first.nx, first.nu, ny)
    available = _available_memory()
    if needed is None or (available is not None and needed > available):
        size = "more than the address space" if needed is None else f"{needed / 2**30:.2f} GiB"
        raise MemoryError(
            f"the recorded trajectories need {size} but only "
            f"{(available or 0) / 2**30:.2f} GiB is available: record fewer samples "
            "(record_every=k), use record_every=0 for final states only, or split the batch"
        )

    if isinstance(controller, Controller):
        controller.check_period(control_every * dt)
        native_ctrl = controller.build(first)
    elif callable(controller):
        native_ctrl = controller
    else:
        raise TypeError(
            "controller must be a flexarm controller or a callable (t, x) -> u, "
            f"got {type(controller).__name__}"
        )
    bar, callback = _tqdm_bar(n) if progress is True else (None, progress or None)
    start = time.perf_counter()
    try:
        out = _flexpy.rollout(
            natives, native_ctrl, x0,
            dt=dt, steps=steps, control_every=control_every, record_every=record_every,
            integrator=integrator, rtol=rtol, atol=atol, state_bound=state_bound,
            threads=threads, progress=callback, outputs=outputs,
        )  # fmt: skip
    finally:
        if bar is not None:
            bar.close()
    wall = time.perf_counter() - start
    t_count = out["x"].shape[1]
    return RolloutResult(
        t=np.arange(t_count, dtype=np.float64) * (record_every * dt),
        x=out["x"],
        u=out["u"],
        x_final=out["x_final"],
        status=np.asarray(STATUS_NAMES, dtype=object)[out["status"]].astype(str),
        fail_step=out["fail_step"],
        dt=dt,
        record_every=record_every,
        y=out["y"],
        output_names=tuple(out["output_names"]),
        model=model,
        wall_time=wall,
    )


__all__ = ["INTEGRATORS", "STATUS_NAMES", "RolloutResult", "rollout"]
