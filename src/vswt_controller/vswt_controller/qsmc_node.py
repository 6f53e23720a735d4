"""QSMC node: the adaptive quasi-sliding mode controller of eq. (68) with RBFNN (70)-(72).

Inputs of step t_k (matched by header stamp): ``/rotor_speed`` (the measurement y = x1),
``/wind`` (v_w, which also gives the Region II reference omega_opt = lambda_opt v_w / R of
eq. 24), ``/state_estimate`` (SMO, eq. 25) and ``/disturbance_estimate`` (NFDO, eq. 41);
never ``/truth/*``. The region is the common ``region`` parameter: Region II integrates
T_g,ref = ∫ u_bar with theta_ref = 0, Region III integrates theta_ref = ∫ u_bar with
T_g,ref = 40680.17 N m and holds the rated 1.26 rad/s. Region III gains come from a
parameter file (``config/variants/<variant>/qsmc_region3.yaml``).
"""


from vswt_common.lockstep import NodeSetup
from vswt_common.runner import run_standalone

from .smc_node import SlidingNode
from .steps import QsmcStep


class QsmcNode(SlidingNode):
    """u_c = ∫ u_bar_c, u_bar_c of eq. (68), on the estimates of SMO and NFDO."""

    step_class = QsmcStep

    def __init__(self, setup: NodeSetup, name: str = 'qsmc'):
        super().__init__(setup, name)



def main(argv=None):
    """Run the QSMC controller node (console script)."""
    raise SystemExit(run_standalone('vswt-qsmc', 'qsmc', QsmcNode, argv))


if __name__ == '__main__':
    main()
