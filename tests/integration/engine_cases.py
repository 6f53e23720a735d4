"""The covering cases of the engine-equality tests and their check (a helper module).

The cases cover every built-in law in each of its regions (a full-range law in both),
each control-side wind, both uncertainty settings and the rotor-effective wind of the
turbulent scenario; they are split over two test modules (with and without the observers)
so that the suite's two workers share them.
"""

from helpers import ros_env

from vswt_bringup.engine_check import Case, check_case

#: A covering subset of engine_check.CASES: every law and region, each wind three times or
#: more, uncertainty on and off.
COVERING = [Case('swtc', 2, False, 'true'), Case('pi', 3, True, 'anemometer'),
            Case('qft', 2, True, 'estimator'), Case('qft', 3, False, 'anemometer'),
            Case('smc', 2, False, 'estimator'), Case('smc', 3, True, 'true'),
            Case('qsmc', 2, True, 'estimator'), Case('qsmc', 3, False, 'true'),
            Case('rosco', 2, False, 'anemometer'), Case('rosco', 3, True, 'estimator'),
            Case('openloop', 2, True, 'true'),
            Case('rosco', 3, False, 'anemometer', 'turbulent'),   # rotor-effective wind
            # the full-range laws (region 0): both regions, a switch up and one down
            Case('swtc_pi', 0, False, 'anemometer'), Case('qft_full', 0, True, 'true'),
            Case('smc_full', 0, True, 'anemometer'), Case('qsmc_full', 0, False, 'estimator')]
#: the laws that run with the SMO and the NFDO
OBSERVED = ('smc', 'qsmc', 'openloop', 'smc_full', 'qsmc_full')

HORIZON = 20.0
STEPS = int(HORIZON / 0.01)


def assert_engine_equals_both_graphs(tmp_path, case):
    """Run ``case`` through both graphs and the core engine; assert every value is equal."""
    results = check_case(case, str(tmp_path), HORIZON, ('distributed', 'composed'),
                         env=ros_env())
    # /clock is not an engine topic; /truth/wind, /wind, /rotor_speed, /truth/plant_state,
    # /command and, with the observers, /state_estimate and /disturbance_estimate
    expected = STEPS * (7 if case.controller in OBSERVED else 5)
    for mode, r in results.items():
        assert r['status'] == 'completed' and r['core_status'] == 'completed', (mode, r)
        assert r['mismatches'] == [], (mode, r['mismatches'][:5])
        assert r['messages'] == expected, (mode, r['messages'])
        print(f'{case.name} {mode}: {r["messages"]} messages, {r["values"]} values equal')
