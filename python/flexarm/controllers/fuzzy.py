"""Fuzzy-logic control (`flexcore::control::fuzzy`, kind `fuzzy`): Takagi-Sugeno and
Mamdani rule bases given as arrays, evaluated natively (allocation-free) at batch speed.

Inputs `z = C (x - x_ref)` (`C (n_in, nx)`; angle errors wrapped where `wrap` says): errors,
rates, a tip deflection. Fuzzy sets are rows `(input, shape, points)`, declared and checked
once in Rust (`sets[0].shape = 'bell' is invalid: expected 'triangular' or ...`): `shape` is
`"triangular"` `(a, b, c)`, `"trapezoidal"` `(a, b, c, d)` (`a = b = -inf` or `c = d = inf`
for a shoulder) or `"gaussian"` `(mean, sigma)` (scikit-fuzzy's `trimf`, `trapmf`,
`gaussmf`). `rules (n_rules, n_in)`: per rule and input the index of a set of that input,
`-1` for "not used". Firing strengths: product or minimum (`inference`).

* Takagi-Sugeno: `consequents (n_rules, nu, n_in + 1)`: rule `r` proposes
  `u_k = c[r, k, :n_in] . z + c[r, k, -1]` (N m); output = firing-weighted average.
* Mamdani: `out_sets` rows `(output, shape, points)` (N m), `rule_outputs (n_rules, nu)`
  (output-set indices, `-1` none); implication = the inference t-norm, aggregation = max;
  `defuzzification="centroid"` (exact centroid of the piecewise-linear aggregate sampled at
  `resolution` points of `universe` `(lo, hi)` N m, as scikit-fuzzy's `centroid`) or
  `"weighted_average"` (of the output sets' centres).

No firing rule gives `u = 0`; the output is clamped to `±u_max` (N m).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from .._validation import as_float_array
from ..models import Model
from ._base import NativeController


def triangular_partition(input_index: int, centres: Sequence[float]) -> list[tuple]:
    """Sets covering one input: triangles peaked at the sorted `centres`, each reaching 0 at
    its neighbours' peaks, the outer two as shoulders (trapezoids to `±inf`); memberships sum
    to 1 everywhere (a partition of unity)."""
    c = np.sort(np.asarray(centres, dtype=np.float64))
    if c.size < 2:
        raise ValueError(f"centres must have at least 2 values, got {c.size}")
    sets: list[tuple] = [(input_index, "trapezoidal", [-np.inf, -np.inf, c[0], c[1]])]
    for i in range(1, c.size - 1):
        sets.append((input_index, "triangular", [c[i - 1], c[i], c[i + 1]]))
    sets.append((input_index, "trapezoidal", [c[-2], c[-1], np.inf, np.inf]))
    return sets


class Fuzzy(NativeController):
    """A fuzzy controller (see the module docstring for the arrays and their units)."""

    kind = "fuzzy"

    def __init__(
        self,
        input_matrix: Any,
        sets: Sequence[Any],
        rules: Any,
        *,
        method: str = "sugeno",
        inference: str = "product",
        defuzzification: str = "weighted_average",
        consequents: Any = None,
        out_sets: Sequence[Any] | None = None,
        rule_outputs: Any = None,
        universe: Any = None,
        resolution: int = 201,
        nu: int = 1,
        x_ref: Any = None,
        wrap: Sequence[bool] | None = None,
        u_max: Any = None,
    ) -> None:
        self.input_matrix = np.atleast_2d(as_float_array(input_matrix, "input_matrix"))
        self.sets = _listed(sets)
        self.rules = _matrix(as_float_array(rules, "rules"), self.input_matrix.shape[0])
        self.method = method
        self.inference = inference
        self.defuzzification = defuzzification
        self.consequents = (
            None if consequents is None else as_float_array(consequents, "consequents")
        )
        self.out_sets = None if out_sets is None else _listed(out_sets)
        self.rule_outputs = (
            None
            if rule_outputs is None
            else _matrix(as_float_array(rule_outputs, "rule_outputs"), nu)
        )
        self.universe = None if universe is None else as_float_array(universe, "universe")
        self.resolution = resolution
        self.nu = nu
        self.x_ref = None if x_ref is None else as_float_array(x_ref, "x_ref")
        self.wrap = None if wrap is None else [bool(w) for w in wrap]
        self.u_max = u_max
        self._check(
            sets=self.sets,
            out_sets=self.out_sets,
            method=method,
            inference=inference,
            defuzzification=defuzzification,
            resolution=resolution,
            nu=nu,
        )

    def native_params(self, model: Model) -> dict[str, Any]:
        p: dict[str, Any] = {
            "nu": self.nu,
            "input_matrix": self.input_matrix,
            "x_ref": self.x_ref,
            "wrap": self.wrap,
            "sets": self.sets,
            "rules": self.rules,
            "method": self.method,
            "inference": self.inference,
            "defuzzification": self.defuzzification,
            "consequents": self.consequents,
            "resolution": self.resolution,
            "u_max": self.u_max,
        }
        if self.out_sets is not None:
            p["out_sets"] = self.out_sets
        if self.rule_outputs is not None:
            p["rule_outputs"] = self.rule_outputs
        if self.universe is not None:
            u = np.atleast_2d(self.universe)
            p["universe_min"], p["universe_max"] = u[:, 0].copy(), u[:, 1].copy()
        return p


def _listed(rows: Any) -> Any:
    """Rows as a list (read twice: checked when made, passed when built); anything else as
    given, for Rust to name (`sets must be a list of rows, got int`)."""
    return list(rows) if isinstance(rows, Iterable) and not isinstance(rows, str) else rows


def _matrix(a: np.ndarray, cols: int) -> np.ndarray:
    """A flat table as rows of `cols` (shape normalisation only: Rust checks the shape)."""
    if a.ndim == 1 and cols > 0 and a.size % cols == 0:
        return a.reshape(-1, cols)
    return a


__all__ = ["Fuzzy", "triangular_partition"]
