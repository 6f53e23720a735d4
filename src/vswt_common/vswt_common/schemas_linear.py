"""Declared parameters of the linear controllers (PI eq. 85, QFT eq. 86)."""

from .config import Param  # noqa: F401

#: node name -> list of Param ('pi', 'qft')
LINEAR_SCHEMAS: dict = {}
