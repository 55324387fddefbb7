"""Exact tip tracking of a flexible link (issue 16): stable inversion against the causal laws.

docs/design.md's example link (three clamped-mass modes, 1 % damping, horizontal) moves its tip
0.5 rad rest-to-rest in 1 s (a quintic), torque limit 3 N m for every law:

(a) rigid computed torque on the hub (the seed's law on the rigid model, delta = 0),
(b) output redefinition: input-output linearization of point(0.7), below the critical
    alpha = 0.799,
(c) causal exact inversion: input-output linearization of the tip itself, whose zero dynamics
    (tip zeros +37.3 / -33.5 rad/s) diverge until the torque saturates,
(d) stable inversion + LQR around x_d(t): bounded, exact to the zero-order hold, and starting
    before the motion (pre-actuation, decaying like exp(37.3 t) for t -> -inf: the unstable
    tip zero of this damped link; 35.4 rad/s undamped).

Top: tip error (log scale); middle: hub torque, with the pre-actuation before t = 0; bottom:
the tip angles. The numbers are printed.

    python examples/tip_tracking.py [out.png]
"""

from __future__ import annotations

import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import flexarm as fa  # noqa: E402
from flexarm.inversion import RestToRest  # noqa: E402
from flexarm.inversion.comparison import compare_tip_tracking  # noqa: E402

LABELS = {
    "rigid": "(a) rigid computed torque",
    "redefined": "(b) output redefinition, point(0.7)",
    "causal": "(c) causal exact inversion of the tip",
    "stable": "(d) stable inversion + LQR",
}


def main(out: str = "tip_tracking.png") -> None:
    link = fa.FlexibleLink(length=1.0, linear_density=1.0, flexural_rigidity=10.0,
                           hub_inertia=0.1, tip_mass=0.1, modes=3, damping_ratio=0.01)  # fmt: skip
    move = RestToRest(0.0, 0.5, 1.0, smoothness=2)
    runs, inv = compare_tip_tracking(link, move, u_max=3.0, alpha=0.7)
    print(
        f"tip zeros (rad/s): {np.round(np.sort(inv.zeros.real[np.abs(inv.zeros.imag) < 1e-9]), 3)}"
    )
    print(f"pre-actuation {inv.t_pre:.3f} s, post-actuation {inv.t_post:.3f} s (accuracy 1e-6)")
    for name, r in runs.items():
        print(
            f"{LABELS[name]:40s} tip RMS error {r.rms:9.3g} rad, "
            f"max |u| {np.max(np.abs(r.u)):.3g} N m"
        )

    fig, ax = plt.subplots(3, 1, figsize=(8, 9), sharex=True)
    for name, r in runs.items():
        err = np.abs(r.tip - r.tip_desired)
        ax[0].semilogy(r.t, np.maximum(err, 1e-9), label=LABELS[name], lw=1.2)
        ax[1].plot(r.t, r.u, lw=1.2)
        ax[2].plot(r.t, r.tip, lw=1.2)
    ax[2].plot(runs["stable"].t, runs["stable"].tip_desired, "k--", lw=1, label="desired tip")
    for a in ax:
        a.axvspan(runs["stable"].t[0], 0.0, color="0.92")
        a.axvline(0.0, color="0.5", lw=0.6)
        a.axvline(move.end, color="0.5", lw=0.6)
    ax[0].set_ylabel("|tip error| (rad)")
    ax[0].set_ylim(1e-8, 10)
    ax[0].legend(fontsize=8, loc="lower right")
    ax[1].set_ylabel("hub torque (N m)")
    ax[1].text(runs["stable"].t[0] + 0.01, 2.4, "pre-actuation", fontsize=8)
    ax[2].set_ylabel("tip angle (rad)")
    ax[2].set_ylim(-0.3, 1.0)
    ax[2].legend(fontsize=8, loc="upper left")
    ax[2].set_xlabel("time (s)")
    fig.suptitle("Flexible link, 0.5 rad tip move in 1 s, |u| <= 3 N m")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")


if __name__ == "__main__":
    main(*sys.argv[1:])
