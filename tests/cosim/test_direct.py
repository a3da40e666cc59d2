"""The direct fmi2 driver (cosim/direct.py) against the harness's lockstep loop: the same
recorded outputs bit for bit, the same refusal message, checks between blocks."""

import pathlib

import numpy as np
import pytest

from eme_cosim.batch.scenarios import case_inputs
from eme_cosim.cosim import direct
from eme_cosim.cosim.runner import StepRejected
from eme_cosim.cosim.sidebyside import (DrivenFmu, communication_grid, input_names,
                                        run_side_by_side)
from eme_cosim.data.paths import standard_path

ROOT = pathlib.Path(__file__).resolve().parents[2]
MODELS = {"ref": ROOT / "models" / "identified" / "ncl_wf_an.json",
          "cand": ROOT / "models" / "identified" / "ncl_nhc_an.json",
          # the paper's normalised interface: inputs normalised with the reference's ranges
          "paper": ROOT / "models" / "presets" / "paper_wf_an.json"}


@pytest.fixture(scope="module")
def natives(tmp_path_factory):
    from eme_cosim.fmu.native_build import build_native_fmu

    folder = tmp_path_factory.mktemp("direct")
    return {name: build_native_fmu(model, folder / f"{name}.fmu", linear_outputs=False).path
            for name, model in MODELS.items()}


def _table(scale=1.0, stop=60.0):
    table = case_inputs(standard_path("path3", dt_s=0.01), 0.01, 7, {"W_f": scale})
    keep = table["time"] <= stop
    return type(table)((c, np.asarray(v)[keep]) for c, v in table.items())


def _direct(paths, table, step_s, check=None):
    """run_grid on fresh instances: ``[DrivenFmu]`` with their records."""
    grid, inputs = communication_grid(table, step_s)
    names = input_names(table)
    driven = []
    try:
        for path in paths:
            driven.append(DrivenFmu(path, names, driven[0] if driven else None,
                                    record_linear=False))
        for d in driven:
            d.initialize(inputs, grid[0], grid[-1])
        direct.run_grid(driven, inputs, grid, step_s, check)
        return [d.result(float(grid[-1] - grid[0])) for d in driven]
    finally:
        for d in driven:
            d.runner.close()


def test_outputs_equal_the_harness_bit_for_bit(natives):
    table = _table()
    paths = [natives["ref"], natives["cand"], natives["paper"]]
    expected = run_side_by_side(paths[0], paths[1:], table, step_s=0.01, record_linear=False)
    runs = _direct(paths, table, 0.01)
    for run, want in zip(runs, [expected.reference, *expected.candidates]):
        assert sorted(run.outputs) == sorted(want.outputs) and len(run.outputs) >= 3
        for name, values in want.outputs.items():
            assert run.outputs[name].tolist() == values.tolist(), (run.name, name)
            assert len(values) == 6001


@pytest.mark.parametrize("order", [("ref", "cand"), ("cand", "ref")])
def test_a_refused_step_is_reported_as_the_harness_reports_it(natives, order):
    # x1.2: path3 reaches W_f 2.74 kg/s at 30 s, beyond both models' range: at one point
    # both refuse, and the first FMU of the loop is the one reported
    table = _table(scale=1.2, stop=40.0)
    paths = [natives[n] for n in order]
    with pytest.raises(StepRejected) as want:
        run_side_by_side(paths[0], paths[1:], table, step_s=0.01, record_linear=False)
    with pytest.raises(StepRejected) as got:
        _direct(paths, table, 0.01)
    assert str(got.value) == str(want.value)
    assert got.value.status == want.value.status and got.value.function == want.value.function
    assert f"fmi2DoStep of {order[0]}.fmu at t=30.0 s" in str(got.value)


def test_check_runs_between_blocks_and_can_stop_the_run(natives):
    seen = []

    class Stop(Exception):
        pass

    def check(k):
        seen.append(k)
        if len(seen) == 3:
            raise Stop

    with pytest.raises(Stop):
        _direct([natives["ref"]], _table(), 0.01, check)
    # the first block is 64 steps; the next ones are as long or (while short) twice as long
    assert seen[0] == direct.FIRST_BLOCK
    blocks = np.diff([0] + seen)
    assert all(b in (a, 2 * a) for a, b in zip(blocks, blocks[1:])), seen


class _InterruptingLog(list):
    """A runner's message list whose first message raises KeyboardInterrupt in the FMI
    logger callback, as Ctrl-C arriving there would (ctypes swallows it)."""

    def append(self, item):
        raise KeyboardInterrupt


def _interrupt_in_logger(runner, on=True):
    """Route *runner*'s messages to an :class:`_InterruptingLog` (*on*) or back to it."""
    from eme_cosim.cosim import runner as runner_module
    runner_module._MESSAGES[runner._environment] = _InterruptingLog() if on else runner.messages


def test_ctrl_c_in_the_logger_callback_stops_run_grid_after_the_block(natives):
    """The refusal at t = 30 s is logged; Ctrl-C inside that logger call would be lost in
    ctypes (StepRejected, or the run going on): run_grid raises KeyboardInterrupt instead."""
    table = _table(scale=1.2, stop=40.0)
    grid, inputs = communication_grid(table, 0.01)
    d = DrivenFmu(natives["ref"], input_names(table), None, record_linear=False)
    try:
        d.initialize(inputs, grid[0], grid[-1])
        _interrupt_in_logger(d.runner)
        with pytest.raises(KeyboardInterrupt):
            direct.run_grid([d], inputs, grid, 0.01)
    finally:
        _interrupt_in_logger(d.runner, on=False)   # closing after the error logs again
        d.runner.close()


def test_ctrl_c_in_the_logger_callback_is_raised_after_the_runner_call(natives):
    """FmuRunner: the refused fmi2DoStep logs an error; Ctrl-C inside that callback is
    raised as KeyboardInterrupt once the call returns (not StepRejected), and the instance
    can still be closed."""
    from eme_cosim.cosim.runner import FmuRunner

    runner = FmuRunner(natives["ref"])
    try:
        runner.initialize({})
        _interrupt_in_logger(runner)
        with pytest.raises(KeyboardInterrupt):
            runner.step(0.0, -0.01)
    finally:
        _interrupt_in_logger(runner, on=False)
        runner.close()
