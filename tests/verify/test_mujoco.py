"""MuJoCo multibody crane against the spherical-pendulum ODE on the same setpoints.

Two independent implementations of the same physics (MuJoCo's generalised-coordinate
multibody dynamics with a ball joint, and the Cartesian constrained ODE of
gltrack.verify.simulate) must agree.  Skipped, with the reason, where MuJoCo is not installed.
"""

from __future__ import annotations

import numpy as np
import pytest
from support.cli import invoke
from support.verify import compile_to

from gltrack.verify.mjsim import available

pytestmark = pytest.mark.skipif(available() is not None, reason=str(available()))

from gltrack.core.hermite import SetpointPath  # noqa: E402
from gltrack.io.outdir import load_output  # noqa: E402
from gltrack.verify.simulate import simulate_spherical  # noqa: E402


@pytest.fixture(scope="module")
def short(tmp_path_factory):
    return load_output(compile_to(tmp_path_factory.mktemp("mj"), a=0.25, b=0.12))


@pytest.mark.parametrize("mode,damping,tol", [("quintic", 0.0, 2e-6), ("cubic", 0.0, 2e-6),
                                              ("linear", 0.0, 5e-5), ("quintic", 0.8, 1e-4)])
def test_mujoco_and_ode_agree_on_the_same_setpoints(short, mode, damping, tol):
    # linear interpolation: MuJoCo spreads each impulse over one 1 ms step; damping: its force is
    # held over each step (first order in the step), hence the looser tolerances there
    from gltrack.verify.mjsim import simulate_mujoco

    path = SetpointPath(short.dt, short.pos, short.vel, short.acc, mode)
    t = np.arange(len(short.t) + 100) * short.dt
    kw = dict(length=1.0, mass=0.5, damping=damping, gravity=9.81)
    ode = simulate_spherical(path, t, **kw)
    mj = simulate_mujoco(path, t, **kw)
    motion = np.abs(ode.y - ode.y[0]).max()
    assert motion > 0.2
    assert np.linalg.norm(mj.y - ode.y, axis=1).max() < tol
    assert np.abs(mj.tilt_deg - ode.tilt_deg).max() < 1e3 * tol
    assert mj.extra["pivot_error_max"] < 1e-4
    assert np.abs(mj.u - path.sample(t)[0]).max() < 1e-4


def test_mjcf_is_a_valid_model_with_the_right_joints():
    import mujoco

    from gltrack.verify.mjsim import crane_mjcf

    m = mujoco.MjModel.from_xml_string(crane_mjcf(1.3, 0.4))
    kinds = [int(m.jnt_type[i]) for i in range(m.njnt)]
    assert kinds == [int(mujoco.mjtJoint.mjJNT_SLIDE)] * 2 + [int(mujoco.mjtJoint.mjJNT_BALL)]
    assert m.nv == 5


def test_verify_mujoco_reports_the_same_figures_as_the_ode(tmp_path):
    import json

    folder = compile_to(tmp_path)
    assert invoke("verify", folder, "--mujoco", "--no-plots", "--settle", "2", "-q").code == 0
    doc = json.loads((folder / "verify.json").read_text())
    mj, sph = doc["simulators"]["mujoco"], doc["simulators"]["spherical"]
    for k in ("max_dev_reference", "rms_dev_reference", "max_dev_prediction"):
        assert mj[k] == pytest.approx(sph[k], abs=2e-6)
    for k in ("max_tilt_deg", "residual_sway_deg"):
        assert mj[k] == pytest.approx(sph[k], abs=1e-3)
    assert (folder / "verify-mujoco.xml").read_text().startswith("<mujoco")
