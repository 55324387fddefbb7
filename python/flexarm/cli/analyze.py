"""`flexarm analyze SPEC.toml [--json]`: the linear structure of the spec's model at an
equilibrium: poles, modal frequencies, per output (and input) the transmission zeros, relative
degree and minimum-phase verdict, the zero dynamics, and the closed-loop poles `eig(A - B K)`
when the spec has a linear state-feedback controller (`state_feedback`, `joint_pd_strain`).

Only `[model]` is required; `[analysis] equilibrium` (default: the reference, else the upright)
and `[analysis] outputs` (default `["joint:0"]`; output names as in `flexarm.models`: `joint`,
`tip_position`, and for flexible links `tip_angle`, `reflected_tip`, `point:<alpha>`, each
optionally `:<index>`; a multi-component output gives one SISO channel per component).

Everything comes from `flexarm.analysis` on the exact linearization (`model.linearization`,
`model.output_jacobian`):
- `channels` (one per output component and input): transmission zeros by the Rosenbrock pencil
  (`analysis.transmission_zeros`), relative degree (`analysis.relative_degree`) and the
  verdict from the zeros (`flexarm.analysis.classify_zero_dynamics`: `minimum-phase`,
  `non-minimum-phase`, `marginal`, or `zero transfer function` for a degenerate channel);
- `outputs` (one per output name): for a square output (as many components as inputs) the
  MIMO zeros, vector relative degree and verdict, and for every output the zero dynamics
  (`analysis.zero_dynamics`, outputs linear in q with relative degree 2): the eigenvalues of
  their linearization and the local verdict `minimum-phase` / `marginal` /
  `non-minimum-phase` (`verdict: null` and a `reason` otherwise);
- `modal` (flexible models): the clamped frequencies of each link's assumed modes, the
  oscillatory frequencies of the linearization, and the undamped modal analysis
  `K phi = omega^2 M phi` at the equilibrium (rad/s).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

import flexarm as fa

from .errors import UsageError
from .spec import (
    CONTROLLERS,
    BuildContext,
    SpecError,
    build_model,
    read_spec,
    resolve_state,
    resolve_target,
    validate,
)

# Tolerances, relative to the scale of the matrices involved: a Markov parameter
# C A^(k-1) B below TOL * |C| |A|^(k-1) |B| counts as zero, and a zero with |Re| below
# TOL * max(1, |z|) lies on the imaginary axis.
TOL = 1e-9
AXIS_TOL = 1e-6


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "analyze",
        help="poles, zeros, relative degree at an equilibrium",
        description="Linear analysis of the spec's model at an equilibrium.",
    )
    p.add_argument("spec", metavar="SPEC.toml|RESULTS.npz",
                   help="spec with a [model] (and [analysis]), or a results file (analysed at "
                   "its target, with its controller's gain K if it has one)")  # fmt: skip
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.set_defaults(run=run)


def _complex_list(values: np.ndarray) -> list[list[float]]:
    return [[float(v.real), float(v.imag)] for v in values]


def _sort(values: np.ndarray) -> np.ndarray:
    values = np.asarray(values, dtype=complex)
    return values[np.lexsort((values.imag, values.real))]


def modes(poles: np.ndarray) -> list[dict[str, Any]]:
    """One row per real pole or complex pair: `omega_n = |p|` (rad/s), `f = omega_n / 2 pi`
    (Hz), damping ratio `zeta = -Re p / |p|` (NaN for p = 0)."""
    rows = []
    for p in _sort(poles):
        if p.imag < -TOL * max(1.0, abs(p)):
            continue  # the conjugate of a listed pair
        w = abs(p)
        rows.append({
            "pole": [float(p.real), float(p.imag)],
            "kind": "pair" if abs(p.imag) > TOL * max(1.0, w) else "real",
            "omega_n": float(w),
            "f_hz": float(w / (2 * math.pi)),
            "zeta": float(-p.real / w) if w > 0 else float("nan"),
        })  # fmt: skip
    return rows


def verdict(zeros: np.ndarray, scale: float = 1.0) -> str:
    """The library's one verdict (`flexarm.analysis.classify_zero_dynamics`) on the zeros:
    `minimum-phase`, `non-minimum-phase` or `marginal` (on the imaginary axis within
    `AXIS_TOL * max(1, scale, max |z|)`, `scale` the largest pole magnitude)."""
    from flexarm import analysis

    return analysis.classify_zero_dynamics(zeros, AXIS_TOL, scale=scale)


def _zeros(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray | None:
    """Transmission zeros by the Rosenbrock pencil (`flexarm.analysis`), `None` if the channel
    is degenerate (no transfer: `C = 0`, or `G(s) = 0`)."""
    from flexarm import analysis

    try:
        return _sort(analysis.transmission_zeros(a, b, c))
    except analysis.DegenerateSystemError:
        return None


def _zero_dynamics(model: fa.Model, x_eq: np.ndarray, name: str) -> dict[str, Any]:
    """The nonlinear zero dynamics of `y = C_q (q - q_eq)` (`flexarm.analysis.zero_dynamics`):
    the eigenvalues of their linearization and the local verdict; `verdict: None` with the
    reason when the output is not linear in q, not square, or of relative degree > 2."""
    from flexarm import analysis

    try:
        zd = analysis.zero_dynamics(model, x_eq, name)
        ev = zd.eigenvalues()
    except (ValueError, np.linalg.LinAlgError) as exc:
        return {"verdict": None, "reason": str(exc)}
    return {"verdict": analysis.classify_zero_dynamics(ev), "eigenvalues": _complex_list(ev),
            "n_eta": zd.n_eta}  # fmt: skip


def _clean(c: np.ndarray) -> np.ndarray:
    """Entries at rounding level (sin(pi) ~ 1e-16) are zero: the Jacobians are exact, and
    joint outputs set the scale 1."""
    return np.where(np.abs(c) < 1e-12 * max(1.0, np.abs(c).max()), 0.0, c)


def modal_report(model: fa.Model, x_eq: np.ndarray) -> dict[str, Any] | None:
    """For flexible models: per link the clamped frequencies of the assumed modes (rad/s), the
    oscillatory frequencies of the linearization at `x_eq` (`natural_frequencies`, damped),
    and the undamped modal analysis `K phi = omega^2 M phi` of the tangent pair (rad/s; 0 for
    rigid-body modes, NaN for divergent ones)."""
    if not hasattr(model, "modal_frequencies"):
        return None
    from flexarm import analysis

    modal = analysis.modal_analysis_at(model, x_eq)
    return {
        "clamped_frequencies": [np.asarray(f).tolist() for f in model.modal_frequencies()],
        "natural_frequencies": np.asarray(model.natural_frequencies(x_eq)).tolist(),
        "modal_analysis": [None if math.isnan(w) else float(w) for w in modal.omega],
    }


def linear_report(model: fa.Model, x_eq: np.ndarray, outputs: list[str]) -> dict[str, Any]:
    """Poles, modes, per-channel (SISO) and per-output (square MIMO) zeros, relative degrees
    and zero-dynamics verdicts of the linearization at `(x_eq, u = 0)`."""
    from flexarm import analysis

    a, b = model.linearization(x_eq)
    residual = float(np.abs(model.forward_dynamics(x_eq)).max())
    poles = np.linalg.eigvals(a)
    scale = max(1.0, float(np.abs(poles).max(initial=0.0)))
    channels = []
    per_output = []
    inputs = model.input_names()
    for name in outputs:
        c_all = _clean(model.output_jacobian(x_eq, name))
        labels = model.output_names(name)
        for k, label in enumerate(labels):
            c = c_all[k : k + 1]
            for j, input_name in enumerate(inputs):
                bj = b[:, j : j + 1]
                zeros = _zeros(a, bj, c) if c.any() else None
                r = analysis.relative_degree(a, bj, c).orders[0] if zeros is not None else None
                channels.append({
                    "output": name if len(labels) == 1 else f"{name}:{k}",
                    "label": label, "input": input_name,
                    "zeros": _complex_list(zeros if zeros is not None else np.array([])),
                    "relative_degree": r,
                    "verdict": "zero transfer function" if zeros is None
                    else verdict(zeros, scale),
                })  # fmt: skip
        square = len(labels) == b.shape[1]
        entry: dict[str, Any] = {"output": name, "rows": len(labels), "square": square}
        if square and c_all.any():
            zeros = _zeros(a, b, c_all)
            rd = analysis.relative_degree(a, b, c_all)
            entry.update(
                zeros=None if zeros is None else _complex_list(zeros),
                verdict="zero transfer function" if zeros is None else verdict(zeros, scale),
                relative_degree=list(rd.orders), vector_relative_degree=rd.well_defined,
            )  # fmt: skip
        entry["zero_dynamics"] = _zero_dynamics(model, x_eq, name)
        per_output.append(entry)
    report = {
        "equilibrium": x_eq.tolist(),
        "state_names": model.state_names(),
        "equilibrium_residual": residual,
        "poles": _complex_list(_sort(poles)),
        "modes": modes(poles),
        "channels": channels,
        "outputs": per_output,
    }
    modal = modal_report(model, x_eq)
    if modal is not None:
        report["modal"] = modal
    return report


def _fmt_c(z: list[float]) -> str:
    re, im = z
    if abs(im) <= TOL * max(1.0, abs(re)):
        return f"{re:+.4g}"
    return f"{re:+.4g}{im:+.4g}j"


def _fmt_pair(z: list[float]) -> str:
    return f"{z[0]:+.4g} +- {abs(z[1]):.4g}j"


def format_report(report: dict[str, Any], title: str) -> str:
    x = ", ".join(
        f"{n} = {v:.4g}" for n, v in zip(report["state_names"], report["equilibrium"], strict=True)
    )
    res = report["equilibrium_residual"]
    ok = "an equilibrium" if res < 1e-9 else "NOT an equilibrium"
    lines = [title, f"equilibrium: {x} ({ok}: max |xdot| = {res:.2g})", ""]
    # A pair is written `re +- im j` (the pole and its conjugate); the column fits the widest.
    poles = [_fmt_pair(m["pole"]) if m["kind"] == "pair" else _fmt_c(m["pole"])
             for m in report["modes"]]  # fmt: skip
    width = max([len("pole"), *map(len, poles)])
    lines.append(f"{'pole':>{width}} {'kind':>5} {'omega_n (rad/s)':>16} {'f (Hz)':>9} "
                 f"{'zeta':>8}")  # fmt: skip
    for pole, m in zip(poles, report["modes"], strict=True):
        lines.append(f"{pole:>{width}} {m['kind']:>5} {m['omega_n']:>16.4g} {m['f_hz']:>9.4g} "
                     f"{m['zeta']:>8.3g}")  # fmt: skip
    if "closed_loop_poles" in report:
        poles = ", ".join(_fmt_c(p) for p in report["closed_loop_poles"])
        lines.append(f"closed loop with the spec's linear feedback (u = -K dx): {poles}")
    modal = report.get("modal")
    if modal is not None:
        for i, f in enumerate(modal["clamped_frequencies"]):
            if f:
                text = ", ".join(f"{w:.4g}" for w in f)
                lines.append(f"link {i + 1}: clamped assumed-mode frequencies (rad/s): {text}")
        text = ", ".join(f"{w:.4g}" for w in modal["natural_frequencies"])
        lines.append(f"natural frequencies of the linearization (rad/s): {text}")
    lines.append("")
    lines.append(f"{'output':<16} {'input':<6} {'rel. deg.':>9}  {'verdict':<18} zeros")
    for ch in report["channels"]:
        zeros = ", ".join(_fmt_c(z) for z in ch["zeros"]) or "none"
        r = "-" if ch["relative_degree"] is None else str(ch["relative_degree"])
        lines.append(f"{ch['output']:<16} {ch['input']:<6} {r:>9}  {ch['verdict']:<18} {zeros}")
    lines.append("")
    lines.append(f"{'output':<16} zero dynamics")
    for out in report["outputs"]:
        zd = out["zero_dynamics"]
        if zd["verdict"] is None:
            text = f"not computed: {zd['reason']}"
        else:
            ev = ", ".join(_fmt_c(z) for z in zd["eigenvalues"]) or "none"
            text = f"{zd['verdict']} (eigenvalues {ev})"
        if out["square"] and out["rows"] > 1 and "verdict" in out:
            text += f"; square MIMO zeros: {out['verdict']}"
        lines.append(f"{out['output']:<16} {text}")
    return "\n".join(lines)


def _linear_gain(spec: dict[str, Any], model: fa.Model, path: Path) -> np.ndarray | None:
    """The spec's state-feedback gain `K` (computed as `flexarm rollout` would), if any."""
    ctrl = spec.get("controller")
    if not ctrl or ctrl["kind"] not in ("state_feedback", "joint_pd_strain"):
        return None
    try:
        ctx = BuildContext(
            model=model,
            target=resolve_target(spec, model),
            key="controller",
            reference=spec["reference"],
        )
        _, resolved = CONTROLLERS[ctrl["kind"]].build(ctx, dict(ctrl))
    except SpecError as exc:
        raise UsageError(f"{path}: {exc}") from exc
    return np.asarray(resolved["K"], dtype=np.float64)


def _results_input(path: Path) -> tuple[fa.Model, np.ndarray, list[str], Any, dict]:
    """Model, equilibrium (the file's target), outputs, gain and model entry of a results
    file."""
    from ..results import python_model
    from .plot import read_results

    arrays, meta = read_results(path)
    model = python_model(meta)
    x_eq = np.asarray(arrays["target"] if "target" in arrays else arrays["x_final"][0])
    analysis_spec = (meta.get("spec") or {}).get("analysis") or {}
    outputs = list(analysis_spec.get("outputs") or ["joint:0"])
    gain = (meta.get("controller") or {}).get("K")
    k = None if gain is None else np.atleast_2d(np.asarray(gain, dtype=np.float64))
    if k is not None and k.shape != (model.nu, model.nx):
        k = None
    entry = {"kind": meta["model"]["kind"], "preset": meta["model"].get("preset")}
    return model, x_eq, outputs, k, entry


def run(args: argparse.Namespace) -> int:

    path = Path(args.spec)
    if path.suffix == ".npz":
        model, x_eq, outputs, gain, entry = _results_input(path)
        return _report(args, path, model, x_eq, outputs, gain, entry)
    try:
        spec = validate(read_spec(path), required=("model",))
        m = spec["model"]
        model = build_model(m["kind"], m["preset"], m["params"], "model")
        eq = spec["analysis"]["equilibrium"]
        if eq is None:
            x_eq = resolve_target(spec, model)
        else:
            x_eq = resolve_state(model, eq, "analysis.equilibrium")
        for j, name in enumerate(spec["analysis"]["outputs"]):
            try:
                model.output_jacobian(x_eq, name)
            except ValueError as exc:
                raise SpecError(f"analysis.outputs[{j}]", str(exc)) from exc
    except SpecError as exc:
        raise UsageError(f"{path}: {exc}") from exc
    gain = _linear_gain(spec, model, path)
    entry = {"kind": m["kind"], "preset": m["preset"]}
    return _report(args, path, model, x_eq, spec["analysis"]["outputs"], gain, entry)


def _report(args: argparse.Namespace, path: Path, model: fa.Model, x_eq: np.ndarray,
            outputs: list[str], gain: Any, entry: dict) -> int:  # fmt: skip
    report = linear_report(model, x_eq, outputs)
    report["model"] = entry
    if gain is not None:
        a, b = model.linearization(x_eq)
        report["closed_loop_poles"] = _complex_list(_sort(np.linalg.eigvals(a - b @ gain)))
    if args.json:
        json.dump(report, sys.stdout, indent=1)
        print()
    else:
        name = entry["kind"] + (f".{entry['preset']}" if entry["preset"] else "")
        print(format_report(report, f"flexarm analyze: {path}: {name}"))
    return 0
