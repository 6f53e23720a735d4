"""The ``vswt`` subcommands, one module each.

Each has ``register(subparsers)``, which adds its parser and sets ``func`` (taking the parsed
args, returning the exit code); :mod:`vswt_bringup.cli` adds them in a fixed order.
"""
