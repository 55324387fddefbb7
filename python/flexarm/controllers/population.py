"""A population of controllers in one batch (`flexcore::control::population`, kind
`population`): rollout `i` is driven by `members[i // rollouts_per_member]`. A tuner builds
one member per candidate and evaluates a whole generation, each candidate on the same set of
plants, in one `flexarm.rollout` call."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from ..models import Model
from ._base import Controller, NativeController, native_inner


class Population(NativeController):
    """`members`: native controllers of equal sizes; `rollouts_per_member`: consecutive
    rollouts each (the batch must have `len(members) * rollouts_per_member` rollouts).
    `design_model`: the model the members are built for (their nominal model; default the
    model `flexarm.rollout` passes, its first plant)."""

    kind = "population"

    def __init__(
        self,
        members: Sequence[Controller],
        rollouts_per_member: int,
        design_model: Model | None = None,
    ) -> None:
        self.members = list(members)
        self.rollouts_per_member = rollouts_per_member
        self.design_model = design_model
        self._check(rollouts_per_member=rollouts_per_member)

    def native_params(self, model: Model) -> dict[str, Any]:
        design = self.design_model if self.design_model is not None else model
        built = [
            native_inner(m, design, "population members must be native controllers")
            for m in self.members
        ]
        return {"members": built, "rollouts_per_member": self.rollouts_per_member}


__all__ = ["Population"]
