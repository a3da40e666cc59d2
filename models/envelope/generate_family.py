"""Generate the envelope models (run from the repository root; about 1 min CPU).

``python models/envelope/generate_family.py`` writes, beside this script:

- ``ncl_nhc_an_corrected.json``: the corrected SLS EME (format 3): the NCL at sea-level static
  (steady 10 x 10 grid, path12), identified in corrected variables, alpha = n_HC, A_n (what
  ``eme-cosim ncl steady``, ``ncl simulate`` and ``identify --corrected --alpha n_HC,A_n`` give);
- ``ncl_nhc_an_family.json``: the envelope family (:mod:`eme_cosim.eme.family`): the same
  identification, with manifold order 6 (:data:`eme_cosim.study.family.FAMILY_EM_ORDER`), at
  every point of the grid T_s = 200, 216.65, 250.48, 284.32, 318.15 K x
  Ma = 0, 0.267, 0.533, 0.8 (:data:`eme_cosim.study.family.FAMILY_T_S_K`, ``FAMILY_MA``),
  with the corrected SLS data's normalisation shared by all 20 members, each identified on the
  steady grid and the standard paths path12 (weight 3), pathnew and pathnew2
  (:data:`eme_cosim.study.family.FAMILY_PATHS`, ``FAMILY_PATH_WEIGHTS``; the 200 K, Ma 0
  corner on path1 and path2 instead of path12, ``FAMILY_MEMBER_PATHS``; path3 is left for
  validation).

Provenance (in both files): the generator, and the SHA-256 of every input that defines the
result (:data:`INPUTS`: the engine definition and maps, this script, the study and correction
code); ``tests/eme/test_family.py`` recomputes the digest (a stale file fails) and, marked
slow, re-identifies one member and compares it with the committed one.
"""

import hashlib
import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from eme_cosim.engine import load_turbofan  # noqa: E402
from eme_cosim.engine.ambient import SLS  # noqa: E402
from eme_cosim.study import family as F  # noqa: E402

HERE = pathlib.Path(__file__).resolve().parent
#: Files whose content defines the envelope models (relative to the repository root).
INPUTS = ("models/engine/turbofan.json", "models/engine/turbofan_scaling.json",
          "models/maps/FanMap.json", "models/maps/HPCMap.json", "models/maps/HPTMap.json",
          "models/maps/LPTMap.json", "models/envelope/generate_family.py",
          "eme_cosim/study/family.py", "eme_cosim/eme/corrected.py", "eme_cosim/eme/identify.py",
          "eme_cosim/data/flight.py", "eme_cosim/data/stepping.py", "eme_cosim/data/paths.py")


def inputs_digest(root=ROOT):
    """SHA-256 over :data:`INPUTS` (name and content of each, in order)."""
    digest = hashlib.sha256()
    for name in INPUTS:
        digest.update(name.encode() + b"\0" + (pathlib.Path(root) / name).read_bytes() + b"\0")
    return digest.hexdigest()


def provenance():
    """The provenance record of both files."""
    return {"generator": "models/envelope/generate_family.py", "inputs": list(INPUTS),
            "inputs_sha256": inputs_digest()}


def main():
    """Identify and write both model files."""
    engine = load_turbofan()
    family = F.build_family(engine, progress=print)
    # the members' shared normalisation is the corrected SLS data's (sls_scaling)
    sls = F.identify_at(engine, SLS, scaling=family.template.scaling,
                        name="ncl_nhc_an_corrected")
    sls.provenance.update(provenance())
    sls.save(HERE / "ncl_nhc_an_corrected.json")
    family.provenance = provenance() | {
        "grid": "T_s x Ma, bilinear", "members": len(family.members), "alpha": list(F.ALPHA),
        "em_order": F.FAMILY_EM_ORDER, "paths": list(F.FAMILY_PATHS),
        "path_weights": list(F.FAMILY_PATH_WEIGHTS),
        "member_paths": [{"T_s": t, "Ma": m, "paths": list(p), "path_weights": list(w)}
                         for (t, m), (p, w) in F.FAMILY_MEMBER_PATHS.items()]}
    family.save(HERE / "ncl_nhc_an_family.json")


if __name__ == "__main__":
    main()
