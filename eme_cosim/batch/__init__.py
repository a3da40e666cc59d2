"""Batch co-simulation studies on Dask (``eme-cosim batch``).

- :mod:`.study`: the study file (TOML): FMUs or models, scenarios, parameter axes, metrics,
  outputs; validated on load (every problem listed at once) and expanded into cases.
- :mod:`.scenarios`: the registry of scenario kinds (standard paths, user CSVs).
- :mod:`.case`: what a worker does with one case (cached FMU instances, reset between cases).
- :mod:`.runner`: the schedulers (serial, Dask threads/processes, a ``LocalCluster``, an
  existing scheduler) and the study loop with incremental, resumable results.
- :mod:`.results`: ``cases.parquet`` and its part files; :mod:`.summary`: ``index.html``.

This package may import ``cosim``, ``fmu``, ``eme``, ``engine`` and ``data``; none of them
imports it.
"""
