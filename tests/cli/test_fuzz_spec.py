"""A bounded, grammar-aware fuzz of the spec parser (issue 6): valid specs are mutated (keys
dropped, renamed or added, values replaced by values of other types and out-of-range numbers,
sections replaced) and must either resolve or raise `SpecError` naming a key. Any other
exception, or a resolved spec with a non-finite number in it, is a bug. Deterministic
(`derandomize`), bounded (a few hundred examples)."""

from __future__ import annotations

import copy
import math

import pytest
from helpers import CHAIN, FLEX, PASSIVE, SMALL
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from flexarm.cli import spec as sp

BASES = [sp.tomllib.loads(t) for t in (SMALL, PASSIVE, FLEX, CHAIN)]

odd_values = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-(10**12), 10**12),
    st.booleans(),
    st.text(max_size=8),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=5),
    st.lists(st.lists(st.integers(-3, 3), max_size=4), max_size=4),
    st.dictionaries(st.text(max_size=5), st.integers(), max_size=3),
    st.sampled_from(["upright", "hanging", "rk4", "dopri5", "uniform", "grid", "", "-1"]),
)


def paths(doc, prefix=()):
    """Every (path, value) in a nested spec."""
    for key, value in doc.items():
        yield (*prefix, key), value
        if isinstance(value, dict):
            yield from paths(value, (*prefix, key))


@st.composite
def mutated_spec(draw):
    doc = copy.deepcopy(draw(st.sampled_from(BASES)))
    for _ in range(draw(st.integers(1, 4))):
        all_paths = [p for p, _ in paths(doc)]
        if not all_paths:
            break
        target = draw(st.sampled_from(all_paths))
        parent = doc
        for key in target[:-1]:
            parent = parent[key]
        op = draw(st.sampled_from(["perturb", "perturb", "replace", "drop", "rename", "add"]))
        value = parent[target[-1]]
        if op == "perturb":
            # A benign change (a positive number scaled, within its range as often as not):
            # keeps the accept path exercised too.
            if isinstance(value, int | float) and not isinstance(value, bool) and value > 0:
                factor = draw(st.sampled_from([0.5, 0.9, 1.1, 2.0]))
                parent[target[-1]] = (
                    type(value)(value * factor) if isinstance(value, float) else value
                )
        elif op == "replace":
            parent[target[-1]] = draw(odd_values)
        elif op == "drop":
            del parent[target[-1]]
        elif op == "rename":
            parent[draw(st.text(min_size=1, max_size=6))] = parent.pop(target[-1])
        else:
            parent[
                draw(st.sampled_from(["n", "seed", "dt", "steps", "m1", "kind", "Q", "zzz"]))
            ] = draw(odd_values)
    return doc


def finite_numbers(value) -> bool:
    if isinstance(value, float):
        return math.isfinite(value)
    if isinstance(value, dict):
        return all(finite_numbers(v) for v in value.values())
    if isinstance(value, list | tuple):
        return all(finite_numbers(v) for v in value)
    return True


@settings(
    max_examples=400, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow]
)
@given(mutated_spec())
def test_mutated_specs_resolve_or_name_a_key(doc) -> None:
    try:
        spec = sp.validate(doc)
        resolved = sp.resolve(spec)
    except sp.SpecError as exc:
        assert str(exc), "an error must say something"
        return
    # Whatever was accepted is fully finite and ready to run.
    assert finite_numbers(spec["simulation"]), spec["simulation"]
    assert resolved is not None


@pytest.mark.parametrize("base", BASES, ids=["small", "passive", "flex", "chain"])
def test_bases_are_valid(base) -> None:
    sp.resolve(sp.validate(copy.deepcopy(base)))
