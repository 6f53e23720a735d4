"""Declared parameters of the sliding-mode controllers (QSMC eq. 68, SMC eq. 63)."""

from .config import Param  # noqa: F401

#: node name -> list of Param ('qsmc', 'smc')
SLIDING_SCHEMAS: dict = {}
