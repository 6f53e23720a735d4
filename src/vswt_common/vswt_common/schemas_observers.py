"""Declared parameters of the observer nodes (see :mod:`.schemas`)."""

from .config import Param  # noqa: F401

#: node name -> list of Param (smo, nfdo)
OBSERVER_SCHEMAS: dict = {}
