"""rotorbal: harness, balancing solver and command line around the ``rotorfe`` FE core."""

__version__ = "0.1.0"
