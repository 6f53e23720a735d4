"""Controllers of vswt, one node each on the same topics.

SWTC (eq. 84) and, with the controller set, SMC, QSMC, PI and QFT.
"""
