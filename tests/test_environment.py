"""The FLEXARM_* environment variables: a value the engine would ignore warns at import,
naming the variable and the value; the values the engine reads pass silently."""

import os
import subprocess
import sys

import pytest

from flexarm._environment import environment_problems

GOOD = [
    {},
    {"FLEXARM_SIMD": "avx2"},
    {"FLEXARM_SIMD": " AVX512 "},
    {"FLEXARM_SIMD": "baseline"},
    {"FLEXARM_RECORD_CACHE_MB": "0"},
    {"FLEXARM_RECORD_CACHE_MB": " 512 "},
    {"FLEXARM_HUGEPAGES": "1"},
    {"FLEXARM_HUGEPAGES": "0"},
    {"FLEXARM_LANES": "off"},
    {"FLEXARM_LANES": "on"},
]

BAD = [
    ({"FLEXARM_SIMD": "avx"}, "FLEXARM_SIMD='avx'"),
    ({"FLEXARM_SIMD": "neon"}, "FLEXARM_SIMD='neon'"),
    ({"FLEXARM_RECORD_CACHE_MB": "1G"}, "FLEXARM_RECORD_CACHE_MB='1G'"),
    ({"FLEXARM_RECORD_CACHE_MB": "-5"}, "FLEXARM_RECORD_CACHE_MB='-5'"),
    ({"FLEXARM_RECORD_CACHE_MB": "1.5"}, "FLEXARM_RECORD_CACHE_MB='1.5'"),
    ({"FLEXARM_RECORD_CACHE_MB": str(2**64)}, "FLEXARM_RECORD_CACHE_MB"),
    ({"FLEXARM_HUGEPAGES": "yes"}, "FLEXARM_HUGEPAGES='yes'"),
    ({"FLEXARM_LANES": "OFF"}, "FLEXARM_LANES='OFF'"),
    ({"FLEXARM_LANES": "0"}, "FLEXARM_LANES='0'"),
]


@pytest.mark.parametrize("environ", GOOD)
def test_values_the_engine_reads_pass(environ):
    assert environment_problems(environ) == []


@pytest.mark.parametrize(("environ", "named"), BAD)
def test_values_the_engine_ignores_are_named(environ, named):
    problems = environment_problems(environ)
    assert len(problems) == 1
    assert named in problems[0]


def test_every_problem_is_reported_at_once():
    environ = {"FLEXARM_SIMD": "x", "FLEXARM_RECORD_CACHE_MB": "y", "FLEXARM_LANES": "z"}
    problems = environment_problems(environ)
    assert [p.split("=")[0] for p in problems] == [
        "FLEXARM_SIMD",
        "FLEXARM_RECORD_CACHE_MB",
        "FLEXARM_LANES",
    ]


def test_import_warns_about_a_malformed_variable():
    env = {**os.environ, "FLEXARM_RECORD_CACHE_MB": "1G"}
    code = "import warnings; warnings.simplefilter('always'); import flexarm"
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    )
    assert "RuntimeWarning" in out.stderr
    assert "FLEXARM_RECORD_CACHE_MB='1G' is not a whole number" in out.stderr


def test_import_is_silent_with_good_values():
    env = {**os.environ, "FLEXARM_RECORD_CACHE_MB": "64", "FLEXARM_SIMD": "avx2"}
    code = "import warnings; warnings.simplefilter('error'); import flexarm"
    subprocess.run([sys.executable, "-c", code], env=env, check=True)
