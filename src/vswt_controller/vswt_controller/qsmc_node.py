"""QSMC node: the adaptive quasi-sliding mode controller of eq. (68) with RBFNN (70)-(72).

Inputs of step t_k (matched by header stamp): ``/rotor_speed`` (the measurement y = x1),
``/wind`` (v_w, which also gives the Region II reference omega_opt = lambda_opt v_w / R of
eq. 24), ``/state_estimate`` (SMO, eq. 25) and ``/disturbance_estimate`` (NFDO, eq. 41);
never ``/truth/*``. The region is the common ``region`` parameter: Region II integrates
T_g,ref = ∫ u_bar with theta_ref = 0, Region III integrates theta_ref = ∫ u_bar with
T_g,ref = 40680.17 N m and holds the rated 1.26 rad/s. Region III gains come from a
parameter file (``config/variants/<variant>/qsmc_region3.yaml``).
"""

import numpy as np

from vswt_common.config import ConfigError
from vswt_common.lockstep import NodeSetup
from vswt_common.parameters import from_parameters
from vswt_common.runner import run_standalone
from vswt_common.state import state_from_message

from .controller_node import ControllerNode
from .qsmc import QsmcController, QsmcParameters


class SlidingNode(ControllerNode):
    """Shared node body of QSMC and SMC: messages in, law step, command out."""

    inputs = ('rotor_speed', 'wind', 'state_estimate', 'disturbance_estimate')
    law_class = None
    settings_class = None

    def __init__(self, setup: NodeSetup, name: str):
        super().__init__(setup, name)
        try:
            settings = from_parameters(self.settings_class, self.params)
            self.law = self.law_class(self.turbine, self.params['region'], settings,
                                      self.period_s)
        except ValueError as exc:       # a combination the schema alone cannot reject
            raise ConfigError(f'{name}: {exc}') from None
        s = settings
        self.get_logger().info(
            f'{name}: region {self.law.region}, lambda {s.lam:g}'
            + (f', lambda_bar {s.lam_bar:g}' if hasattr(s, 'lam_bar') else '')
            + f', switching gain {s.switching_gain:g} ({s.switching}), reaching gain '
            f'{s.reaching_gain:g}, estimator {s.estimator}')

    def compute(self, time_s, inputs):
        """Return ``(pitch_ref_deg, generator_torque_ref)`` for step ``time_s``."""
        d = inputs['disturbance_estimate']
        return self.law.step(time_s, inputs['rotor_speed'].rotor_speed,
                             state_from_message(inputs['state_estimate']),
                             inputs['wind'].wind_speed,
                             np.asarray(d.disturbance, dtype=float))


class QsmcNode(SlidingNode):
    """u_c = ∫ u_bar_c, u_bar_c of eq. (68), on the estimates of SMO and NFDO."""

    law_class = QsmcController
    settings_class = QsmcParameters

    def __init__(self, setup: NodeSetup, name: str = 'qsmc'):
        super().__init__(setup, name)


def main(argv=None):
    """Run the QSMC controller node (console script)."""
    raise SystemExit(run_standalone('vswt-qsmc', 'qsmc', QsmcNode, argv))


if __name__ == '__main__':
    main()
