"""Observers of vswt.

Sliding mode observer (eqs 25-39) and nonlinear friction and disturbance observer
(eqs 41-52).
"""
