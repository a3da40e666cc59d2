"""Changes to an engine's data after it is built: counted, so that copies of it are renewed.

The compiled cycle (:mod:`.compiled_cycle`) holds a copy of the component data (map tables,
design scalars, efficiencies, pressure losses) that it takes when the engine is built, and
the engine keeps its last evaluation for reuse. Code that changes a component or a map of a
live engine (``engine.fan.map.rline_stall = 2.1``, ``engine.burner.efficiency = 0.99``)
would otherwise leave the compiled evaluation on the old data while the Python reference
reads the new, and a reused last evaluation stale.

Every component, map and map grid is :class:`Watched`: once the engine is built
(:func:`watch`), setting any of its attributes adds one to the engine's
:class:`DataVersion`, and the engine renews what it copied before its next evaluation
(:meth:`.turbofan.Turbofan.evaluate`). The grids' axes and coefficient tables are tuples, so
they cannot be changed in place. Module-level gas data (:mod:`.thermo`) are constants and
not watched.

Runtime module: standard library only (vendored into the NCL FMU).
"""


class DataVersion:
    """How many times an engine's watched data changed since it was built."""

    __slots__ = ("n",)

    def __init__(self):
        self.n = 0


class Watched:
    """Mixin: after :func:`watch`, every attribute set counts in the engine's
    :class:`DataVersion` (before, while the object is built and sized, nothing counts)."""

    _data_version = None

    def __setattr__(self, name, value):
        object.__setattr__(self, name, value)
        version = self._data_version
        if version is not None:
            version.n += 1


def watch(objects, version):
    """Make every object of *objects* count its changes in *version*.

    Parameters
    ----------
    objects : iterable of Watched
        The engine's components, maps and grids.
    version : DataVersion
        The engine's counter.
    """
    for obj in objects:
        object.__setattr__(obj, "_data_version", version)
