"""Rollout results as files and tables: `res.save(path)`, `fa.load(path)`, `res.to_dataframe()`,
`res.to_xarray()`, `res.output(name)`.

```python
res = fa.rollout(acro, ctrl, x0, dt=0.002, steps=2500, outputs=["tip_angle:0"])
res.save("run.npz")                 # readable by `flexarm plot`, `animate`, `analyze`
res = fa.load("run.npz")            # the same arrays, and the model rebuilt from the file
res.output("tip_angle:0")           # (N, T) from the engine-recorded outputs
df = res.to_dataframe()             # long table: rollout, t, one column per state/input/output
```

A results file is an `.npz` (one `.npy` per array, compressed) with a JSON `metadata` entry;
`flexarm rollout`, `flexarm demo` and `RolloutResult.save` all write the same layout, described
by `REQUIRED` and `check_results`. Reading a file is bounded: before anything is decompressed,
every array's size is taken from its `.npy` header and checked against the declared zip entry
size and against `max_bytes` (default: the memory available), so a corrupt header or a
compression bomb is refused with a one-line error naming the file and the key.
"""

from __future__ import annotations

import dataclasses
import json
import os
import zipfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .errors import FlexarmError

# Arrays every results file holds, and their dtype kinds (`f` float, `i` integer, `U` text).
REQUIRED = {"t": "f", "x": "f", "u": "f", "x_final": "f", "status": "U", "fail_step": "i"}
OPTIONAL = {"y": "f", "output_names": "U", "x0": "f", "target": "f", "sweep_values": "f"}
# Text arrays hold short labels: longer items mean a file that is not ours.
MAX_TEXT_ITEM = 64
# The metadata entry (one JSON text) may hold a whole spec with explicit arrays.
MAX_METADATA = 2**24
_FALLBACK_LIMIT = 4 * 2**30


class ResultsFileError(FlexarmError, ValueError):
    """A file that is not a readable flexarm results file; the message names the file and the
    key (array or metadata entry) at fault."""


def _memory_limit() -> int:
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return _FALLBACK_LIMIT


def _fail(path: Path, key: str, message: str) -> ResultsFileError:
    where = f"{path}: {key}: " if key else f"{path}: "
    return ResultsFileError(where + message)


def _read_member(
    zf: zipfile.ZipFile, info: zipfile.ZipInfo, path: Path, key: str, budget: int
) -> np.ndarray:
    """One `.npy` member, its header checked before its data are decompressed."""
    fmt = np.lib.format
    with zf.open(info) as handle:
        try:
            version = fmt.read_magic(handle)
            if version == (1, 0):
                shape, fortran, dtype = fmt.read_array_header_1_0(handle)
            elif version in ((2, 0), (3, 0)):
                shape, fortran, dtype = fmt.read_array_header_2_0(handle)
            else:
                raise ValueError(f"unsupported .npy version {version}")
        except ValueError as exc:
            raise _fail(path, key, f"not a .npy array ({exc})") from exc
        if dtype.hasobject or dtype.kind not in "biufcU" or dtype.fields is not None:
            raise _fail(path, key, f"dtype {dtype} is not allowed (numbers or text only)")
        limit = MAX_METADATA if key == "metadata" else MAX_TEXT_ITEM
        if dtype.kind == "U" and dtype.itemsize > 4 * limit:
            raise _fail(
                path, key, f"text items of {dtype.itemsize // 4} characters (at most {limit})"
            )
        count = 1
        for d in shape:
            count *= int(d)
        nbytes = count * dtype.itemsize
        header = handle.tell()
        if nbytes > budget:
            raise _fail(
                path,
                key,
                f"the header claims {count:.4g} elements ({nbytes / 2**20:.4g} "
                f"MiB), more than the {budget / 2**20:.4g} MiB this file may use",
            )
        if info.file_size != header + nbytes:
            raise _fail(
                path,
                key,
                f"the header claims {nbytes} bytes of data but the entry holds "
                f"{info.file_size - header}",
            )
        data = handle.read(nbytes)
    if len(data) != nbytes:
        raise _fail(path, key, f"truncated: {len(data)} of {nbytes} bytes")
    order = "F" if fortran else "C"
    return np.frombuffer(data, dtype=dtype).reshape(shape, order=order).copy(order="C")


def read_npz(
    path: str | os.PathLike[str], max_bytes: int | None = None
) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """`(arrays, metadata)` of an `.npz` with a JSON `metadata` entry, reading at most
    `max_bytes` of array data in total (default: the available memory). Raises
    `ResultsFileError` (a `ValueError`) for anything else; `FileNotFoundError` if absent."""
    path = Path(path)
    budget = _memory_limit() if max_bytes is None else int(max_bytes)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such file")
    if path.stat().st_size == 0:
        raise _fail(path, "", "empty file (0 bytes), not a results file")
    try:
        zf = zipfile.ZipFile(path)
    except (zipfile.BadZipFile, OSError) as exc:
        raise _fail(path, "", f"not an .npz archive ({exc})") from exc
    arrays: dict[str, np.ndarray] = {}
    with zf:
        infos = zf.infolist()
        declared = sum(i.file_size for i in infos)
        if declared > budget:
            raise _fail(
                path,
                "",
                f"its entries expand to {declared / 2**20:.4g} MiB, more than "
                f"the {budget / 2**20:.4g} MiB allowed",
            )
        for info in infos:
            if not info.filename.endswith(".npy"):
                raise _fail(path, info.filename, "unexpected entry (an .npz holds .npy arrays)")
            key = info.filename[: -len(".npy")]
            try:
                arrays[key] = _read_member(zf, info, path, key, budget)
            except (zipfile.BadZipFile, OSError, EOFError) as exc:
                raise _fail(path, key, f"corrupt entry ({exc})") from exc
    raw = arrays.pop("metadata", None)
    if raw is None:
        raise _fail(path, "metadata", "missing (not a results file of flexarm)")
    try:
        metadata = json.loads(str(raw))
    except ValueError as exc:
        raise _fail(path, "metadata", f"not JSON ({exc})") from exc
    if not isinstance(metadata, dict):
        raise _fail(path, "metadata", "expected a JSON object")
    return arrays, metadata


def check_results(path: Path, arrays: dict[str, np.ndarray], metadata: dict[str, Any]) -> None:
    """Checks that `arrays` and `metadata` form a results file: the model entry (a known kind,
    parameters as a dict, `nq`, `nu`, `n_joints`), the dtypes and consistent shapes of every
    array (`t (T,)`, `x (N, T, nx)` with `nx = 2 nq` unless stored, `u (N, T, nu)`, ...)."""
    from . import _flexpy

    model = metadata.get("model")
    if not isinstance(model, dict):
        raise _fail(path, "metadata.model", "missing or not a table")
    kind = model.get("kind")
    kinds = _flexpy.model_kinds()
    if not isinstance(kind, str) or kind not in kinds:
        raise _fail(
            path,
            "metadata.model.kind",
            f"unknown model kind {kind!r} (expected one of {', '.join(kinds)})",
        )
    if not isinstance(model.get("params"), dict):
        raise _fail(
            path,
            "metadata.model.params",
            f"expected a dict, got {type(model.get('params')).__name__}",
        )
    for name in ("nq", "nu", "n_joints"):
        v = model.get(name)
        if not isinstance(v, int) or isinstance(v, bool) or not 0 <= v <= 10_000:
            raise _fail(path, f"metadata.model.{name}", f"expected a count, got {v!r}")
    nq, nu = model["nq"], model["nu"]
    for key, kind_char in {**REQUIRED, **OPTIONAL}.items():
        if key not in arrays:
            if key in REQUIRED:
                raise _fail(path, key, "missing (not a results file of flexarm)")
            continue
        a = arrays[key]
        ok = a.dtype.kind == kind_char or (kind_char == "f" and a.dtype.kind in "iu")
        if not ok:
            raise _fail(path, key, f"dtype {a.dtype} where {_KIND_NAMES[kind_char]} expected")
    t, x = arrays["t"], arrays["x"]
    if t.ndim != 1:
        raise _fail(path, "t", f"expected shape (T,), got {t.shape}")
    # `nx` is stored since the motor currents (states after the velocities); older files have
    # `x = [q, qdot]`.
    nx = model.get("nx", 2 * nq)
    if not isinstance(nx, int) or isinstance(nx, bool) or not 2 * nq <= nx <= 2 * nq + 10_000:
        raise _fail(path, "metadata.model.nx", f"expected a count >= 2 nq, got {nx!r}")
    if x.ndim != 3 or x.shape[2] != nx:
        raise _fail(path, "x", f"expected shape (N, T, {nx}) for this model, got {x.shape}")
    n, t_count = x.shape[0], x.shape[1]
    if t_count != t.size:
        raise _fail(path, "t", f"{t.size} record times for {t_count} records in x")
    expect = {
        "u": (n, t_count, nu),
        "x_final": (n, nx),
        "status": (n,),
        "fail_step": (n,),
        "x0": (n, nx),
        "target": (nx,),
        "sweep_values": (n,),
    }
    for key, shape in expect.items():
        if key in arrays and arrays[key].shape != shape:
            raise _fail(path, key, f"expected shape {shape}, got {arrays[key].shape}")
    if "y" in arrays:
        y = arrays["y"]
        if y.ndim != 3 or y.shape[:2] != (n, t_count):
            raise _fail(path, "y", f"expected shape ({n}, {t_count}, ny), got {y.shape}")
        names = arrays.get("output_names", np.array([], dtype="U1"))
        if names.shape != (y.shape[2],):
            raise _fail(path, "output_names", f"expected {y.shape[2]} labels, got {names.shape}")
    for key, a in arrays.items():
        if key.startswith("metric_") and a.shape != (n,):
            raise _fail(path, key, f"expected shape ({n},), got {a.shape}")
    try:
        native = native_model(metadata)
    except (ValueError, TypeError, KeyError, AttributeError) as exc:
        raise _fail(
            path,
            "metadata.model.params",
            f"do not build a {kind} model "
            f"({str(exc).splitlines()[0] if str(exc) else type(exc).__name__})",
        ) from exc
    if (native.nq, native.nu, native.nx) != (nq, nu, nx):
        raise _fail(
            path,
            "metadata.model",
            f"nq = {nq}, nu = {nu}, nx = {nx} but the parameters build a "
            f"model with nq = {native.nq}, nu = {native.nu}, nx = {native.nx}",
        )


_KIND_NAMES = {"f": "a float array", "i": "an integer array", "U": "a text array"}


def read_results(
    path: str | os.PathLike[str], max_bytes: int | None = None
) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """`(arrays, metadata)` of a results file, read with bounded memory (`read_npz`) and
    checked (`check_results`)."""
    path = Path(path)
    arrays, metadata = read_npz(path, max_bytes)
    check_results(path, arrays, metadata)
    return arrays, metadata


def native_model(
    metadata: dict[str, Any], arrays: dict[str, np.ndarray] | None = None, i: int | None = None
):  # type: ignore[no-untyped-def]
    """The native model (`flexarm._flexpy.Model`) a results file was run with, rebuilt from
    its metadata; rollout `i`'s own model when a sweep changed one of its parameters."""
    from . import _flexpy

    model = metadata["model"]
    params = dict(model["params"])
    sweep = metadata.get("sweep")
    if sweep and arrays is not None and i is not None and "sweep_values" in arrays:
        params[sweep["parameter"]] = float(arrays["sweep_values"][i])
    if model.get("native", False):
        # Written by `RolloutResult.save` or `flexarm demo`: the engine's own parameters.
        return _flexpy.build_model(model["kind"], params)
    # Written by `flexarm rollout`: the parameters as a spec gives them.
    from .cli.spec import MODELS

    return MODELS[model["kind"]].build(**params).native


def python_model(
    metadata: dict[str, Any], arrays: dict[str, np.ndarray] | None = None, i: int | None = None
):  # type: ignore[no-untyped-def]
    """The `flexarm` model (a `fa.Model` subclass, with names and the analysis methods) a
    results file was run with, rebuilt from the parameters its metadata carries (the Rust
    schema's, `model.parameters()`, for files of `save` and `demo`; the spec's for files of
    `flexarm rollout`), for every model kind."""
    model = metadata["model"]
    params = dict(model["params"])
    sweep = metadata.get("sweep")
    if sweep and arrays is not None and i is not None and "sweep_values" in arrays:
        params[sweep["parameter"]] = float(arrays["sweep_values"][i])
    if not model.get("native", False):
        from .cli.spec import MODELS

        return MODELS[model["kind"]].build(**params)
    return model_from_parameters(model["kind"], params)


def model_from_parameters(kind: str, params: dict[str, Any]):  # type: ignore[no-untyped-def]
    """The Python model of `kind` from its schema parameters (`model.parameters()`, as a
    results file stores them: nested tables as lists of dicts, arrays as lists), the same
    model bit for bit (the classes pass them to `_flexpy.build_model` unchanged)."""
    from . import models as m

    simple = {
        "acrobot": m.Acrobot,
        "pendubot": m.Pendubot,
        "two_link": m.TwoLinkArm,
        "flexible_link": m.FlexibleLink,
    }
    if kind in simple:
        return simple[kind](**params)
    fields = {f.name for f in dataclasses.fields(m.Link)}

    def links() -> list[Any]:
        return [m.Link(**{k: v for k, v in p.items() if k in fields}) for p in params["links"]]

    # The drives' model-level settings (files written before them have none).
    drive = {k: params[k] for k in ("friction_smoothing", "input_type", "input_delay")
             if k in params}  # fmt: skip
    if kind == "planar_chain":
        return m.PlanarChain(
            links(),
            gravity=params["gravity"],
            centrifugal_stiffening=params.get("centrifugal_stiffening", False),
            **drive,
        )
    if kind == "flexible_joint_arm":
        joints = [m.ElasticJoint(**j) for j in params["joints"]]
        return m.FlexibleJointArm(links(), joints, gravity=params["gravity"], **drive)
    raise ResultsFileError(f"model kind {kind!r} cannot be rebuilt in Python")


def input_labels(model: Any) -> list[str]:
    """What each input of `model` (a `fa.Model`) is, in input order (`["elbow torque"]` for
    an Acrobot): the Rust schema's `input_names` of its kind at the joints the inputs act on
    (`flexcore::schema::Schema::input_name`; `{joint}` in the last name stands for any
    further joint, numbered from 1). `input k` where a kind names none."""
    from . import _flexpy

    names = list(_flexpy.schema(model.kind)["input_names"])
    joints = model.actuated_joints() if hasattr(model, "actuated_joints") else []
    labels = []
    for k in range(int(model.nu)):
        j = joints[k] if k < len(joints) else None
        if j is None or not names or (j >= len(names) and "{joint}" not in names[-1]):
            labels.append(f"input {k + 1}")
        else:
            labels.append(names[min(j, len(names) - 1)].replace("{joint}", str(j + 1)))
    return labels


def input_unit(model: Any) -> str:
    """The unit of `model`'s inputs (a `fa.Model` or native): `"V"` for a DC motor's voltage
    (`input_type = "voltage"`), else `"N m"`."""
    native = getattr(model, "native", model)
    return "V" if native.parameters().get("input_type") == "voltage" else "N m"


def _json_safe(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value


def model_metadata(model: Any) -> dict[str, Any]:
    """The metadata entry of a model (`fa.Model` or native): kind, every parameter, sizes and
    state names, enough for `native_model` to rebuild it."""
    native = getattr(model, "native", model)
    entry = {
        "kind": native.kind,
        "native": True,
        "preset": None,
        "params": _json_safe(native.parameters()),
        "state_names": list(model.state_names()) if hasattr(model, "state_names") else [],
        "input_names": input_labels(model) if hasattr(model, "actuated_joints") else [],
        "input_unit": input_unit(model),
        "nq": int(native.nq),
        "nu": int(native.nu),
        "n_joints": int(native.n_joints),
    }
    return {**entry, **extra_state_count(native)}


def extra_state_count(native: Any) -> dict[str, int]:
    """`{"nx": nx}` for a model with states after the velocities (motor currents), else
    empty: files of the other models stay as they were (`nx = 2 nq` is implied)."""
    nx = int(native.nx)
    return {"nx": nx} if nx != 2 * int(native.nq) else {}


@dataclasses.dataclass(frozen=True)
class RolloutResult:
    """Recorded batch. Arrays are float64 and C-contiguous.

    t: `(T,)` record times (s). x: `(N, T, nx)` states. u: `(N, T, nu)` inputs (N m) applied
    from each record time on. x_final: `(N, nx)` final (or last good) states. status: `(N,)`
    strings from `STATUS_NAMES`. fail_step: `(N,)` int, the sample index where a rollout
    stopped (-1 if ok). y: `(N, T, ny)` the recorded `outputs` (NaN after a failure, as `x`);
    output_names: their `ny` labels. model: the model (or per-rollout models) it was run with,
    when known (`fa.rollout` and `fa.load` set it); wall_time: seconds the engine ran.
    """

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    x_final: np.ndarray
    status: np.ndarray
    fail_step: np.ndarray
    dt: float
    record_every: int
    y: np.ndarray
    output_names: tuple[str, ...]
    model: Any = dataclasses.field(default=None, repr=False, compare=False)
    wall_time: float | None = dataclasses.field(default=None, compare=False)

    @property
    def ok(self) -> np.ndarray:
        """`(N,)` bool: rollouts that ran to the end."""
        return self.status == "ok"

    @property
    def n_rollouts(self) -> int:
        return int(self.x_final.shape[0])

    def summary(self) -> dict[str, int]:
        """Counts per status."""
        names, counts = np.unique(self.status, return_counts=True)
        return {str(k): int(v) for k, v in zip(names, counts, strict=True)}

    def __repr__(self) -> str:
        n, t_count, nx = self.x.shape
        status = ", ".join(f"{k} {v}" for k, v in self.summary().items())
        span = f"t = 0 .. {self.t[-1]:.4g} s" if self.t.size else "final states only"
        lines = [
            f"RolloutResult: {n} rollouts x {t_count} records ({span}, dt = {self.dt:g} s, "
            f"every {self.record_every} step(s))",
            f"  x {self.x.shape}, u {self.u.shape}, x_final {self.x_final.shape}"
            + (f", y {self.y.shape}: {', '.join(self.output_names)}" if self.output_names else ""),
            f"  status: {status}",
        ]
        if self.wall_time is not None:
            steps = n * max(t_count - 1, 0) * max(self.record_every, 1)
            rate = (
                f", {steps / self.wall_time / 1e6:.3g} million steps/s"
                if steps and self.wall_time > 0
                else ""
            )
            lines.append(f"  wall time {self.wall_time:.3g} s{rate}")
        return "\n".join(lines)

    def output(self, name: str) -> np.ndarray:
        """A recorded output over time: `(N, T)` for one component (`"tip_angle:0"`, a label
        such as `"tip_x"`), `(N, T, k)` for an output of `k` components (`"tip_position"`).
        Only outputs passed to `fa.rollout(..., outputs=[...])` are recorded."""
        from . import _flexpy

        labels = list(self.output_names)
        if name in labels:
            return self.y[..., labels.index(name)]
        wanted = None
        if self.model is not None:
            first = self.model if not isinstance(self.model, (list, tuple)) else self.model[0]
            try:
                wanted = _flexpy.output_labels(getattr(first, "native", first), [name])
            except (ValueError, TypeError):
                wanted = None
        if wanted and all(w in labels for w in wanted):
            cols = [labels.index(w) for w in wanted]
            return self.y[..., cols[0]] if len(cols) == 1 else self.y[..., cols]
        recorded = ", ".join(labels) or "none"
        raise ValueError(
            f"output {name!r} was not recorded (recorded: {recorded}); pass "
            f"outputs=[{name!r}] to fa.rollout"
        )

    def _columns(self) -> tuple[list[str], list[str]]:
        names = None
        if self.model is not None:
            first = self.model if not isinstance(self.model, (list, tuple)) else self.model[0]
            if hasattr(first, "state_names"):
                names = list(first.state_names())
        nx, nu = self.x.shape[2], self.u.shape[2]
        states = names if names and len(names) == nx else [f"x{j}" for j in range(nx)]
        return states, [f"u{j}" for j in range(nu)]

    def to_dataframe(self):  # type: ignore[no-untyped-def]
        """A long pandas table, one row per rollout and record: `rollout`, `t` (s), one
        column per state (the model's state names), input (`u0`, ...) and recorded output
        label, and `status`. Needs pandas."""
        import pandas as pd

        n, t_count, _ = self.x.shape
        states, inputs = self._columns()
        data: dict[str, Any] = {
            "rollout": np.repeat(np.arange(n), t_count),
            "t": np.tile(self.t, n),
        }
        for j, name in enumerate(states):
            data[name] = self.x[:, :, j].ravel()
        for j, name in enumerate(inputs):
            data[name] = self.u[:, :, j].ravel()
        for j, name in enumerate(self.output_names):
            data[name] = self.y[:, :, j].ravel()
        data["status"] = np.repeat(self.status, t_count)
        return pd.DataFrame(data)

    def to_xarray(self):  # type: ignore[no-untyped-def]
        """An `xarray.Dataset` with dimensions `rollout`, `t`, `state`, `input`, `output`:
        variables `x`, `u`, `y`, `x_final`, `status`, `fail_step`. Needs xarray."""
        import xarray as xr

        states, inputs = self._columns()
        n = self.x.shape[0]
        return xr.Dataset(
            {
                "x": (("rollout", "t", "state"), self.x),
                "u": (("rollout", "t", "input"), self.u),
                "y": (("rollout", "t", "output"), self.y),
                "x_final": (("rollout", "state"), self.x_final),
                "status": (("rollout",), self.status),
                "fail_step": (("rollout",), self.fail_step),
            },
            coords={
                "rollout": np.arange(n),
                "t": self.t,
                "state": states,
                "input": inputs,
                "output": list(self.output_names),
            },
            attrs={"dt": self.dt, "record_every": self.record_every},
        )

    def save(self, path: str | os.PathLike[str], target: Sequence[float] | None = None) -> Path:
        """Writes the result as a results file (`.npz`, atomically) that `fa.load`, `flexarm
        plot`, `flexarm animate` and `flexarm analyze` read. Needs the model (results of
        `fa.rollout` carry it). `target (nx,)`: the reference state errors are measured from
        (default: the final state of rollout 0)."""
        from ._io import save_npz

        path = Path(path)
        if path.suffix != ".npz":
            raise ValueError(f"path = {str(path)!r}: expected a path ending in .npz")
        if self.model is None:
            raise ValueError("this result does not know its model (build it with fa.rollout)")
        models = self.model if isinstance(self.model, (list, tuple)) else [self.model]
        first = models[0]
        if len(models) > 1 and any(m.parameters() != first.parameters() for m in models[1:]):
            raise ValueError(
                "per-rollout models with different parameters cannot be saved in "
                "one results file yet: save each group separately"
            )
        from . import __version__

        nx = self.x.shape[2]
        tgt = self.x_final[0] if target is None else np.asarray(target, dtype=np.float64)
        if tgt.shape != (nx,):
            raise ValueError(f"target must have shape ({nx},), got {tgt.shape}")
        x0 = self.x[:, 0] if self.x.shape[1] else self.x_final
        metadata = {
            "command": "RolloutResult.save",
            "model": model_metadata(first),
            "controller": {"kind": "unknown"},
            "target": tgt.tolist(),
            "rollout": {"dt": self.dt, "record_every": self.record_every},
            "n_rollouts": self.n_rollouts,
            "versions": {"flexarm": __version__, "numpy": np.__version__},
        }
        return save_npz(
            path,
            metadata,
            t=self.t,
            x=self.x,
            u=self.u,
            x_final=self.x_final,
            status=self.status.astype("U16"),
            fail_step=self.fail_step,
            y=self.y,
            output_names=np.array(self.output_names, dtype="U32"),
            x0=x0,
            target=tgt,
        )


def load(path: str | os.PathLike[str], max_bytes: int | None = None) -> RolloutResult:
    """Reads a results file (written by `RolloutResult.save`, `flexarm rollout` or `flexarm
    demo`) into a `RolloutResult` with its model rebuilt from the metadata. The file is
    validated first and reads at most `max_bytes` (default: the available memory)."""
    path = Path(path)
    arrays, metadata = read_results(path, max_bytes)
    model = python_model(metadata)
    rollout = metadata.get("rollout") or {}
    n, t_count, _ = arrays["x"].shape
    y = arrays.get("y", np.zeros((n, t_count, 0)))
    return RolloutResult(
        t=arrays["t"].astype(np.float64),
        x=arrays["x"].astype(np.float64),
        u=arrays["u"].astype(np.float64),
        x_final=arrays["x_final"].astype(np.float64),
        status=arrays["status"].astype(str),
        fail_step=arrays["fail_step"].astype(np.int64),
        dt=float(rollout.get("dt", np.nan)),
        record_every=int(rollout.get("record_every", 1)),
        y=y.astype(np.float64),
        output_names=tuple(str(v) for v in arrays.get("output_names", [])),
        model=model,
    )


@dataclasses.dataclass(frozen=True)
class SpecRun:
    """What `run_spec` returns: `result` (a `RolloutResult`), `metrics` (`{name: (N,)}` as
    `flexarm rollout` writes them, units in `flexarm.cli.metrics.UNITS`), `summary` (one row
    per metric: n, mean, p5, p50, p95), `target (nx,)`, `x0 (N, nx)`, `sweep_values (N,)` or
    `None`, and `metadata` (the resolved spec, as in a results file)."""

    result: RolloutResult
    metrics: dict[str, np.ndarray]
    summary: list[dict[str, Any]]
    target: np.ndarray
    x0: np.ndarray
    sweep_values: np.ndarray | None
    metadata: dict[str, Any]

    def __repr__(self) -> str:
        ok = self.metrics.get("success")
        rate = f", success {np.mean(ok):.1%}" if ok is not None and len(ok) else ""
        return f"SpecRun({self.result.n_rollouts} rollouts{rate})\n{self.result!r}"

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Writes the results file `flexarm rollout` would (`.npz`, without the Parquet
        table)."""
        from ._io import save_npz

        res = self.result
        extra: dict[str, np.ndarray] = {"x0": self.x0, "target": self.target}
        if self.sweep_values is not None:
            extra["sweep_values"] = self.sweep_values
        extra.update({f"metric_{k}": v for k, v in self.metrics.items()})
        return save_npz(
            path,
            self.metadata,
            t=res.t,
            x=res.x,
            u=res.u,
            x_final=res.x_final,
            status=res.status.astype("U16"),
            fail_step=res.fail_step,
            y=res.y,
            output_names=np.array(res.output_names, dtype="U32"),
            **extra,
        )


def run_spec(
    path: str | os.PathLike[str], *, threads: int | None = None, progress: bool = False
) -> SpecRun:
    """Runs a TOML run specification (the format of `flexarm rollout`, schema in
    `flexarm.cli.spec`) from Python: validates it (a `SpecError` naming the key), runs the
    whole batch in one call and computes the metrics as the command line does. `progress`:
    a tqdm bar on stderr."""
    from .cli import metrics as mx
    from .cli.rollout import output_of, recorded_outputs
    from .cli.spec import load as load_spec
    from .rollout import rollout

    r = load_spec(path)
    callback = None
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=r.n, unit="rollout", desc="rollouts")

        def callback(done: int, total: int) -> None:
            bar.n = done
            bar.refresh()

    try:
        res = rollout(
            r.models_for(0, r.n),
            r.controller,
            r.x0,
            threads=threads,
            progress=callback,
            outputs=recorded_outputs(r),
            **r.rollout_kwargs,
        )
    finally:
        if bar is not None:
            bar.close()
    arrays = {"output_names": np.array(res.output_names), "y": res.y}
    metrics = mx.compute(
        res.t,
        res.x,
        res.u,
        res.status,
        r.target,
        nq=r.model.nq,
        n_joints=r.model.n_joints,
        options=r.spec["metrics"],
        tip=output_of(arrays, "tip_position"),
        energy=output_of(arrays, "energy") if r.passive else None,
        deflection=mx.final_tip_deflection(
            r.model.native if r.models is None else [m.native for m in r.models], res.x[:, -1]
        ),
    )
    metadata = dict(r.metadata)
    metadata["spec_path"] = str(path)
    metadata["command"] = "flexarm.run_spec"
    return SpecRun(
        result=res,
        metrics=metrics,
        summary=mx.summarize(metrics),
        target=r.target,
        x0=r.x0,
        sweep_values=r.sweep_values,
        metadata=metadata,
    )


__all__ = ["ResultsFileError", "RolloutResult", "SpecRun", "load", "read_results", "run_spec"]
