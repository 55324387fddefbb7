"""LQR weights in specs: an indefinite `Q` or a non-positive-definite `R` is refused by the
spec layer with the key (`controller.lqr.Q`, `controller.Q` for the swing-up's catch), before
any Riccati solve, with the rule `fa.lqr` applies (`flexarm.linear.check_weights`)."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import SMALL, run_cli

import flexarm as fa
from flexarm.cli import spec as sp

# diag(1, -1, 1, 1): eigenvalue -1, so x^T Q x < 0 along theta2 and the "cost" has no minimum.
INDEFINITE_Q = "lqr = { Q = [1.0, -1.0, 1.0, 1.0], R = [1.0] }"
GOOD = "lqr = { Q = [1.0, 1.0, 1.0, 1.0], R = [1.0] }"

SWING_UP = """
[model]
preset = "acrobot.seed"

[controller]
kind = "swing_up"
Q = [[1.0, 2.0, 0.0, 0.0], [2.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]

[reference]
state = "upright"

[simulation]
dt = 0.002
steps = 10

[initial]
kind = "uniform"
center = "upright"
half_width = [0.05, 0.05, 0.05, 0.05]
n = 2
seed = 0
"""


def load(text: str) -> sp.Resolved:
    return sp.resolve(sp.validate(sp.tomllib.loads(text)))


def test_indefinite_q_is_refused_on_the_command_line_with_file_and_key(tmp_path):
    assert GOOD in SMALL
    (tmp_path / "bad.toml").write_text(SMALL.replace(GOOD, INDEFINITE_Q))
    proc = run_cli("rollout", "bad.toml", cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr == (
        "flexarm: error: bad.toml: key 'controller.lqr.Q': expected a symmetric positive "
        "semidefinite matrix, got smallest eigenvalue -1\n"
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml"]


@pytest.mark.parametrize(
    "weights, key, fragment",
    [
        ("Q = [[1, 0.5, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]], R = [1.0]",
         "controller.lqr.Q", "expected a symmetric matrix"),
        ("Q = [1.0, 1.0, 1.0, 1.0], R = [0.0]", "controller.lqr.R",
         "expected a symmetric positive definite matrix, got smallest eigenvalue 0"),
        ("Q = [1.0, 1.0, 1.0, 1.0], R = [-2.0]", "controller.lqr.R",
         "got smallest eigenvalue -2"),
    ],
)  # fmt: skip
def test_bad_weights_are_refused_by_the_spec_layer(weights, key, fragment):
    with pytest.raises(sp.SpecError) as info:
        load(SMALL.replace(GOOD, f"lqr = {{ {weights} }}"))
    assert info.value.key == key
    assert fragment in str(info.value)


def test_swing_up_catch_q_is_checked_with_its_key():
    # [[1, 2], [2, 1]] has eigenvalues 3 and -1.
    with pytest.raises(sp.SpecError) as info:
        load(SWING_UP)
    assert info.value.key == "controller.Q"
    assert "smallest eigenvalue -1" in str(info.value)


def test_the_spec_rule_is_the_one_fa_lqr_applies():
    # The same weights are refused by the library (the spec layer only adds the key), and
    # semidefinite Q (a zero weight) stays accepted by both.
    acro = fa.Acrobot.seed()
    with pytest.raises(ValueError, match="Q is invalid: expected a symmetric positive semi"):
        fa.lqr(acro, acro.upright(), np.diag([1.0, -1.0, 1.0, 1.0]), np.eye(1))
    semi = load(SMALL.replace(GOOD, "lqr = { Q = [1.0, 0.0, 1.0, 1.0], R = [1.0] }"))
    k = fa.lqr(acro, acro.upright(), np.diag([1.0, 0.0, 1.0, 1.0]), np.eye(1))
    np.testing.assert_allclose(semi.metadata["controller"]["K"], k, rtol=1e-12)
