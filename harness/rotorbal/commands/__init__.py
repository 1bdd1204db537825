"""Subcommands of the ``rotorbal`` command line, one module each (see :mod:`rotorbal.cli`)."""
