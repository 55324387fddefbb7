"""The harness itself can fail: each way a case may go wrong is reported."""

from __future__ import annotations

from reliability_harness import Case, check, run_cases


def test_check_reports_every_kind_of_failure() -> None:
    err = Case("e", "", "ValueError", ("steps",))
    ok = Case("o", "", None)
    value_error = {"exc": "ParameterError", "mro": ["ParameterError", "ValueError"],
                   "lines": 1, "message": "steps = 0 is invalid"}  # fmt: skip
    assert check(err, value_error) is None
    assert "no error" in check(err, {"exc": None, "result": "1"})
    assert "instead of ValueError" in check(err, {**value_error, "mro": ["TypeError"]})
    assert "does not name" in check(err, {**value_error, "message": "bad"})
    assert "lines" in check(err, {**value_error, "lines": 3})
    assert check(ok, {"exc": None, "result": "True"}) is None
    assert "result = False" in check(ok, {"exc": None, "result": "False"})
    assert "raised" in check(ok, value_error)


def test_children_report_outcomes_and_signals_fail() -> None:
    got = run_cases([Case("a", "result = 1 + 1", None), Case("b", "int('x')", "ValueError")])
    assert got["a"]["result"] == "2" and got["b"]["exc"] == "ValueError"
    try:
        run_cases([Case("abort", "import os; os.abort()", None)])
    except AssertionError as exc:
        assert "child ended with -6" in str(exc)
    else:
        raise AssertionError("a child killed by SIGABRT was not reported")
