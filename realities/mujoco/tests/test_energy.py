"""(2) With damping and contact off (the ball fixed in its cup, the clamp fixed), the total
mechanical energy of a large free swing (the straight stick released under gravity from the
start pose: it swings through about 2x its sag) is conserved: to 1e-6 of the swing's peak
kinetic energy with MuJoCo's RK4 (the forces derive from the energy: springs, gravity,
inertia), and within 0.5 % with the reality's own integrator (implicitfast, first order:
a bounded oscillation that halves with the time step, no drift)."""

import mujoco
import numpy as np

from gfi_mujoco import model as mdl
from gfi_mujoco import params as P


def swing(integrator, timestep, duration=3.0):
    cfg = P.Config(timestep=timestep, ball_fixed=True, arm_fixed=True, damping=False,
                   contact=False)
    xml = mdl.build_xml(cfg, energy=True)
    xml = xml.replace('integrator="implicitfast"', f'integrator="{integrator}"')
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    energy, kinetic = [], []
    for _ in range(int(round(duration / timestep))):
        mujoco.mj_step(m, d)
        mujoco.mj_energyPos(m, d)
        mujoco.mj_energyVel(m, d)
        energy.append(d.energy[0] + d.energy[1])
        kinetic.append(d.energy[1])
    return np.array(energy), np.array(kinetic)


def test_energy_is_conserved_with_rk4():
    e, k = swing("RK4", 0.00025)
    assert k.max() > 0.1  # J: a real swing
    assert np.abs(e - e[0]).max() <= 1e-6 * k.max()


def test_energy_is_bounded_with_the_realitys_integrator():
    e1, k1 = swing("implicitfast", 0.00025)
    e2, _ = swing("implicitfast", 0.000125)
    err1 = np.abs(e1 - e1[0]).max() / k1.max()
    err2 = np.abs(e2 - e2[0]).max() / k1.max()
    assert err1 <= 5e-3
    assert 1.8 < err1 / err2 < 2.2  # first order in the time step
    # No drift: the last second's mean energy equals the first second's.
    n = len(e1) // 3
    assert abs(e1[-n:].mean() - e1[:n].mean()) <= 1e-3 * k1.max()
