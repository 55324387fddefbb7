"""Runs attack cases in child processes: each case is a snippet of Python executed in a fresh
namespace inside one child (many cases per child keep the suite fast; a case cannot affect
another, since each gets its own namespace and objects). The child reports, per case, the
exception class and message, or the value of `result`; the parent asserts the outcome. A child
that dies from a signal, exceeds its timeout or prints a traceback fails the test."""

from __future__ import annotations

import contextlib
import json
import os
import resource
import signal
import subprocess
import sys
import tempfile
import textwrap
from collections.abc import Iterable, Iterator
from dataclasses import dataclass

CHILD = r"""
import json, sys, traceback
import numpy as np
import flexarm as fa
C = fa.controllers
cases = json.loads(sys.stdin.read())
for name, code in cases:
    ns = {"np": np, "fa": fa, "C": C}
    try:
        exec(code, ns)
        out = {"name": name, "exc": None, "result": repr(ns.get("result"))}
    except BaseException as exc:  # noqa: BLE001 (the outcome is what is reported)
        out = {"name": name, "exc": type(exc).__name__,
               "mro": [k.__name__ for k in type(exc).__mro__], "message": str(exc),
               "lines": len(str(exc).splitlines())}
    print(json.dumps(out), flush=True)
"""


@dataclass(frozen=True)
class Case:
    """`code` must raise `exc` (a class name anywhere in its MRO) with a message matching
    `names` (each a substring the message must contain: the argument, file or key), or, with
    `exc=None`, run and leave `result` truthy."""

    name: str
    code: str
    exc: str | None
    names: tuple[str, ...] = ()


def _limit_memory(max_bytes: int | None, cgroup: str | None = None):
    def apply() -> None:
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        if max_bytes is not None:
            resource.setrlimit(resource.RLIMIT_AS, (max_bytes, max_bytes))
        if cgroup is not None:
            with open(os.path.join(cgroup, "cgroup.procs"), "w") as procs:
                procs.write(str(os.getpid()))

    return apply


@contextlib.contextmanager
def memory_cgroup(limit: int) -> Iterator[str | None]:
    """A new memory cgroup below this process's own, limited to `limit` bytes (cgroup v1's
    memory controller or v2), removed afterwards; `None` where the machine does not let this
    process create one (no cgroup file system, not writable, v2 without the memory
    controller delegated)."""
    path = None
    try:
        with open("/proc/self/cgroup") as own_cgroups:
            lines = own_cgroups.read().splitlines()
        for line in lines:
            _, controllers, own = line.split(":", 2)
            if "memory" in controllers.split(","):
                root, limit_file = "/sys/fs/cgroup/memory", "memory.limit_in_bytes"
            elif controllers == "" and os.path.exists("/sys/fs/cgroup/cgroup.controllers"):
                root, limit_file = "/sys/fs/cgroup", "memory.max"
            else:
                continue
            candidate = f"{root}{own.rstrip('/')}/flexarm-test-{os.getpid()}"
            os.mkdir(candidate)
            path = candidate
            with open(os.path.join(path, limit_file), "w") as f:
                f.write(str(limit))
            break
    except OSError:
        path = _remove_cgroup(path)
    try:
        yield path
    finally:
        _remove_cgroup(path)


def _remove_cgroup(path: str | None) -> None:
    if path is not None:
        with contextlib.suppress(OSError):
            os.rmdir(path)


def run_cases(
    cases: Iterable[Case],
    *,
    timeout: float = 120,
    max_bytes: int | None = None,
    cgroup: str | None = None,
) -> dict[str, dict]:
    """Runs `cases` in one child (address space limited to `max_bytes`, placed in the
    `cgroup` folder if given); returns the outcomes by name. Fails (AssertionError) on a
    signal, a non-zero exit or a timeout."""
    cases = list(cases)
    payload = json.dumps([(c.name, textwrap.dedent(c.code)) for c in cases])
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", PYTHONWARNINGS="ignore")
    with tempfile.TemporaryDirectory() as cwd:  # whatever a case writes by default
        proc = subprocess.run(
            [sys.executable, "-c", CHILD], input=payload, capture_output=True, text=True,
            timeout=timeout, preexec_fn=_limit_memory(max_bytes, cgroup), env=env, cwd=cwd,
        )  # fmt: skip
    assert proc.returncode == 0, f"child ended with {proc.returncode}: {proc.stderr[-2000:]}"
    outcomes = {o["name"]: o for o in map(json.loads, proc.stdout.splitlines())}
    assert len(outcomes) == len(cases), proc.stderr[-2000:]
    return outcomes


def check(case: Case, outcome: dict) -> str | None:
    """`None` if the case survived (the expected outcome), else what went wrong."""
    if case.exc is None:
        if outcome["exc"] is not None:
            return f"raised {outcome['exc']}: {outcome['message']}"
        if outcome["result"] in ("None", "False"):
            return f"result = {outcome['result']}"
        return None
    if outcome["exc"] is None:
        return f"no error (silent result {outcome['result']})"
    if case.exc not in outcome["mro"]:
        return f"raised {outcome['exc']} instead of {case.exc}: {outcome['message']}"
    if outcome["lines"] != 1:
        return f"a message of {outcome['lines']} lines: {outcome['message']!r}"
    missing = [n for n in case.names if n not in outcome["message"]]
    if missing:
        return f"message does not name {missing}: {outcome['message']}"
    return None


def assert_all_survive(cases: list[Case], outcomes: dict[str, dict]) -> None:
    failures = {c.name: why for c in cases if (why := check(c, outcomes[c.name]))}
    assert not failures, json.dumps(failures, indent=1)
