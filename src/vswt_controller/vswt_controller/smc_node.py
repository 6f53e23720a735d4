"""SMC node: the sliding mode controller of eq. (63), and the node base of both sliding laws.

Same inputs as the QSMC node (``/rotor_speed``, ``/wind``, ``/state_estimate``,
``/disturbance_estimate``; never ``/truth/*``) and the same region handling; the command
is u_c of eq. (63) itself (no integrator). Region III gains come from a parameter file
(``config/variants/<variant>/smc_region3.yaml``).

:class:`SlidingNode` is the node body QSMC (:mod:`.qsmc_node`) and SMC share, beside
:class:`.smc.SlidingBase`, the law base they share.
"""

import numpy as np

from vswt_common.config import ConfigError
from vswt_common.lockstep import NodeSetup
from vswt_common.parameters import from_parameters
from vswt_common.runner import run_standalone
from vswt_common.state import state_from_message

from .controller_node import ControllerNode
from .smc import SmcController, SmcParameters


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


class SmcNode(SlidingNode):
    """u_c of eq. (63) on the estimates of SMO and NFDO."""

    law_class = SmcController
    settings_class = SmcParameters

    def __init__(self, setup: NodeSetup, name: str = 'smc'):
        super().__init__(setup, name)


def main(argv=None):
    """Run the SMC controller node (console script)."""
    raise SystemExit(run_standalone('vswt-smc', 'smc', SmcNode, argv))


if __name__ == '__main__':
    main()
