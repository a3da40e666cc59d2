"""Names of the EME simulation backends (:func:`eme_cosim.fmu.native_sim.simulate`).

A module of its own, without imports, so that the CLI can offer the choice without loading
the C generator and builder behind it.
"""

#: Integration backends of :func:`eme_cosim.fmu.native_sim.simulate`.
BACKENDS = ("auto", "python", "native")
