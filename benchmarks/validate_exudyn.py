"""Validation of the single flexible link at large deflection against EXUDYN (not a test).

The link of docs/design.md: L = 1 m, rho = 1 kg/m, EI = 10 N m^2, hub Jh = 0.1 kg m^2, tip
mass mp = 0.1 kg (no rotary inertia), horizontal, undamped. The reference is EXUDYN's
geometrically exact ANCF cable (`ObjectANCFCable2D`, 32 elements, axial stiffness
EA = 1e6 N so that the cable is inextensible to 1e-5) clamped to a rigid hub on a revolute
joint (`ObjectRigidBody2D`, `ObjectJointRevolute2D`, clamp `ObjectJointGeneric` on the
cable's first node), the payload a point mass pinned to the cable's last node, integrated by
the generalized-alpha method without numerical damping (spectral radius 1, the trapezoidal
rule), step 1 ms. flexarm: 3 clamped-mass modes, RK4 at 1 ms.

The manoeuvre, for `T = 0.5` and `5` N m: hub torque `+T` for `0 <= t < 0.5` s, `-T` for
`0.5 <= t < 1` s, then 0 (free motion) until `t = 2` s, from rest. (EXUDYN's trapezoidal rule
evaluates the torque at both ends of a step; at a switching time it gets the mean of the two
sides, so that the impulse of each step is the zero-order hold's to second order.)

Tip deflection: the tip's transverse displacement in the hub frame, `w(L) = p . e2` with `p`
the tip position and `e2` the hub frame's normal to the undeformed link. flexarm: from the
recorded outputs `joint` and `tip_position`, `w = p_x cos(theta) + p_y sin(theta)`. EXUDYN:
the cable's last node's position `p` and the hub node's angle `phi` (from the +x axis),
`w = -p_x sin(phi) + p_y cos(phi)`. Both are sampled every 1 ms; the error is
`max_t |w_flexarm - w_EXUDYN|` (m).

Printed per torque: the peak `|w|` of the reference, the error of flexarm with
centrifugal stiffening off, on (the default), with the second-order option and with the exact
inextensible kinematics (`second_order=True, exact_kinematics=True`), and the largest
hub-angle difference. Needs `pip install exudyn` (not a dependency of flexarm; about
40 MB). One reference run takes about 10 s on an idle core.

Measured (EXUDYN 1.13.6, 3 modes, 1 ms), error max over time (m):

    +-0.5 N m (peak 0.0446 m): off 1.1e-3, on 3.4e-4, second order 4.8e-5, exact 4.8e-5
    +-5 N m   (peak 0.415 m):  off 0.85,   on 0.22,   second order 0.032,  exact 1.3e-3

Second order with 3..8 modes stays at 0.0316-0.0321 on the fast slew, and against 16 or 64
elements (0.5 ms) too: the truncation of the kinematics. The exact kinematics fall with the
modes: 5.4e-4 (5 modes), 5.6e-4 (8), and 2.2e-4 with 8 modes against 64 elements at 0.5 ms;
the slow slew's 4.8e-5 is the 1 ms step's and the reference's (1.7e-5 with 64 elements at
0.5 ms). Tables in docs/large_deflection.md.

Usage: python benchmarks/validate_exudyn.py [--elements 32] [--dt 1e-3] [--modes 3 [5 8]]
[--axial-stiffness 1e6]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import flexarm as fa

L, RHO, EI, JH, MP = 1.0, 1.0, 10.0, 0.1, 0.1
T_END, T_SWITCH, T_FREE = 2.0, 0.5, 1.0
RECORD = 1e-3


def torque_at(t: float, amplitude: float) -> float:
    """The bang-bang schedule (N m), with the mean of both sides at a switching time."""
    eps = 1e-9
    if abs(t - T_SWITCH) < eps:
        return 0.0
    if abs(t - T_FREE) < eps:
        return -0.5 * amplitude
    if t < T_SWITCH:
        return amplitude
    if t < T_FREE:
        return -amplitude
    return 0.0


def exudyn_reference(
    amplitude: float, elements: int, dt: float, axial_stiffness: float = 1e6
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`(t, phi, w)` of the ANCF reference, sampled every `RECORD` s (s, rad, m)."""
    import exudyn as exu
    from exudyn import itemInterface as ei

    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    ground = mbs.AddObject(ei.ObjectGround())
    n_hub = mbs.AddNode(ei.NodeRigidBody2D(referenceCoordinates=[0, 0, 0]))
    hub = mbs.AddObject(ei.ObjectRigidBody2D(physicsMass=1.0, physicsInertia=JH, nodeNumber=n_hub))
    m_hub = mbs.AddMarker(ei.MarkerBodyRigid(bodyNumber=hub, localPosition=[0, 0, 0]))
    mbs.AddObject(ei.ObjectJointRevolute2D(markerNumbers=[
        mbs.AddMarker(ei.MarkerBodyPosition(bodyNumber=ground)),
        mbs.AddMarker(ei.MarkerBodyPosition(bodyNumber=hub)),
    ]))  # fmt: skip
    le = L / elements
    nodes = [
        mbs.AddNode(ei.NodePoint2DSlope1(referenceCoordinates=[i * le, 0, 1, 0]))
        for i in range(elements + 1)
    ]
    cables = [
        mbs.AddObject(ei.ObjectANCFCable2D(
            physicsLength=le, massPerLength=RHO, bendingStiffness=EI,
            axialStiffness=axial_stiffness, nodeNumbers=[nodes[i], nodes[i + 1]],
        ))
        for i in range(elements)
    ]  # fmt: skip
    # The cable's first node is clamped to the hub: position and slope direction.
    m_root = mbs.AddMarker(ei.MarkerBodyRigid(bodyNumber=cables[0], localPosition=[0, 0, 0]))
    mbs.AddObject(
        ei.ObjectJointGeneric(markerNumbers=[m_hub, m_root], constrainedAxes=[1, 1, 0, 0, 0, 1])
    )
    n_mass = mbs.AddNode(ei.NodePoint2D(referenceCoordinates=[L, 0]))
    mbs.AddObject(ei.ObjectMassPoint2D(mass=MP, nodeNumber=n_mass))
    mbs.AddObject(ei.ObjectJointRevolute2D(markerNumbers=[
        mbs.AddMarker(ei.MarkerNodePosition(nodeNumber=nodes[-1])),
        mbs.AddMarker(ei.MarkerNodePosition(nodeNumber=n_mass)),
    ]))  # fmt: skip
    mbs.AddLoad(ei.LoadTorqueVector(
        markerNumber=m_hub,
        loadVectorUserFunction=lambda mbs, t, load: [0.0, 0.0, torque_at(t, amplitude)],
    ))  # fmt: skip
    out = exu.OutputVariableType
    s_hub = mbs.AddSensor(
        ei.SensorNode(nodeNumber=n_hub, outputVariableType=out.Coordinates, storeInternal=True)
    )
    s_tip = mbs.AddSensor(
        ei.SensorNode(nodeNumber=nodes[-1], outputVariableType=out.Position, storeInternal=True)
    )
    mbs.Assemble()
    settings = exu.SimulationSettings()
    settings.timeIntegration.numberOfSteps = round(T_END / dt)
    settings.timeIntegration.endTime = T_END
    settings.timeIntegration.generalizedAlpha.spectralRadius = 1.0
    settings.timeIntegration.verboseMode = 0
    # Newton's default absolute tolerance (1e-10) is below the rounding of the stiff axial
    # forces (EA = 1e6 N): on the slow manoeuvre the step adaptation then stalls.
    settings.timeIntegration.newton.absoluteTolerance = 1e-6
    settings.solution.file.write = False
    settings.solution.sensors.writePeriod = RECORD
    exu.SolveDynamic(mbs, settings)
    hub_data, tip_data = mbs.GetSensorStoredData(s_hub), mbs.GetSensorStoredData(s_tip)
    t, phi = hub_data[:, 0], hub_data[:, 3]
    px, py = tip_data[:, 1], tip_data[:, 2]
    return t, phi, -px * np.sin(phi) + py * np.cos(phi)


def flexarm_run(
    amplitude: float, modes: int, dt: float, stiffening: bool, second_order: bool, exact: bool
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`(t, theta, w)` of flexarm's link under the same schedule, every `RECORD` s."""
    link = fa.FlexibleLink(
        length=L, linear_density=RHO, flexural_rigidity=EI, hub_inertia=JH, tip_mass=MP,
        modes=modes, damping_ratio=0.0, centrifugal_stiffening=stiffening,
        second_order=second_order, exact_kinematics=exact,
    )  # fmt: skip
    steps = round(T_END / dt)
    # Zero-order hold over each step: the value at the step's midpoint.
    u = np.array([torque_at((k + 0.5) * dt, amplitude) for k in range(steps)])
    res = fa.rollout(
        link, fa.controllers.OpenLoop(u), np.zeros((1, link.nx)), dt=dt, steps=steps,
        record_every=round(RECORD / dt), outputs=["joint", "tip_position"],
    )  # fmt: skip
    y = res.y[0]
    theta, px, py = y[:, 0], y[:, 1], y[:, 2]
    return np.asarray(res.t), theta, px * np.cos(theta) + py * np.sin(theta)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--elements", type=int, default=32, help="ANCF elements (32)")
    parser.add_argument("--dt", type=float, default=1e-3, help="both step sizes, s (1e-3)")
    parser.add_argument("--modes", type=int, nargs="+", default=[3],
                        help="flexarm's assumed modes, one or more counts (3)")  # fmt: skip
    parser.add_argument("--axial-stiffness", type=float, default=1e6,
                        help="the reference cable's EA, N (1e6)")  # fmt: skip
    args = parser.parse_args()
    variants = {
        "stiffening off": (False, False, False),
        "stiffening on": (True, False, False),
        "second order": (True, True, False),
        "exact kinematics": (True, True, True),
    }
    print(f"EXUDYN ANCF cable, {args.elements} elements, EA = {args.axial_stiffness:g} N; "
          f"flexarm {args.modes} modes; dt = {args.dt} s")  # fmt: skip
    for amplitude in (0.5, 5.0):
        start = time.perf_counter()
        t_ref, phi, w_ref = exudyn_reference(
            amplitude, args.elements, args.dt, args.axial_stiffness
        )
        wall = time.perf_counter() - start
        print(f"\n+-{amplitude} N m: reference peak |w| = {np.abs(w_ref).max():.4f} m "
              f"({wall:.1f} s wall)")  # fmt: skip
        for modes in args.modes:
            for name, (stiffening, second_order, exact) in variants.items():
                t, theta, w = flexarm_run(
                    amplitude, modes, args.dt, stiffening, second_order, exact
                )
                if len(t) != len(t_ref) or np.abs(t - t_ref).max() > 1e-9:
                    raise RuntimeError("the two runs are not sampled at the same times")
                err = np.abs(w - w_ref).max()
                hub = np.abs(theta - phi).max()
                print(f"  {modes} modes, {name:16s} tip-deflection error {err:.3e} m (peak |w| "
                      f"{np.abs(w).max():.4f} m), hub angle {hub:.2e} rad")  # fmt: skip


if __name__ == "__main__":
    main()
