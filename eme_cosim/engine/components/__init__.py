"""Engine component library: one component per module, scalar code, SI units.

Every component has a design (sizing) step that fixes its map scalars or areas from a design
point, and an off-design ``run`` that maps inlet :class:`~..station.Station` (plus speed,
R-line, pressure ratio ... as the solver supplies them) to outlet stations and powers.
"""

from .combustor import Combustor
from .compressor import Compressor
from .duct import Duct
from .inlet import Inlet
from .mixer import Mixer
from .nozzle import Nozzle
from .shaft import Shaft
from .turbine import Turbine

__all__ = ["Combustor", "Compressor", "Duct", "Inlet", "Mixer", "Nozzle", "Shaft", "Turbine"]
