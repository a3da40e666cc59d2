"""Closed-loop control on the EME: controller file, reference control law, design, scenarios.

- :mod:`.controller_file`: the JSON controller file (validated on load, every problem listed);
- :mod:`.law`: the reference implementation of the discrete control law (the controller FMU's
  generated C is tested equal to it);
- :mod:`.design`: gain-scheduled LQI (or decoupled PI) from the EME's completed linear models
  with python-control, and the fixed-gain and NCL-oracle baselines;
- :mod:`.scenarios`: the named closed-loop scenarios; :mod:`.metrics`: their metrics.
"""
