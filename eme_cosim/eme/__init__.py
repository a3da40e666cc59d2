"""MIMO equilibrium-manifold-expansion (EME) models: runtime and identification.

Runtime (numpy only, vendored into FMUs): :mod:`.structure`, :mod:`.polynomial`,
:mod:`.model` (:class:`.model.EMEModel`), :mod:`.completion`, :mod:`.integrate`,
:mod:`.model_file`, :mod:`.metrics`, :mod:`.show`. Identification (may use scipy):
:mod:`.derivatives`, :mod:`.manifold_fit`, :mod:`.dynamic_fit`, :mod:`.stability`,
:mod:`.identify`. This package file imports nothing so that a vendored copy stays light.
"""
