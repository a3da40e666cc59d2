"""Fixtures of the batch tests: two native EME FMUs (built once per session, ~1 s each) and
a writer of small study files around them."""

import pathlib
import textwrap

import pytest

from .studies import SMALL

REPO_ROOT = pathlib.Path(__file__).resolve().parents[2]
IDENTIFIED = REPO_ROOT / "models" / "identified"


@pytest.fixture(scope="session")
def native_fmus(tmp_path_factory):
    """``{"ref": path, "cand": path}``: native FMUs of the two identified models."""
    from eme_cosim.fmu.native_build import build_native_fmu

    folder = tmp_path_factory.mktemp("batch_fmus")
    out = {}
    for name, model in (("ref", "ncl_wf_an"), ("cand", "ncl_nhc_an")):
        out[name] = build_native_fmu(IDENTIFIED / f"{model}.json", folder / f"{name}.fmu",
                                     linear_outputs=False).path
    return out




@pytest.fixture
def write_study(tmp_path, native_fmus):
    """``write_study(**overrides) -> path`` of a small study (2 scenarios x 2 x len(scales)
    x 2 cases; ``scales`` containing 1.5 gives failing cases: W_f beyond the models' range)."""

    def write(name="study.toml", text=None, stop=10.0, scales="[1.0, 1.01]", timeout=120,
              **fields):
        body = text if text is not None else SMALL.format(
            ref=native_fmus["ref"], cand=native_fmus["cand"], stop=stop, scales=scales,
            timeout=timeout)
        path = tmp_path / name
        path.write_text(textwrap.dedent(body))
        return path

    return write
