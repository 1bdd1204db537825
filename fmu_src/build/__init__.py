"""FMU builds: ``rotorbal fmu build`` (harness/rotorbal/commands/fmu.py) dispatches here.

- :mod:`.model_description`: the one FMI 2.0 / 3.0 modelDescription.xml writer (every kind);
- :mod:`.ctable`: the variable table and GUID as a C header for the C front ends;
- :mod:`.record`: model data export, hashes and the build record every FMU carries;
- :mod:`.python`: the pythonfmu FMU (``--kind python``);
- :mod:`.native`: the native FMUs (``--kind native``).

Loaded by file path under a private package name (see ``rotorbal.commands.fmu``), so this
folder never shadows an installed package named ``build``.
"""
