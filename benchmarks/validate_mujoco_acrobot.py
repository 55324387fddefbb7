"""Validation against MuJoCo (issue 12): flexarm's `dm_control` Acrobot preset against
MuJoCo's own simulation of dm_control's acrobot, over a short free swing and a driven one.

Not a test: `mujoco` (about 26 MB with its OpenGL and GLFW dependencies) is not in the test
extra. Run it where mujoco is installed (`pip install "mujoco<4"`):

    python benchmarks/validate_mujoco_acrobot.py

The MJCF is dm_control's acrobot reduced to what the dynamics see: two capsules of 1 kg,
`fromto` 1 m along the link, radii 0.05 m (upper) and 0.049 m (lower arm; MuJoCo computes
their inertias, 0.0955703 and 0.0953037 kg m^2 rounded), hinges about
the y axis with damping 0.05, gravity 9.81, the elbow motor with gear 2 and its control range
[-1, 1], contacts off (`constraint="disable"`). MuJoCo's link frames point up (`qpos = 0` is
upright); flexarm's first angle is measured from the downward vertical, so
`theta1 = qpos1 + pi` and `theta2 = qpos2` (the hinge axis +y turns +z towards +x, which is
flexarm's counterclockwise sense seen from -y; the dynamics are mirror-symmetric anyway).

Both integrate with classical RK4 at the same `dt` and the control held over each step, so
the integrators are the same map; what is left is the model: the preset's inertias are
dm_control's rounded to 7 significant digits (`I1 = 0.0955703`, `I2 = 0.0953037`), a relative
difference of up to 5e-7 in `M`, which over a 2 s swing moves the angles by about 1e-6 rad.
With MuJoCo's own (unrounded) inertias the two are the same map up to floating-point
association, so the difference must be at rounding level (`TOL_EXACT` = 1e-9). The script
prints the inertias MuJoCo computed and both differences, and exits non-zero when one exceeds
its tolerance (`TOL` = 1e-5 rad and rad/s for the preset, a few times the rounding estimate).
A third run adds MuJoCo's `armature` (0.02 kg m^2 on both joints) against flexarm's
`rotor_inertia = armature / n^2` behind the preset's gear 2, to the same `TOL_EXACT`.
"""

from __future__ import annotations

import math
import sys

import numpy as np

import flexarm as fa

TOL = 1e-5
TOL_EXACT = 1e-9
ARMATURE = 0.02

MJCF = """
<mujoco model="acrobot">
  <option timestep="{dt}" integrator="RK4" gravity="0 0 -9.81">
    <flag constraint="disable"/>
  </option>
  <default>
    <joint damping=".05" armature="{armature}"/>
    <geom type="capsule" mass="1"/>
  </default>
  <worldbody>
    <body name="upper_arm" pos="0 0 2">
      <joint name="shoulder" type="hinge" axis="0 1 0"/>
      <geom name="upper_arm" fromto="0 0 0 0 0 1" size="0.05"/>
      <body name="lower_arm" pos="0 0 1">
        <joint name="elbow" type="hinge" axis="0 1 0"/>
        <geom name="lower_arm" fromto="0 0 0 0 0 1" size="0.049"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="elbow" joint="elbow" gear="2" ctrllimited="true" ctrlrange="-1 1"/>
  </actuator>
</mujoco>
"""


def mujoco_swing(
    x0: np.ndarray, u: np.ndarray, dt: float, armature: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """MuJoCo's states in flexarm's convention `(steps + 1, 4)`, and the inertias about the
    centres of mass (kg m^2) MuJoCo computed for the two capsules."""
    import mujoco

    model = mujoco.MjModel.from_xml_string(MJCF.format(dt=dt, armature=armature))
    data = mujoco.MjData(model)
    data.qpos[:] = [x0[0] - math.pi, x0[1]]
    data.qvel[:] = x0[2:]
    mujoco.mj_forward(model, data)
    out = [x0.copy()]
    for k in range(len(u)):
        data.ctrl[:] = u[k]
        mujoco.mj_step(model, data)
        out.append(np.array([data.qpos[0] + math.pi, data.qpos[1], *data.qvel]))
    # body_inertia: principal inertias about each body's centre of mass; the hinge axis is y.
    inertias = model.body_inertia[1:3, 1].copy()
    return np.array(out), inertias


def main() -> int:
    try:
        import mujoco  # noqa: F401
    except ImportError:
        print("mujoco is not installed: pip install 'mujoco<4'")
        return 2
    dt, steps = 0.01, 200
    cases = (
        ("free swing", np.array([0.6, -0.4, 0.0, 0.5]), np.zeros((steps, 1))),
        ("driven", np.array([0.1, 0.2, -0.3, 0.0]),
         0.8 * np.sin(np.arange(steps) * dt * 3)[:, None]),
    )  # fmt: skip
    worst = {"preset": 0.0, "exact inertias": 0.0, "armature": 0.0}
    for name, x0, u in cases:
        theirs, inertias = mujoco_swing(x0, u[:, 0], dt)
        arms = {
            "preset": fa.Acrobot.dm_control(),
            "exact inertias": fa.Acrobot.dm_control(I1=float(inertias[0]), I2=float(inertias[1])),
        }
        for label, arm in arms.items():
            ours = fa.rollout(arm, fa.controllers.OpenLoop(u), x0, dt=dt, steps=steps).x[0]
            diff = np.abs(ours - theirs)
            diff[:, :2] = np.abs((ours[:, :2] - theirs[:, :2] + math.pi) % (2 * math.pi) - math.pi)
            worst[label] = max(worst[label], diff.max())
            print(f"{name}, {label}: max |x_flexarm - x_mujoco| = {diff.max():.2e} over "
                  f"{steps * dt} s")  # fmt: skip
        # MuJoCo's armature is joint-side inertia; flexarm's rotor inertia J_m sits behind
        # the gear n (2 on both joints in this preset) and reflects as n^2 J_m.
        theirs, _ = mujoco_swing(x0, u[:, 0], dt, armature=ARMATURE)
        arm = fa.Acrobot.dm_control(I1=float(inertias[0]), I2=float(inertias[1]),
                                    rotor_inertia=(ARMATURE / 4, ARMATURE / 4))  # fmt: skip
        ours = fa.rollout(arm, fa.controllers.OpenLoop(u), x0, dt=dt, steps=steps).x[0]
        diff = np.abs(ours - theirs)
        worst["armature"] = max(worst["armature"], diff.max())
        print(f"{name}, armature {ARMATURE}: max difference {diff.max():.2e}")
    print(f"MuJoCo's capsule inertias about the centres: {inertias} (preset 0.0955703, 0.0953037)")
    print(f"worst: preset {worst['preset']:.2e} (tolerance {TOL:g}), MuJoCo's own inertias "
          f"{worst['exact inertias']:.2e} (tolerance {TOL_EXACT:g})")  # fmt: skip
    ok = worst["preset"] <= TOL and max(worst["exact inertias"], worst["armature"]) <= TOL_EXACT
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
