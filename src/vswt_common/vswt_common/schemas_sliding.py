"""Declared parameters of the sliding-mode controllers (QSMC eq. 68, SMC eq. 63).

Defaults are the paper's Region II values ("Robust observer based adaptive controller"
part of its simulation section); Region III values come from a parameter file
(``config/variants/<variant>/<node>_region3.yaml``). The choices the paper leaves open
(RBF centres and widths, how the RBFNN estimates combine with the model, how sgn is
sampled, the reference derivatives) are parameters too; see docs/controllers_sliding.md.
"""

from .config import Param

_ESTIMATORS = ('model_rbfnn', 'model', 'rbfnn')


def _common(surface: str, surface_units: str, networks: str) -> list:
    """Parameters SMC and QSMC share (``surface`` = the switched variable)."""
    params = [
        Param('lambda', 'float', 50.0, 'lambda of the sliding surface S = e\'\' + 2 lambda e\' '
              '+ lambda^2 e, eq. (59) (paper: 50 in Region II, 80 in Region III)', '1/s',
              minimum=0.0, exclusive_minimum=True),
        Param('switching', 'str', 'sign', f'realisation of sgn({surface}): "sign" sampled at '
              f'the control instants and held over the period, "saturation" = '
              f'sat({surface} / boundary_layer)', choices=('sign', 'saturation')),
        Param('boundary_layer', 'float', 1.0, f'width of sat({surface} / boundary_layer) '
              f'when switching = "saturation"', surface_units, minimum=0.0,
              exclusive_minimum=True),
        Param('reaching_gain', 'float', 0.0, f'k of a proportional reaching term -k '
              f'{surface} added to the switching term (0 = the paper: {surface} reaches 0 '
              f'only at the constant rate of the switching gain)', '1/s', minimum=0.0),
        Param('estimator', 'str', 'model_rbfnn', 'how the Upsilon estimates are formed: '
              '"model_rbfnn" = normal form of the state estimate + RBFNN correction, '
              '"model" = normal form only, "rbfnn" = RBFNN only, eq. (71) literally',
              choices=_ESTIMATORS),
        Param('use_disturbance_estimate', 'bool', True, 'add the NFDO estimate of T_Fd '
              '(eq. 41) to the vector field the normal form is computed from'),
        Param('wind_rate_terms', 'bool', True, 'include the time derivatives of the wind '
              '(from its samples) in Z3, b_bar and Upsilon_c; false = the Lie derivatives of '
              'eq. (53), with v_w held constant as the paper derives them'),
        Param('rbfnn.rho', 'float', 0.1, 'damping coefficient rho of the adaptation law (72)',
              minimum=0.0),
        Param('rbfnn.width', 'float', 1.0, 'RBF width factor: psi = width sqrt(number of '
              'inputs), inputs scaled to their nominal ranges (eq. 21)', minimum=0.0,
              exclusive_minimum=True),
        Param('rbfnn.layout', 'str', 'diagonal', 'where the RBF centres sit: "diagonal" = '
              'evenly along the diagonal of the scaled input box, "random" = uniform in it',
              choices=('diagonal', 'random')),
        Param('rbfnn.seed', 'int', 0, 'seed of the initial weights (and random centres)',
              minimum=0),
        Param('rbfnn.initial_weights', 'float_list', [0.1, 0.2], 'each initial weight is '
              'drawn from these values with equal probability (paper: "randomly 0.1 or 0.2")'),
        Param('rbfnn.authority', 'float', 0.5, 'largest total RBFNN correction of the '
              f'sliding dynamics (weights at the bound of (72)) as a fraction of the switching '
              f'gain, shared equally by the {len(networks)} networks; sets their output scales '
              '(not used by estimator = "rbfnn")', minimum=0.0),
        Param('reference.window', 'float', 0.5, 'window of the least-squares polynomial fit '
              'that gives the derivatives of the sampled reference', 's', minimum=0.0,
              exclusive_minimum=True),
        Param('reference.degree', 'int', 4, 'degree of that polynomial fit', minimum=1,
              maximum=6),
        Param('gain_floor', 'float', 1e-9, 'smallest |Upsilon_a| the law divides by (its '
              'sign kept): a numerical guard', minimum=0.0, exclusive_minimum=True),
    ]
    names = {'a': ('RBFNN-1 (Upsilon_a)', 5), 'b': ('RBFNN-2 (Upsilon_b)', 10),
             'c': ('RBFNN-3 (Upsilon_c)', 11)}
    for which in networks:
        label, size = names[which]
        params.append(Param(f'rbfnn.eta_{which}', 'float', 0.001, f'learning rate of {label} '
                            f'in eq. (72) (paper: 0.001)', minimum=0.0))
        params.append(Param(f'rbfnn.neurons_{which}', 'int', size, f'neurons of {label} '
                            f'(paper: {size})', minimum=1, maximum=1000))
    return params


QSMC = _common('S_bar', 'rad/s^4', 'abc') + [
    Param('lambda_bar', 'float', 50.0, 'lambda_bar of S_bar = S\' + lambda_bar S, eq. (65) '
          '(paper: 50 in Region II, 75 in Region III)', '1/s', minimum=0.0,
          exclusive_minimum=True),
    Param('switching_gain', 'float', 15.0, 'K_bar_r of u_bar_r = -K_bar_r sgn(S_bar), eq. (68) '
          '(paper: 15 in Region II, 81 in Region III)', 'rad/s^5', minimum=0.0,
          exclusive_minimum=True),
]

SMC = _common('S', 'rad/s^3', 'ab') + [
    Param('switching_gain', 'float', 15.0, 'K_r of u_r = -K_r sgn(S), eq. (63); the paper '
          'gives none for SMC: the QSMC value of the region (15 in Region II, 81 in III)',
          'rad/s^4', minimum=0.0, exclusive_minimum=True),
]

#: node name -> list of Param ('qsmc', 'smc')
SLIDING_SCHEMAS: dict = {'qsmc': QSMC, 'smc': SMC}
