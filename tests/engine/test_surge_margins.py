"""pyCycle's stall margins (SMN, SMW on the unscaled map) next to our scaled-map SM."""

import math

import pytest

from eme_cosim.engine import load_turbofan


@pytest.fixture(scope="module")
def point():
    engine = load_turbofan()
    return engine, engine.steady_state(2.0, 0.29)


def test_smn_and_smw_by_hand(point):
    engine, op = point
    margins = engine.pycycle_margins(op)
    for comp, st_in, st_out, n in ((engine.fan, "2", "13", "n_LC"), (engine.hpc, "25", "3", "n_HC")):
        a, b = op.stations[st_in], op.stations[st_out]
        sq = math.sqrt(a.Tt / 288.15)
        nc_map = op[n] / sq / comp.s_nc
        wc_map = b.W * sq / (a.Pt / 101325.0) / comp.s_wc
        pr_map = 1.0 + (b.Pt / a.Pt - 1.0) / comp.s_pr
        (wc_s, _, pr_s), _ = comp.map.grid(nc_map, comp.map.rline_stall)
        got = margins["fan" if comp is engine.fan else "HPC"]
        assert got["SMN"] == pytest.approx(((wc_map / wc_s) / (pr_map / pr_s) - 1) * 100, rel=1e-12)
        # SMW: the stall line's PR at the point's corrected flow (found by bisection over
        # the map speed): a stall point with exactly that flow and that PR exists
        pr_w = pr_map * (1.0 + got["SMW"] / 100.0)
        grid = comp.map.grid
        lo, hi = grid.x[0], grid.x[-1]
        for _ in range(100):
            mid = 0.5 * (lo + hi)
            if grid(mid, comp.map.rline_stall)[0][0] < wc_map:
                lo = mid
            else:
                hi = mid
        (wc_w, _, pr_found), _ = grid(0.5 * (lo + hi), comp.map.rline_stall)
        assert wc_w == pytest.approx(wc_map, rel=1e-9)
        assert pr_found == pytest.approx(pr_w, rel=1e-9)
        assert got["SMW"] > 0.0


def test_our_sm_is_the_scaled_map_form(point):
    """Ours applies the same SMN formula to the scaled map (PR scalar on PR - 1): it differs
    from pyCycle's unscaled SMN (fan 55.9 vs 50.3 % here)."""
    engine, op = point
    margins = engine.pycycle_margins(op)
    assert op["SM_fan"] - margins["fan"]["SMN"] > 3.0
    assert abs(op["SM_HPC"] - margins["HPC"]["SMN"]) > 1.0
