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
carries on. Results are bit-identical for any `threads`. An overflow inside an integrator stage
is `non_finite` (a blow-up); `model_error` means a model state that is truly invalid.

A callable controller `fn(t, x (N, nx))` returns `(N, nu)` inputs, or `(nu,)` (the same inputs
for every rollout); with `nu = 1` also `(N,)`. Any other shape (a transposed `(nu, N)` array),
`None`, complex or non-numeric output is an error naming the callable.

Memory: the recorded arrays (`N * T * (nx + nu + ny)` float64) are checked against the memory
the process may still take (the smallest of free memory, `RLIMIT_AS`/`RLIMIT_DATA` and the
cgroup limit, `available_memory()`) before the run, and allocated fallibly: too large a batch
is a `MemoryError` naming the sizes. When numpy frees a large record array (1 MiB and more),
its memory is kept for the next batch of about the same size (`FLEXARM_RECORD_CACHE_MB`, default
the smaller of 1 GiB and an eighth of the machine's memory; 0 switches it off): a loop of
batches then skips the kernel's page faults, half the time of a batch that records every step.
`release_record_memory()` frees it; a batch that would not fit frees it first. The cache never
changes results (a batch writes every record it takes). Ctrl-C stops a batch within one
integration step of each running rollout (a few milliseconds) and raises `KeyboardInterrupt`.
"""

from __future__ import annotations

import importlib
import inspect
import os
import sys
import time
import types
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from . import _flexpy
from ._validation import as_float_array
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


def _on_dask(client: Any, chunk: int, model: Any, controller: Any, x0: Any, progress: Any,
             kwargs: dict[str, Any]) -> RolloutResult:  # fmt: skip
    from .distributed import map_rollouts

    x0 = as_float_array(x0, "x0")
    bar, callback = (
        _tqdm_bar(x0.shape[0] if x0.ndim == 2 else 1)
        if progress is True
        else (None, progress or None)
    )
    try:
        return map_rollouts(client, model, controller, x0, chunk=chunk, progress=callback,
                            **kwargs)  # fmt: skip
    finally:
        if bar is not None:
            bar.close()


def _read_int(path: str) -> int | None:
    try:
        text = Path(path).read_text().split()[0]
    except (OSError, IndexError):
        return None
    return int(text) if text.isdigit() else None  # cgroup "max" means no limit


def _cgroup_headroom() -> int | None:
    """Bytes the process's cgroup (v2, or v1 memory controller) may still use."""
    try:
        lines = Path("/proc/self/cgroup").read_text().splitlines()
    except OSError:
        return None
    best: int | None = None
    for line in lines:
        _, controllers, path = line.split(":", 2)
        if controllers == "":  # v2 unified hierarchy
            base = "/sys/fs/cgroup" + path.rstrip("/")
            files = ("memory.max", "memory.current")
        elif "memory" in controllers.split(","):
            base = "/sys/fs/cgroup/memory" + path.rstrip("/")
            files = ("memory.limit_in_bytes", "memory.usage_in_bytes")
        else:
            continue
        # The limit of any ancestor applies too: walk up to the root.
        while True:
            limit, used = _read_int(f"{base}/{files[0]}"), _read_int(f"{base}/{files[1]}")
            if limit is not None and limit < 2**60:
                room = max(limit - (used or 0), 0)
                best = room if best is None else min(best, room)
            if base.count("/") <= 3:
                break
            base = base.rsplit("/", 1)[0]
    return best


def available_memory() -> int | None:
    """Bytes a new allocation may take: the smallest of the free physical memory
    (`MemAvailable`), the headroom under the address-space and data limits (`RLIMIT_AS`,
    `RLIMIT_DATA`, minus what the process maps now) and under its cgroup's memory limit. `None`
    if none of them can be read (not Linux)."""
    bounds: list[int] = []
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                bounds.append(int(line.split()[1]) * 1024)
    except (OSError, ValueError):
        try:
            bounds.append(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
        except (ValueError, OSError, AttributeError):
            pass
    try:
        import resource

        page = os.sysconf("SC_PAGE_SIZE")
        statm = Path("/proc/self/statm").read_text().split()
        mapped, data = int(statm[0]) * page, int(statm[5]) * page
        for which, used in ((resource.RLIMIT_AS, mapped), (resource.RLIMIT_DATA, data)):
            soft = resource.getrlimit(which)[0]
            if soft != resource.RLIM_INFINITY:
                bounds.append(max(soft - used, 0))
    except (ImportError, OSError, ValueError, IndexError, AttributeError):
        pass
    cgroup = _cgroup_headroom()
    if cgroup is not None:
        bounds.append(cgroup)
    return min(bounds) if bounds else None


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
    client: Any = None,
    chunk: int = 1024,
    first_rollout: int = 0,
    study_rollouts: int | None = None,
) -> RolloutResult:
    """Runs a batch of rollouts (see the module docstring). `dt` in s; `rtol`/`atol` are the
    tolerances of `integrator="dopri5"`; `threads=None` uses every core; `progress(done,
    total)` is called from time to time (`progress=True`: a tqdm bar on stderr).
    `integrator="rosenbrock"` (RODAS3, L-stable) takes one linearly implicit step per `dt` and
    stays stable for stiff flexible modes. `outputs`: names of the outputs recorded into `y`.
    With a Dask `client` the batch runs on its workers in tasks of `chunk` rollouts
    (`flexarm.distributed.map_rollouts`; `threads` is then per task), with a result equal to
    the local call bit for bit. `first_rollout`, `study_rollouts`: this batch is rows
    `first_rollout ..` of a study of `study_rollouts` rollouts (a chunk): row `i` is rollout
    `first_rollout + i` for the controllers (a `Disturbed` noise stream, a `Population`
    member, an `OpenLoop` row), and controllers with per-rollout data are checked against
    the study's size, so chunks run separately give the results of one batch."""
    if client is not None:
        return _on_dask(client, chunk, model, controller, x0, progress, dict(
            dt=dt, steps=steps, integrator=integrator, record_every=record_every,
            control_every=control_every, rtol=rtol, atol=atol, state_bound=state_bound,
            threads=threads, outputs=outputs, first_rollout=first_rollout,
            study_rollouts=study_rollouts,
        ))  # fmt: skip
    natives = native_models(model)
    first = model if isinstance(model, Model) else model[0]
    # The settings are checked once, in Rust; Python only normalises them.
    (dt, steps, control_every, record_every, integrator, rtol, atol, state_bound,
     threads) = _flexpy.rollout_settings(
        dt=dt, steps=steps, control_every=control_every, record_every=record_every,
        integrator=integrator, rtol=rtol, atol=atol, state_bound=state_bound, threads=threads,
    )  # fmt: skip
    x0 = as_float_array(x0, "x0")
    n = x0.shape[0] if x0.ndim == 2 else 1
    if len(natives) not in (1, n):
        raise ValueError(f"got {len(natives)} models for {n} initial states: pass 1 or {n}")
    if isinstance(outputs, str):
        outputs = [outputs]
    outputs = list(outputs)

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
            memory_limit=available_memory(), first_rollout=first_rollout,
            study_rollouts=study_rollouts,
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


class _RolloutModule(types.ModuleType):
    """This module, callable: `flexarm.rollout` is the module (so that `import flexarm.rollout`
    and `import flexarm.rollout as m` give it, as for any submodule), and `fa.rollout(...)`,
    the API's documented entry point, calls the function `flexarm.rollout.rollout`. Type
    checkers see the function (the package binds it under `TYPE_CHECKING`)."""

    def __call__(self, *args: Any, **kwargs: Any) -> RolloutResult:
        return rollout(*args, **kwargs)

    def __reduce__(self) -> tuple[Any, tuple[str]]:
        # A module pickles by name; the receiving process imports it (and so gets this class).
        return importlib.import_module, (self.__name__,)


_RolloutModule.__call__.__doc__ = rollout.__doc__
sys.modules[__name__].__class__ = _RolloutModule
# `inspect.signature(fa.rollout)` and `help()` show the function's signature.
__signature__ = inspect.signature(rollout)

__all__ = ["INTEGRATORS", "STATUS_NAMES", "RolloutResult", "available_memory", "rollout"]
