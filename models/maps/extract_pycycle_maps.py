"""Regenerate the committed map data files (``*.json`` here) from the om-pycycle package.

Run once, with the ``maps`` extra installed (``pip install -e .[maps]``)::

    python models/maps/extract_pycycle_maps.py

Each pyCycle map module (``pycycle/maps/<name>.py``, Apache-2.0, NASA/NPSS origin) holds
numpy arrays on a regular grid. We keep one slice of the ``alphaMap`` axis (the design
value: alpha = 0 for compressors, 1 for turbines), write the numbers as plain JSON with the
map's design-point defaults and units, and never import pyCycle at run time.
"""

import importlib
import json
import pathlib
import sys

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent

#: (module, attribute, kind) of the maps the engine library uses.
MAPS = (
    ("Fan_map", "FanMap", "compressor"),
    ("HPC_map", "HPCMap", "compressor"),
    ("LPC_map", "LPCMap", "compressor"),
    ("axi5", "AXI5", "compressor"),
    ("HPT_map", "HPTMap", "turbine"),
    ("LPT_map", "LPTMap", "turbine"),
    ("lpt2269", "LPT2269", "turbine"),
)


def _slice(data, alpha_values, alpha):
    index = int(np.flatnonzero(np.isclose(alpha_values, alpha))[0])
    return np.asarray(data)[index].tolist()


def extract(module_name, attr, kind):
    """Return the JSON-ready dict of one pyCycle map."""
    mod = importlib.import_module(f"pycycle.maps.{module_name}")
    m = getattr(mod, attr)
    alpha = float(m.defaults["alphaMap"])
    out = {"name": attr, "kind": kind, "source_module": f"pycycle/maps/{module_name}.py",
           "alpha_slice": alpha, "defaults": {k: float(v) for k, v in m.defaults.items()}}
    if kind == "compressor":
        out.update(
            Nc=np.asarray(m.NcMap, dtype=float).tolist(),
            Rline=np.asarray(m.RlineMap, dtype=float).tolist(),
            Wc=_slice(m.WcMap, m.alphaMap, alpha),
            eff=_slice(m.effMap, m.alphaMap, alpha),
            PR=_slice(m.PRmap, m.alphaMap, alpha),
            RlineStall=float(m.RlineStall),
            units={"Nc": "fraction of map design speed", "Wc": "lbm/s", "eff": "1", "PR": "1"},
        )
    else:
        out.update(
            Np=np.asarray(m.NpMap, dtype=float).tolist(),
            PR=np.asarray(m.PRmap, dtype=float).tolist(),
            Wp=_slice(m.WpMap, m.alphaMap, alpha),
            eff=_slice(m.effMap, m.alphaMap, alpha),
            units={"Np": "percent of map design speed", "Wp": "lbm/s (pyCycle units)",
                   "eff": "1", "PR": "1"},
        )
    return out


def main():
    """Write every map of :data:`MAPS` to ``<name>.json`` beside this script."""
    import pycycle  # noqa: F401  (fails clearly when the maps extra is missing)
    from importlib.metadata import version
    pkg_version = version("om-pycycle")
    for module_name, attr, kind in MAPS:
        data = extract(module_name, attr, kind)
        data["package"] = f"om-pycycle {pkg_version}"
        data["license"] = "Apache-2.0"
        (HERE / f"{attr}.json").write_text(json.dumps(data, indent=1) + "\n")
        sys.stderr.write(f"wrote {attr}.json\n")


if __name__ == "__main__":
    main()
