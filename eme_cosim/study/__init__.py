"""The paper's whole study reproduced on our engine (the ``eme-cosim demo`` job)."""
