"""Sweep ROSCO's pitch-loop tuning (omega_pc, zeta_pc) on the vswt plant, ROS-free.

For each setting: tune ROSCO with config/rosco/tuning.yaml but that (omega_pc, zeta_pc),
run the plant of config/turbine.yaml (PlantSimulator, RK4, 0.01 s) under ROSCO through its
DISCON interface at 14 m/s, step to 16 m/s at 50 s, 100 s in all, and print the RMS of
omega_r - omega_rated over 10-100 s and 75-100 s and the pitch command's peak-to-peak
over 75-100 s (a limit cycle shows as a large late RMS and swing).

Run:  .venv/bin/python tools/rosco_pitch_sweep.py 2>/dev/null   (docs/rosco.md quotes it;
ROSCO's own messages go to stderr)
"""

import copy
import math
import os
import sys
import tempfile

import numpy as np
import yaml

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
for pkg in ('vswt_common', 'vswt_plant', 'vswt_controller'):
    sys.path.insert(0, os.path.join(ROOT, 'src', pkg))

from vswt_common.turbine import load_turbine_parameters  # noqa: E402
from vswt_controller import rosco_tune  # noqa: E402
from vswt_controller.discon import Measurements, RoscoController  # noqa: E402
from vswt_plant.integrate import PlantSimulator  # noqa: E402
from vswt_plant.model import TurbineModel  # noqa: E402

SETTINGS = [(0.6, 0.7), (0.3, 0.7), (0.25, 0.7), (0.2, 0.7), (0.15, 0.7), (0.1, 0.7),
            (0.3, 1.0), (0.2, 1.0)]


class _FortranOutputToStderr:
    """ROSCO writes its banner and warnings to file descriptor 1: send them to 2."""

    def __enter__(self):
        sys.stdout.flush()
        self.saved = os.dup(1)
        os.dup2(2, 1)

    def __exit__(self, *exc):
        sys.stdout.flush()
        os.dup2(self.saved, 1)
        os.close(self.saved)


def run(params, discon, period=0.01, horizon=100.0):
    """Run the plant with ROSCO for ``horizon`` [s]; return the sampled rows."""
    sim = PlantSimulator(TurbineModel(params), [1.26, 0, 0, 0, 0, 0, 0, 0], substeps=4)
    rosco = RoscoController(discon, period)
    u = np.zeros(2)
    rows = []
    try:
        for k in range(int(round(horizon / period))):
            t = k * period
            v = 14.0 if t < 50.0 else 16.0
            x = sim.state
            wg = params.gear_ratio * x[0]
            pitch, torque = rosco.step(t, Measurements(
                rotor_speed=x[0], generator_speed=wg, generator_torque=u[1],
                pitch_rad=math.radians(u[0]), wind_speed=v, electrical_power=u[1] * wg))
            u = np.array([min(max(math.degrees(pitch), params.min_pitch_deg),
                              params.max_pitch_deg), min(torque, params.max_generator_torque)])
            rows.append((t, x[0], u[0]))
            sim.advance(u, v, period)
    finally:
        rosco.close()
    return np.array(rows)


def main():
    """Run the sweep and print its results."""
    params = load_turbine_parameters(os.path.join(ROOT, 'config', 'turbine.yaml'))
    with open(os.path.join(ROOT, 'config', 'rosco', 'tuning.yaml'), encoding='utf-8') as f:
        base = yaml.safe_load(f)
    print('omega_pc  zeta_pc  RMS e 10-100 s  RMS e 75-100 s  pitch p2p 75-100 s [deg]')
    for omega, zeta in SETTINGS:
        tuning = copy.deepcopy(base)
        tuning['controller_params'].update(omega_pc=omega, zeta_pc=zeta)
        with tempfile.TemporaryDirectory() as tmp, _FortranOutputToStderr():
            a = run(params, rosco_tune.tune_vswt(params, tuning, tmp))
        e = a[:, 1] - params.rated_rotor_speed
        mid, late = a[:, 0] > 10.0, a[:, 0] > 75.0
        print(f'{omega:8.2f}  {zeta:7.2f}  {np.sqrt(np.mean(e[mid] ** 2)):14.4f}  '
              f'{np.sqrt(np.mean(e[late] ** 2)):14.4f}  {np.ptp(a[late, 2]):10.2f}', flush=True)


if __name__ == '__main__':
    main()
