"""The engine's environment variables, checked once at import.

The native engine reads `FLEXARM_SIMD`, `FLEXARM_RECORD_CACHE_MB`, `FLEXARM_HUGEPAGES` and
`FLEXARM_LANES` itself (docs/performance.md) and falls back to its default on a value it does
not understand. That fallback is silent in Rust, so a typo (`FLEXARM_RECORD_CACHE_MB=1G`,
`FLEXARM_LANES=OFF`) would go unnoticed: here each variable is parsed by the engine's own
rule and a value the engine will ignore gives a `RuntimeWarning` naming the variable, the
value, what is accepted and what is used instead.
"""

from __future__ import annotations

import os
import re
import warnings
from collections.abc import Mapping

# `simd::Level::parse`: trimmed, case-insensitive.
_SIMD_LEVELS = ("baseline", "sse2", "portable", "avx2", "avx512", "avx-512")
# Rust's `usize::from_str` after `trim()`: an optional `+`, then ASCII digits, below 2^64.
_WHOLE_NUMBER = re.compile(r"\+?[0-9]+")
_USIZE_LIMIT = 2**64


def environment_problems(environ: Mapping[str, str]) -> list[str]:
    """What the engine will ignore in `environ`: one message per variable it cannot read."""
    problems = []
    simd = environ.get("FLEXARM_SIMD")
    if simd is not None and simd.strip().lower() not in _SIMD_LEVELS:
        problems.append(
            f"FLEXARM_SIMD={simd!r} is not one of baseline, avx2, avx512: ignored, the "
            "lane kernels run at the CPU's best level"
        )
    cache = environ.get("FLEXARM_RECORD_CACHE_MB")
    if cache is not None:
        text = cache.strip()
        if not _WHOLE_NUMBER.fullmatch(text) or int(text) >= _USIZE_LIMIT:
            problems.append(
                f"FLEXARM_RECORD_CACHE_MB={cache!r} is not a whole number of MiB (0 turns the "
                "record cache off): ignored, the default budget (the smaller of 1 GiB and an "
                "eighth of the machine's memory) is used"
            )
    hugepages = environ.get("FLEXARM_HUGEPAGES")
    if hugepages is not None and hugepages.strip() not in ("0", "1", ""):
        problems.append(
            f"FLEXARM_HUGEPAGES={hugepages!r} is not 1 (on) or 0 (off): huge pages stay off"
        )
    lanes = environ.get("FLEXARM_LANES")
    if lanes is not None and lanes not in ("off", "on", ""):
        problems.append(
            f"FLEXARM_LANES={lanes!r} is not 'off' (the scalar engine) or 'on': the SIMD lanes "
            "stay on"
        )
    return problems


def warn_about_environment(environ: Mapping[str, str] | None = None) -> None:
    """A `RuntimeWarning` for each variable of [`environment_problems`]."""
    for problem in environment_problems(os.environ if environ is None else environ):
        warnings.warn(problem, RuntimeWarning, stacklevel=2)
