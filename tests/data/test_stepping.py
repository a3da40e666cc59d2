"""The sub-stepping rule (data/stepping.py): its values, its two forms, and that it is the one copy."""

import math
import pathlib
import re

import numpy as np
import pytest

from eme_cosim.data.stepping import SUBSTEP_SLACK, substep_counts, substeps

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("h, dt_max, n", [
    (0.01, 0.01, 1),                    # exactly dt_max: one step
    (0.1 + 0.2, 0.3, 1),                # rounding an ulp above dt_max: still one
    (0.01 * (1 + 2e-9), 0.01, 2),       # beyond the slack: two
    (0.025, 0.01, 3),
    (1e-6, 0.01, 1),                    # shorter than dt_max: one
    (1.0, 0.01, 100),
])
def test_counts(h, dt_max, n):
    count, step = substeps(h, dt_max)
    assert count == n and isinstance(count, int)
    assert step == h / n
    assert substep_counts(np.array([h]), dt_max)[0] == float(n)


def test_scalar_and_vectorised_forms_agree_bit_for_bit():
    rng = np.random.default_rng(3)
    h = np.concatenate([rng.uniform(1e-4, 0.2, 2000), 0.01 * np.arange(1, 50)])
    counts = substep_counts(h, 0.01)
    assert counts.dtype == float
    assert [substeps(float(v), 0.01)[0] for v in h] == counts.astype(int).tolist()
    # the formula as written in the callers before the rule moved here
    assert [max(1, int(math.ceil(v / 0.01 - 1e-9))) for v in h.tolist()] == \
        counts.astype(int).tolist()
    assert SUBSTEP_SLACK == 1e-9


def test_the_slack_matters():
    assert math.ceil((0.1 + 0.2) / 0.3) == 2     # without it, two steps


def test_huge_counts_stay_float():
    with np.errstate(over="ignore"):     # as the callers, which refuse the total afterwards
        assert substep_counts(np.array([1e300]), 1e-300)[0] == math.inf


def test_no_other_copy_of_the_rule():
    # every integrating module takes the rule from data/stepping.py (docs/CONTRACTS.md,
    # "One source of truth"); a second "ceil(... - 1e-9)" would drift from it
    # (Python and C: the native template takes SUBSTEP_SLACK from native_codegen)
    pattern = re.compile(r"ceil\w*\([^\n]*-\s*1e-0?9")
    hits = []
    for folder in ("eme_cosim", "fmu_src"):
        for path in sorted((ROOT / folder).rglob("*")):
            if (path.suffix in (".py", ".c", ".h", ".in") and path.name != "stepping.py"
                    and pattern.search(path.read_text())):
                hits.append(str(path.relative_to(ROOT)))
    assert hits == []
    assert pattern.search("n_sub = ceiling_int(ratio - 1e-9);")      # the check can fail


def test_native_template_takes_the_slack_from_here():
    from eme_cosim.fmu import native_codegen
    text = (native_codegen.NATIVE_SOURCE_DIR / native_codegen.TEMPLATE_NAME).read_text()
    assert "#define SUBSTEP_SLACK {{SUBSTEP_SLACK}}" in text
    assert "ceiling_int(ratio - SUBSTEP_SLACK)" in text
