"""MuJoCo multibody simulation of the crane (optional: ``pip install gltrack[mujoco]``).

The model mirrors the paper's Simscape set-up: a trolley on two prismatic (slide) joints in
the horizontal plane and a spherical (ball) joint at the trolley carrying a point-like load
on a massless rope of length ``l``.  :func:`crane_mjcf` generates the MJCF text.

Driving the trolley.  The robot in the paper is a stiff position controller: the trolley
goes where the setpoints say, whatever the load does.  Here the two carriages are heavy
(``TROLLEY_MASS_RATIO`` times the load) and each MuJoCo step gets the force that gives
them the acceleration of the interpolated setpoint path over that step (the change of its
velocity over the step divided by the step, so the impulses of linear interpolation are
applied in the step they fall in), plus a stiff PD correction on the remaining position
and velocity error and the computed reaction of the swinging load.  The trolley then
follows the setpoints to well under a micrometre (``pivot_error_max`` in the result).
The steps are aligned with the setpoint samples; the integrator is MuJoCo's RK4.

Damping ``b`` is a viscous force ``-b v_load`` on the load body (``xfrc_applied``), as in the
linear model; MuJoCo's joint damping would act on the joint's angular rate instead.  The
force is computed at the start of each step and held over it, which is first-order in the
step: with damping the agreement with the ODE is ~1e-4 m rather than ~1e-6 m.

A rope of varying length (a 3-axis path: trolley x, y and the rope length ``l``, crane3d):
the load hangs from the ball joint through a slide joint along the rope
(:func:`crane3d_mjcf`), driven like the trolley's slides: each step gets the force that gives
it the acceleration of the hoist's setpoint path, with the ball joint free.
"""

from __future__ import annotations

import math

import numpy as np

from ..core.hermite import SetpointPath
from .simulate import SimResult

__all__ = ["available", "crane_mjcf", "crane3d_mjcf", "simulate_mujoco", "TROLLEY_MASS_RATIO", "MAX_STEP"]

TROLLEY_MASS_RATIO = 1.0e4
#: the MuJoCo time step is the largest divisor of the setpoint interval not above this (s)
MAX_STEP = 1.0e-3


def available() -> str | None:
    """None if MuJoCo can be used, else the reason it cannot."""
    try:
        import mujoco  # noqa: F401, PLC0415 (optional: its presence is the question)
    except Exception as exc:  # noqa: BLE001 - ImportError, or a broken binary
        return f"MuJoCo is not installed or cannot be loaded ({type(exc).__name__}: {exc}); " \
               "pip install 'gltrack[mujoco]'"
    return None


def crane_mjcf(length: float, mass: float, gravity: float = 9.81, timestep: float = MAX_STEP,
               x0: float = 0.0, y0: float = 0.0) -> str:
    """MJCF of the crane: world -> carriage (slide x) -> trolley (slide y) -> load (ball)."""
    mt = TROLLEY_MASS_RATIO * mass
    it = mt * 1e-2
    r = min(0.02, 0.05 * length)
    li = mass * (1e-3 * length) ** 2  # a near point mass: (2/5) m r^2 with r = l/1000
    return f"""<mujoco model="gltrack-crane">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{timestep!r}" gravity="0 0 {-gravity!r}" integrator="RK4"/>
  <worldbody>
    <body name="carriage" pos="{x0!r} {y0!r} {length!r}">
      <joint name="slide_x" type="slide" axis="1 0 0"/>
      <inertial pos="0 0 0" mass="{mt!r}" diaginertia="{it!r} {it!r} {it!r}"/>
      <body name="trolley" pos="0 0 0">
        <joint name="slide_y" type="slide" axis="0 1 0"/>
        <inertial pos="0 0 0" mass="{mt!r}" diaginertia="{it!r} {it!r} {it!r}"/>
        <geom type="box" size="{2 * r!r} {2 * r!r} {r!r}" contype="0" conaffinity="0" mass="0"/>
        <body name="load" pos="0 0 0">
          <joint name="rope" type="ball" pos="0 0 0" damping="0"/>
          <inertial pos="0 0 {-length!r}" mass="{mass!r}" diaginertia="{li!r} {li!r} {li!r}"/>
          <geom type="capsule" fromto="0 0 0 0 0 {-length!r}" size="{r / 10!r}" contype="0" conaffinity="0"
                mass="0"/>
          <site name="load" pos="0 0 {-length!r}" size="{r!r}"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def crane3d_mjcf(length: float, mass: float, gravity: float = 9.81, timestep: float = MAX_STEP,
                 x0: float = 0.0, y0: float = 0.0, height: float | None = None) -> str:
    """MJCF of the hoisting crane: world -> carriage (slide x) -> trolley (slide y) -> rope
    (ball) -> load (slide along the rope, ``hoist``: its position is ``l - length``)."""
    mt = TROLLEY_MASS_RATIO * mass
    it = mt * 1e-2
    r = min(0.02, 0.05 * length)
    li = mass * (1e-3 * length) ** 2
    mr = 1e-6 * mass  # the rope body: (nearly) massless
    ir = mr * (1e-3 * length) ** 2
    z = length if height is None else height
    return f"""<mujoco model="gltrack-crane3d">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{timestep!r}" gravity="0 0 {-gravity!r}" integrator="RK4"/>
  <worldbody>
    <body name="carriage" pos="{x0!r} {y0!r} {z!r}">
      <joint name="slide_x" type="slide" axis="1 0 0"/>
      <inertial pos="0 0 0" mass="{mt!r}" diaginertia="{it!r} {it!r} {it!r}"/>
      <body name="trolley" pos="0 0 0">
        <joint name="slide_y" type="slide" axis="0 1 0"/>
        <inertial pos="0 0 0" mass="{mt!r}" diaginertia="{it!r} {it!r} {it!r}"/>
        <geom type="box" size="{2 * r!r} {2 * r!r} {r!r}" contype="0" conaffinity="0" mass="0"/>
        <body name="rope" pos="0 0 0">
          <joint name="rope" type="ball" pos="0 0 0" damping="0"/>
          <inertial pos="0 0 0" mass="{mr!r}" diaginertia="{ir!r} {ir!r} {ir!r}"/>
          <body name="load" pos="0 0 {-length!r}">
            <joint name="hoist" type="slide" axis="0 0 -1"/>
            <inertial pos="0 0 0" mass="{mass!r}" diaginertia="{li!r} {li!r} {li!r}"/>
            <site name="load" pos="0 0 0" size="{r!r}"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def simulate_mujoco(path: SetpointPath, t_eval, *, length: float, mass: float, damping: float = 0.0,
                    gravity: float = 9.81, max_step: float = MAX_STEP) -> SimResult:
    """Simulate the MJCF crane driven by ``path``; sample at ``t_eval`` (multiples of the
    setpoint interval ``path.dt`` from ``path.t0``, as the verification uses)."""
    import mujoco  # noqa: PLC0415 (optional dependency)

    if path.q not in (2, 3):
        raise ValueError("the MuJoCo crane needs a 2-axis pivot path (x, y), or 3 axes (x, y, rope length)")
    hoist = path.q == 3
    sub = max(1, int(math.ceil(path.dt / max_step - 1e-9)))
    h = path.dt / sub
    if hoist:
        x0, y0, length = (float(v) for v in path.start)
        xml = crane3d_mjcf(length, mass, gravity, h, x0, y0)
    else:
        x0, y0 = (float(v) for v in path.start)
        xml = crane_mjcf(length, mass, gravity, h, x0, y0)
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    load_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "load")
    site_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "load")
    troll_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "trolley")
    mujoco.mj_forward(model, data)
    kp, kd = (2 * math.pi * 20.0) ** 2, 2 * 2 * math.pi * 20.0  # 20 Hz critically damped correction

    t_eval = np.asarray(t_eval, dtype=float)
    steps_at = np.rint((t_eval - path.t0) / h).astype(np.int64)
    if np.any(np.abs(steps_at * h + path.t0 - t_eval) > 1e-9 * max(1.0, float(t_eval[-1]))) or steps_at[0] < 0:
        raise ValueError("t_eval must be on the setpoint grid")
    nsteps = int(steps_at[-1])
    # pivot velocity just before each step boundary (left limits: linear interpolation jumps)
    tb = path.t0 + np.arange(nsteps + 1) * h
    eps = 1e-9 * h
    _, v_left, _ = path.sample(tb - eps)
    p_ref, v_right, _ = path.sample(tb)
    v_left[0] = 0.0

    Y = np.empty((len(t_eval), 2))
    P = np.empty((len(t_eval), 2))
    Z = np.empty(len(t_eval))
    j = 0
    pivot_err = 0.0
    start = np.array([x0, y0, length]) if hoist else np.array([x0, y0])
    # driven coordinates (qpos index, qvel index): the slides, and the hoist after the ball joint
    drive_q = [0, 1, 6] if hoist else [0, 1]
    drive_v = [0, 1, 5] if hoist else [0, 1]
    vel6 = np.zeros(6)
    for i in range(nsteps + 1):
        mujoco.mj_forward(model, data)  # positions, mass matrix and bias forces of this state
        while j < len(steps_at) and steps_at[j] == i:
            Y[j] = data.site_xpos[site_id][:2]
            P[j] = data.xpos[troll_id][:2]
            Z[j] = data.site_xpos[site_id][2] - data.xpos[troll_id][2]
            pivot_err = max(pivot_err, float(np.abs(P[j] - p_ref[i][:2]).max()))
            if hoist:
                pivot_err = max(pivot_err, abs(float(data.qpos[6]) + length - float(p_ref[i][2])))
            j += 1
        if i == nsteps:
            break
        # desired carriage acceleration over the step: velocity change / step (incl. impulses)
        a_des = (v_left[i + 1] - v_left[i]) / h
        corr = kp * (p_ref[i] - start - data.qpos[drive_q]) + kd * (v_right[i] - data.qvel[drive_v])
        if damping:
            mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_SITE, site_id, vel6, 0)
            data.xfrc_applied[load_id, :3] = -damping * vel6[3:]  # at the load's centre of mass
        data.qfrc_applied[drive_v] = _slide_forces(mujoco, model, data, a_des + corr, load_id, drive_v)
        mujoco.mj_step(model, data)
    return SimResult(t_eval, Y, P, _tilt(Y - P, Z), None,
                     {"z": Z, "pivot_error_max": pivot_err, "timestep": h, "mjcf": xml,
                      "mujoco_version": mujoco.__version__})


def _slide_forces(mujoco, model, data, a_s, load_id, driven=(0, 1)):
    """Generalised slide forces giving the driven coordinates (``driven``: qvel indices) the
    acceleration ``a_s`` with the ball joint free: rows of ``M qacc + bias = tau + f_ext``."""
    M = np.zeros((model.nv, model.nv))
    if hasattr(data, "qM"):  # MuJoCo 3: mj_fullM(model, dst, qM)
        mujoco.mj_fullM(model, M, data.qM)
    else:  # MuJoCo 4: mj_fullM(model, data, dst)
        mujoco.mj_fullM(model, data, M)
    bias = data.qfrc_bias.copy()
    ext = np.zeros(model.nv)
    if np.any(data.xfrc_applied[load_id]):
        f = data.xfrc_applied[load_id]
        mujoco.mj_applyFT(model, data, f[:3], f[3:], data.xipos[load_id], load_id, ext)
    s = np.asarray(driven)
    b = np.setdiff1d(np.arange(model.nv), s)
    if list(driven) == [0, 1]:  # the fixed-length crane: plain slices, as before
        s, b = slice(0, 2), slice(2, model.nv)
    else:
        M = M.copy()
        return (M[np.ix_(s, s)] @ a_s + M[np.ix_(s, b)] @ np.linalg.solve(M[np.ix_(b, b)], ext[b] - bias[b]
                - M[np.ix_(b, s)] @ a_s) + bias[s] - ext[s])
    qacc_b = np.linalg.solve(M[b, b], ext[b] - bias[b] - M[b, s] @ a_s)
    return M[s, s] @ a_s + M[s, b] @ qacc_b + bias[s] - ext[s]


def _tilt(rel_xy: np.ndarray, z: np.ndarray) -> np.ndarray:
    r = np.sqrt(np.sum(rel_xy**2, axis=1) + z**2)
    return np.degrees(np.arccos(np.clip(-z / r, -1.0, 1.0)))
