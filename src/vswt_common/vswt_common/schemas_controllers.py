"""Which observers each controller needs (see :mod:`.schemas` for the parameters)."""

#: Observers a controller needs in the graph; the launcher adds them when a scenario
#: does not name them.
REQUIRED_OBSERVERS = {'qsmc': ('smo', 'nfdo'), 'smc': ('smo', 'nfdo'),
                      'qsmc_full': ('smo', 'nfdo'), 'smc_full': ('smo', 'nfdo')}
