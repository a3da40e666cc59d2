"""A pythonfmu slave whose fmi2DoStep never returns (from t = 0.2 s, when W_f > 2): the
hung FMU call of the hard-timeout test (tests/batch/test_host.py)."""

import time
from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class HangFmu(Fmi2Slave):
    description = "hangs inside fmi2DoStep from t = 0.2 s when W_f > 2"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.W_f = 1.8
        self.A_n = 0.28
        self.y = 0.0
        self.register_variable(Real("W_f", causality=Fmi2Causality.input))
        self.register_variable(Real("A_n", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        if current_time >= 0.2 and self.W_f > 2.0:
            time.sleep(3600)
        self.y = self.W_f + self.A_n
        return True
