"""Shared runtime of the vswt nodes.

Turbine parameters (Table A1), parameter schemas and validation, topic names and QoS, the
lockstep handshake and the node runner.
"""
