"""eme-cosim: control-oriented EME modelling of a MIMO turbofan with FMI 2.0 co-simulation.

This top-level module is deliberately import-light (no numpy, no submodules): the FMU
builders vendor ``eme_cosim.errors`` and the runtime subpackages into FMU resources, and
those copies must import without the rest of the package.
"""

#: The package version: the one source (pyproject.toml reads this constant at build time).
__version__ = "0.1.0"
