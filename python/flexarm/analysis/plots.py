"""Plot helpers (matplotlib, non-interactive Agg canvas): pole-zero map, high-gain root locus,
Bode.  Each returns the `matplotlib.figure.Figure` and writes a PNG if `path` is given.
Figures are created with `matplotlib.figure.Figure` (no pyplot state), so they are safe in
headless runs and never pop up windows.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from .high_gain import HighGainLocus, high_gain_locus
from .modal import modal_analysis_at
from .zeros import transmission_zeros

__all__ = [
    "bode_data",
    "mode_shapes",
    "plot_bode",
    "plot_mode_shapes",
    "plot_nyquist",
    "plot_pzmap",
    "plot_root_locus",
    "plot_time_response",
]


def _new_figure(figsize=(6.0, 4.5)) -> Figure:
    fig = Figure(figsize=figsize, dpi=100)
    FigureCanvasAgg(fig)
    return fig


def _save(fig: Figure, path) -> Figure:
    if path is not None:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, format="png")
    return fig


def plot_pzmap(sys, path=None, *, title: str | None = None, zeros=None) -> Figure:
    """Poles (x) and transmission zeros (o) in the s-plane (rad/s)."""
    fig = _new_figure()
    ax = fig.add_subplot(1, 1, 1)
    poles = np.linalg.eigvals(np.asarray(sys.A, dtype=float))
    z = transmission_zeros(sys) if zeros is None else np.asarray(zeros, dtype=complex)
    ax.axhline(0.0, color="0.7", lw=0.8)
    ax.axvline(0.0, color="0.7", lw=0.8)
    ax.plot(poles.real, poles.imag, "x", color="C0", ms=9, mew=2, label="poles")
    if z.size:
        ax.plot(z.real, z.imag, "o", mfc="none", color="C3", ms=9, mew=2, label="zeros")
    ax.set_xlabel("Re s (1/s)")
    ax.set_ylabel("Im s (rad/s)")
    ax.set_title(title or "pole-zero map")
    ax.legend(loc="best")
    ax.grid(True, alpha=0.3)
    return _save(fig, path)


def plot_root_locus(locus_or_sys, path=None, *, title: str | None = None, **sweep) -> Figure:
    """Branches of `A - g B C` (a `HighGainLocus`, or a system swept with
    `high_gain_locus(sys, **sweep)`), with open-loop poles (x) and zeros (o)."""
    locus = (
        locus_or_sys
        if isinstance(locus_or_sys, HighGainLocus)
        else high_gain_locus(locus_or_sys, **sweep)
    )
    fig = _new_figure()
    ax = fig.add_subplot(1, 1, 1)
    ax.axhline(0.0, color="0.7", lw=0.8)
    ax.axvline(0.0, color="0.7", lw=0.8)
    br = locus.branches
    finite = np.isfinite(br)
    lim = 3.0 * max(
        1.0,
        float(np.max(np.abs(locus.zeros), initial=0.0)),
        float(np.max(np.abs(locus.open_loop_poles), initial=0.0)),
    )
    for j in range(br.shape[1]):
        b = br[finite[:, j], j]
        b = b[np.abs(b) <= lim]
        ax.plot(b.real, b.imag, "-", lw=1.5, color=f"C{j % 10}")
    ax.plot(
        locus.open_loop_poles.real,
        locus.open_loop_poles.imag,
        "kx",
        ms=9,
        mew=2,
        label="poles (g = 0)",
    )
    if locus.zeros.size:
        ax.plot(
            locus.zeros.real,
            locus.zeros.imag,
            "o",
            mfc="none",
            color="C3",
            ms=10,
            mew=2,
            label="zeros (g -> inf)",
        )
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_xlabel("Re s (1/s)")
    ax.set_ylabel("Im s (rad/s)")
    sign = "-" if locus.sign < 0 else "+"
    ax.set_title(
        title or f"root locus of A {sign} g B C, g in [{locus.gains[0]:.2g}, {locus.gains[-1]:.2g}]"
    )
    ax.legend(loc="best")
    ax.grid(True, alpha=0.3)
    return _save(fig, path)


def bode_data(sys, omega=None, *, deg: bool = True):
    """`(omega (W,) rad/s, magnitude (ny, nu, W), phase (ny, nu, W))` of `sys`: magnitude
    `|G(j omega)|` (absolute), phase unwrapped along omega (continuous, in degrees by default
    as python-control, rad with `deg=False`), shifted by a whole turn to start in
    `(-270, 90]` degrees. `omega` defaults to `logspace(-1, 3, 500)` rad/s."""
    import control

    w = np.logspace(-1, 3, 500) if omega is None else np.asarray(omega, dtype=float)
    resp = control.frequency_response(sys, w)
    H = np.asarray(resp.complex).reshape(sys.noutputs, sys.ninputs, -1)
    phase = np.unwrap(np.angle(H), axis=-1)
    start = phase[..., :1] if phase.shape[-1] else phase
    phase = phase - 2 * np.pi * (start > np.pi / 2 + 1e-9)
    return w, np.abs(H), np.degrees(phase) if deg else phase


def plot_bode(sys, path=None, *, omega=None, title: str | None = None, deg: bool = True,
              hz: bool = False) -> Figure:  # fmt: skip
    """Bode magnitude (dB) and phase of every input-output pair (`bode_data`, computed with
    `control.frequency_response`): phase unwrapped, in degrees by default (python-control's
    default; `deg=False` for rad), frequency axis in rad/s or, with `hz=True`, in Hz
    (`omega` is given in rad/s either way; default `logspace(-1, 3, 500)`)."""
    w, mag, phase = bode_data(sys, omega, deg=deg)
    f = w / (2 * np.pi) if hz else w
    fig = _new_figure(figsize=(6.0, 6.0))
    ax_m = fig.add_subplot(2, 1, 1)
    ax_p = fig.add_subplot(2, 1, 2, sharex=ax_m)
    for i in range(sys.noutputs):
        for j in range(sys.ninputs):
            lab = f"{sys.input_labels[j]} -> {sys.output_labels[i]}"
            with np.errstate(divide="ignore"):
                ax_m.semilogx(f, 20 * np.log10(mag[i, j]), label=lab)
            ax_p.semilogx(f, phase[i, j], label=lab)
    ax_m.set_ylabel("|G| (dB)")
    ax_p.set_ylabel("phase (deg)" if deg else "phase (rad)")
    ax_p.set_xlabel("frequency (Hz)" if hz else "omega (rad/s)")
    if deg:
        lo, hi = np.nanmin(phase), np.nanmax(phase)
        if np.isfinite(lo) and hi - lo > 90:
            ax_p.set_yticks(np.arange(np.floor(lo / 90) * 90, hi + 90, 90))
    ax_m.set_title(title or f"Bode: {sys.name}")
    ax_m.legend(loc="best", fontsize="small")
    for a in (ax_m, ax_p):
        a.grid(True, which="both", alpha=0.3)
    return _save(fig, path)


def plot_nyquist(sys, path=None, *, omega=None, title: str | None = None,
                 output: int = 0, input: int = 0) -> Figure:  # fmt: skip
    """Nyquist plot of one channel `G_output,input(j omega)` for `omega` in rad/s (default
    `logspace(-2, 3, 2000)`): the curve for positive frequencies (solid, arrows in the
    direction of increasing omega), its mirror for negative ones (dashed) and the critical
    point -1. Poles on the imaginary axis make the curve leave the axes; the limits are set
    from the finite 98th percentile of `|G|`."""
    w, mag, phase = bode_data(sys, np.logspace(-2, 3, 2000) if omega is None else omega,
                              deg=False)  # fmt: skip
    h = mag[output, input] * np.exp(1j * phase[output, input])
    fig = _new_figure(figsize=(5.5, 5.0))
    ax = fig.add_subplot(1, 1, 1)
    ax.plot(h.real, h.imag, "-", color="tab:blue", label="omega > 0")
    ax.plot(h.real, -h.imag, "--", color="tab:blue", alpha=0.6, label="omega < 0")
    finite = np.isfinite(h)
    for k in np.linspace(0, h.size - 2, 6).astype(int)[1:-1]:
        if finite[k] and finite[k + 1]:
            ax.annotate("", xy=(h[k + 1].real, h[k + 1].imag), xytext=(h[k].real, h[k].imag),
                        arrowprops={"arrowstyle": "->", "color": "tab:blue"})  # fmt: skip
    ax.plot([-1], [0], "r+", ms=12, mew=2, label="-1")
    r = np.percentile(np.abs(h[finite]), 98) if finite.any() else 1.0
    r = max(1.2, 1.1 * float(r))
    ax.set(xlim=(-r, r), ylim=(-r, r), xlabel="Re G(j omega)", ylabel="Im G(j omega)")
    ax.set_aspect("equal")
    lab = f"{sys.input_labels[input]} -> {sys.output_labels[output]}"
    ax.set_title(title or f"Nyquist: {sys.name}, {lab}")
    ax.legend(loc="best", fontsize="small")
    ax.grid(True, alpha=0.3)
    return _save(fig, path)


def plot_time_response(sys, path=None, *, T=None, kind: str = "step",
                       title: str | None = None) -> Figure:  # fmt: skip
    """Step (`kind="step"`, a unit input step) or impulse (`kind="impulse"`) response of every
    input-output pair of the linearized system, from python-control (`control.step_response`,
    `control.impulse_response`) over `T` (s; default 10 s in 1000 samples): one panel per
    input, one line per output, in deviation coordinates (the units of each output per unit
    of input, e.g. rad per N m)."""
    import control

    if kind not in ("step", "impulse"):
        raise ValueError(f"kind = {kind!r}: expected 'step' or 'impulse'")
    t = np.linspace(0.0, 10.0, 1000) if T is None else np.asarray(T, dtype=float)
    fn = control.step_response if kind == "step" else control.impulse_response
    resp = fn(sys, T=t)
    y = np.asarray(resp.outputs).reshape(sys.noutputs, sys.ninputs, -1)
    fig = _new_figure(figsize=(6.0, 2.6 * sys.ninputs + 1.0))
    for j in range(sys.ninputs):
        ax = fig.add_subplot(sys.ninputs, 1, j + 1)
        for i in range(sys.noutputs):
            ax.plot(resp.time, y[i, j], label=sys.output_labels[i])
        head = title or f"{kind} response: {sys.name}"
        ax.set(
            ylabel=f"per unit {sys.input_labels[j]}", title=f"{head}, input {sys.input_labels[j]}"
        )
        ax.legend(loc="best", fontsize="small")
        ax.grid(True, alpha=0.3)
    ax.set_xlabel("t (s)")
    return _save(fig, path)


def mode_shapes(model, x_eq, n: int, *, u_eq=0.0, points: int = 50, eps: float = 1e-6):
    """Linearized displacement fields of the first `n` modes of `modal_analysis_at`.

    Needs `model.deformed_shape(q, k) -> (n_links, k, 2)` (points from joint to tip, m). The
    field of mode `j` is the central difference
    `(shape(q_eq + eps phi_j) - shape(q_eq - eps phi_j)) / (2 eps)` (exact to `O(eps^2)`:
    the geometric nonlinearity of `deformed_shape` is removed), including the rigid rotation a
    hub-pinned mode carries.  Returns `(omega (n,) rad/s, base (n_links, points, 2) m,
    fields (n, n_links, points, 2) m per unit modal coordinate)`.
    """
    x_eq = np.asarray(x_eq, dtype=float)
    q_eq = x_eq[: model.nq]
    modes = modal_analysis_at(model, x_eq, u_eq)
    n = min(int(n), modes.shapes.shape[1])
    base = np.asarray(model.deformed_shape(q_eq, points), dtype=float)
    fields = np.empty((n,) + base.shape)
    for j in range(n):
        phi = modes.shapes[:, j]
        plus = np.asarray(model.deformed_shape(q_eq + eps * phi, points), dtype=float)
        minus = np.asarray(model.deformed_shape(q_eq - eps * phi, points), dtype=float)
        fields[j] = (plus - minus) / (2 * eps)
    return modes.omega[:n], base, fields


def plot_mode_shapes(
    model, x_eq, n: int = 3, path=None, *, u_eq=0.0, title: str | None = None, scale: float = 0.15
) -> Figure:
    """The first `n` mode shapes at `x_eq` (from `mode_shapes`) drawn on the
    equilibrium configuration (grey) in the x-y plane, each scaled so that its largest
    displacement is `scale` times the arm's reach; the legend gives omega (rad/s)."""
    omega, base, fields = mode_shapes(model, x_eq, n, u_eq=u_eq)
    fig = _new_figure(figsize=(6.0, 5.0))
    ax = fig.add_subplot(1, 1, 1)
    pts = base.reshape(-1, 2)
    reach = max(float(np.max(np.linalg.norm(pts - pts[0], axis=1))), 1e-12)
    for link in base:
        ax.plot(link[:, 0], link[:, 1], "-", color="0.6", lw=3, label=None)
    for j in range(fields.shape[0]):
        amp = float(np.max(np.linalg.norm(fields[j].reshape(-1, 2), axis=1)))
        k = scale * reach / amp if amp > 0 else 0.0
        for i, link in enumerate(base + k * fields[j]):
            ax.plot(
                link[:, 0],
                link[:, 1],
                "-",
                color=f"C{j % 10}",
                lw=1.8,
                label=(f"mode {j + 1}: " + (f"{omega[j]:.4g} rad/s" if omega[j] > 0 else "rigid"))
                if i == 0
                else None,
            )
    ax.plot([pts[0, 0]], [pts[0, 1]], "ko", ms=6)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title or f"mode shapes (first {fields.shape[0]})")
    ax.legend(loc="best", fontsize="small")
    ax.grid(True, alpha=0.3)
    return _save(fig, path)
