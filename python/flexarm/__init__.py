"""flexarm: simulation, analysis and control of flexible-link and underactuated manipulators.

```python
import flexarm as fa
acro = fa.Acrobot.seed()
K = fa.lqr(acro, acro.upright())
res = fa.rollout(acro, fa.controllers.StateFeedback(K, x_ref=acro.upright()), x0,
                 dt=0.002, steps=2500)
res.save("run.npz"); res = fa.load("run.npz")     # results files (flexarm.results)
run = fa.run_spec("examples/acrobot_balance.toml")  # a TOML spec: run.result, run.metrics
```

`dir(flexarm)` lists the public API (`__all__`). `flexarm.rollout` is the module (so
`import flexarm.rollout` gives it, and `from flexarm.rollout import STATUS_NAMES, INTEGRATORS`
works), and it is callable: `fa.rollout(...)` calls the function `flexarm.rollout.rollout`,
with its signature and docstring (`help(fa.rollout)`). Type checkers see the function.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from . import controllers, references
from ._environment import warn_about_environment as _warn_about_environment
from ._flexpy import __version__ as __version__
from ._flexpy import build_info, record_cache_bytes, release_record_memory
from .errors import (
    DegenerateSystemError,
    FlexarmError,
    InternalError,
    NumericalError,
    ParameterError,
    ParameterTypeError,
    SpecError,
)
from .linear import lqr
from .models import (
    Acrobot,
    ElasticJoint,
    FlexibleJointArm,
    FlexibleLink,
    FlexibleLinkParams,
    Link,
    Model,
    Pendubot,
    PlanarChain,
    TwoLinkArm,
    TwoLinkParams,
    modal_parts,
)
from .results import ResultsFileError, SpecRun, load, run_spec
from .rollout import STATUS_NAMES, RolloutResult
from .simulator import Simulator

if TYPE_CHECKING:
    from .rollout import rollout
else:
    # The callable module itself (see the module docstring): `import flexarm.rollout` gives it.
    from . import rollout

__all__ = [
    "STATUS_NAMES",
    "Acrobot",
    "DegenerateSystemError",
    "ElasticJoint",
    "FlexarmError",
    "FlexibleJointArm",
    "FlexibleLink",
    "FlexibleLinkParams",
    "InternalError",
    "Link",
    "Model",
    "NumericalError",
    "Pendubot",
    "ParameterError",
    "ParameterTypeError",
    "PlanarChain",
    "ResultsFileError",
    "RolloutResult",
    "Simulator",
    "SpecError",
    "SpecRun",
    "TwoLinkArm",
    "TwoLinkParams",
    "analysis",
    "build_info",
    "controllers",
    "design",
    "distributed",
    "inversion",
    "linearize",
    "load",
    "lqr",
    "modal_parts",
    "record_cache_bytes",
    "references",
    "release_record_memory",
    "rollout",
    "run_spec",
]

# A FLEXARM_* variable the engine cannot read falls back to its default silently in Rust.
_warn_about_environment()

# `analysis` and `design` pull in python-control and scipy (about 1.5 s of imports): they load
# on first use (PEP 562), so `import flexarm` and the command line start quickly. `distributed`
# (batches on a Dask cluster) imports Dask, an optional dependency, only when it is used.
_LAZY_MODULES = {"analysis", "design", "distributed", "inversion"}


def __dir__() -> list[str]:
    """The public API only (`__all__` and `__version__`)."""
    return sorted([*__all__, "__version__"])


def __getattr__(name: str) -> Any:
    if name in _LAZY_MODULES:
        return importlib.import_module(f".{name}", __name__)
    if name == "linearize":
        return importlib.import_module(".analysis", __name__).linearize
    raise AttributeError(f"module 'flexarm' has no attribute {name!r}")
