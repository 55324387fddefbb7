"""A multilayer-perceptron state-feedback policy (`flexcore::control::mlp`, kind `mlp`).

`MLP(weights, biases)` takes numpy arrays: `weights[l]` of shape `(n_{l+1}, n_l)` and
`biases[l]` of shape `(n_{l+1},)`, with `n_0 = nx` (the state) and the last size `nu`. The
policy is

    z = (x - input_mean) / input_scale      (angle components of x - input_mean wrapped
                                             into [-pi, pi) where `wrap` says so)
    h_{l+1} = act(W_l h_l + b_l)            (hidden layers, act = tanh or relu)
    u = clamp(output_scale * f(W_L h_L + b_L), -u_max, u_max)   (f = tanh or linear)

so with `output="tanh"` and `output_scale = u_max` the output spans the torque limit. The
forward pass runs natively, allocation-free, at batch speed. `save(path)` / `MLP.load(path)`
store the weights and options as a `.npz` file.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .._validation import as_float_array
from ..angles import wrap_angle
from ..models import Model
from ._base import NativeController


class MLP(NativeController):
    """Neural-network policy `u = pi(x)` with weights from numpy.

    `weights`: list of `(n_{l+1}, n_l)` arrays; `biases`: list of `(n_{l+1},)` arrays (default
    zeros). `activation`: `"tanh"` or `"relu"` (hidden layers). `output`: `"tanh"` or
    `"linear"`. `input_mean`, `input_scale` `(nx,)` (state units; defaults 0 and 1), `wrap`
    `(nx,)` bools, `output_scale` and `u_max` scalars or `(nu,)` (N m; defaults 1 and no
    limit). Layer shapes are checked when the object is made, the sizes against the model when
    built (a `ValueError` naming the entry, e.g. `mlp.weights[1] = shape (1, 3) is invalid`)."""

    kind = "mlp"

    def __init__(
        self,
        weights: Sequence[Any],
        biases: Sequence[Any] | None = None,
        *,
        activation: str = "tanh",
        output: str = "tanh",
        input_mean: Any = None,
        input_scale: Any = None,
        wrap: Sequence[bool] | None = None,
        output_scale: Any = None,
        u_max: Any = None,
    ) -> None:
        # Shapes are normalised here (a row vector is a 1-row matrix) and checked by Rust,
        # where the registry declares the layers' chained shapes once.
        self.weights = [
            np.atleast_2d(as_float_array(w, f"weights[{i}]")) for i, w in enumerate(weights)
        ]
        given_biases = (
            None
            if biases is None
            else [as_float_array(b, f"biases[{i}]").reshape(-1) for i, b in enumerate(biases)]
        )
        self.activation = activation
        self.output = output
        self.input_mean = None if input_mean is None else as_float_array(input_mean, "input_mean")
        self.input_scale = (
            None if input_scale is None else as_float_array(input_scale, "input_scale")
        )
        self.wrap = None if wrap is None else [bool(w) for w in wrap]
        self.output_scale = output_scale
        self.u_max = u_max
        self._check(weights=self.weights, biases=given_biases, activation=activation, output=output)
        self.biases = (
            [np.zeros(w.shape[0]) for w in self.weights] if given_biases is None else given_biases
        )

    @property
    def sizes(self) -> list[int]:
        """Layer sizes `[nx, n_1, ..., nu]`."""
        return [self.weights[0].shape[1]] + [w.shape[0] for w in self.weights]

    @staticmethod
    def flat_size(sizes: Sequence[int]) -> int:
        """Number of parameters (weights and biases) of a network with these layer sizes."""
        return sum(b * a + b for a, b in zip(sizes[:-1], sizes[1:], strict=False))

    def flat(self) -> np.ndarray:
        """All weights as the native layout: per layer `W` row-major then `b`."""
        return np.concatenate(
            [np.r_[w.ravel(), b] for w, b in zip(self.weights, self.biases, strict=True)]
        )

    @classmethod
    def from_flat(cls, sizes: Sequence[int], flat: Any, **options: Any) -> MLP:
        """The network with layer `sizes` whose parameters are `flat` (`flat_size(sizes)`,
        the layout of `flat()`)."""
        flat = as_float_array(flat, "flat").reshape(-1)
        want = cls.flat_size(sizes)
        if flat.size != want:
            raise ValueError(f"flat has {flat.size} values; sizes {list(sizes)} need {want}")
        weights, biases, k = [], [], 0
        for a, b in zip(sizes[:-1], sizes[1:], strict=False):
            weights.append(flat[k : k + a * b].reshape(b, a))
            biases.append(flat[k + a * b : k + a * b + b])
            k += a * b + b
        return cls(weights, biases, **options)

    def forward(self, x: Any) -> np.ndarray:
        """The policy evaluated in numpy, `x (..., nx) -> u (..., nu)`: the reference for the
        native pass (tests), not used in rollouts."""
        x = np.asarray(x, dtype=np.float64)
        n = x.shape[-1]
        mean = np.zeros(n) if self.input_mean is None else self.input_mean
        scale = np.ones(n) if self.input_scale is None else self.input_scale
        e = x - mean
        if self.wrap is not None:
            w = np.asarray(self.wrap)
            e = np.where(w, wrap_angle(e), e)
        h = e / scale
        act = np.tanh if self.activation == "tanh" else (lambda v: np.maximum(v, 0.0))
        for i, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            h = h @ w.T + b
            if i + 1 < len(self.weights):
                h = act(h)
        y = np.tanh(h) if self.output == "tanh" else h
        y = (1.0 if self.output_scale is None else np.asarray(self.output_scale)) * y
        if self.u_max is not None:
            lim = np.asarray(self.u_max, dtype=np.float64)
            y = np.clip(y, -lim, lim)
        return y

    def native_params(self, model: Model) -> dict[str, Any]:
        return {
            "weights": self.weights,
            "biases": self.biases,
            "activation": self.activation,
            "output": self.output,
            "input_mean": self.input_mean,
            "input_scale": self.input_scale,
            "wrap": self.wrap,
            "output_scale": self.output_scale,
            "u_max": self.u_max,
        }

    def save(self, path: str | Path) -> None:
        """Writes the weights, biases and options to `path` (`.npz`, numpy's format)."""
        arrays: dict[str, Any] = {f"W{i}": w for i, w in enumerate(self.weights)}
        arrays.update({f"b{i}": b for i, b in enumerate(self.biases)})
        arrays["activation"] = np.array(self.activation)
        arrays["output"] = np.array(self.output)
        for name in ("input_mean", "input_scale", "wrap", "output_scale", "u_max"):
            value = getattr(self, name)
            if value is not None:
                arrays[name] = np.asarray(value)
        np.savez(path, **arrays)

    @classmethod
    def load(cls, path: str | Path) -> MLP:
        """The policy saved by `save` (`ValueError` if a layer is missing)."""
        with np.load(path, allow_pickle=False) as data:
            n = sum(1 for k in data.files if k.startswith("W"))
            if n == 0 or any(
                f"W{i}" not in data.files or f"b{i}" not in data.files for i in range(n)
            ):
                raise ValueError(f"{path}: expected arrays W0, b0, W1, b1, ... (got {data.files})")
            opts: dict[str, Any] = {
                name: data[name]
                for name in ("input_mean", "input_scale", "output_scale", "u_max")
                if name in data.files
            }
            if "wrap" in data.files:
                opts["wrap"] = [bool(v) for v in data["wrap"]]
            return cls(
                [data[f"W{i}"] for i in range(n)],
                [data[f"b{i}"] for i in range(n)],
                activation=str(data["activation"]),
                output=str(data["output"]),
                **opts,
            )


__all__ = ["MLP"]
