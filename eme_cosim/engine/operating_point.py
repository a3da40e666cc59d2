"""Result of one converged engine match: outputs, inputs, stations and solver facts."""


class OperatingPoint:
    """A converged operating point (steady or a transient instant).

    Index it by output name (``op["n_HC"]``); the other facts are attributes.

    Parameters
    ----------
    values : dict
        Output name -> value in physical units.
    inputs : dict
        ``{"W_f": kg/s, "A_n": m²}``.
    info : dict
        The full evaluation's info (its ``stations`` become :attr:`stations`).
    residuals : list of float
        Final normalised residuals.
    iterations : int
        Solver iterations of the last solve.
    derivatives : tuple of float
        (dn_HC/dt, dn_LC/dt) [rpm/s].
    steady : bool
        Whether this is a steady state.
    net_power_W : tuple of float
        Net HP and LP shaft powers [W].

    Attributes
    ----------
    values : dict
        Output name -> value in physical units (see ``Turbofan.UNITS``).
    inputs : dict
        ``{"W_f": kg/s, "A_n": m²}``.
    stations : dict
        Station number (str, ARP755) -> :class:`~.station.Station`.
    info : dict
        Component powers [W], bypass ratio, turbine PRs, mixer Mach numbers, off-map flags.
    residuals : list of float
        Final normalised residuals (all below the solver tolerance).
    iterations : int
        Solver iterations of the last solve.
    derivatives : tuple of float
        (dn_HC/dt, dn_LC/dt) [rpm/s]; ~0 at a steady state.
    steady : bool
    net_power_W : tuple of float
        Net HP and LP shaft powers [W].
    unknowns : tuple of float
        Solver unknowns (normalised) -- a warm start for the next solve.
    """

    def __init__(self, values, inputs, info, residuals, iterations, derivatives, steady,
                 net_power_W):
        self.values = dict(values)
        self.inputs = dict(inputs)
        self.info = info
        self.stations = info["stations"]
        self.residuals = list(residuals)
        self.iterations = iterations
        self.derivatives = tuple(derivatives)
        self.steady = steady
        self.net_power_W = tuple(net_power_W)
        self.unknowns = ()

    def __getitem__(self, name):
        if name in self.values:
            return self.values[name]
        if name in self.inputs:
            return self.inputs[name]
        raise KeyError(f"{name!r}; expected one of {', '.join(list(self.values) + list(self.inputs))}")

    def __contains__(self, name):
        return name in self.values or name in self.inputs

    def as_dict(self):
        """Inputs and outputs as one flat dict (physical units)."""
        return {**self.inputs, **self.values}

    def __repr__(self):
        body = ", ".join(f"{k}={v:.6g}" for k, v in self.as_dict().items())
        return f"OperatingPoint({body})"
