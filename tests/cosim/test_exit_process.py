"""exit_process: the normal exit without pythonfmu FMUs; flushed output and the status with
them (then it must skip the C exit handlers, where pythonfmu 0.7 reads freed memory)."""

import subprocess
import sys

SCRIPT = """
import sys
from eme_cosim.cosim import runner
runner._PYTHONFMU["loaded"] = {loaded}
import atexit
atexit.register(lambda: print("python atexit ran"))
print("work done")
sys.stderr.write("to stderr")
runner.exit_process(3)
"""


def _run(loaded):
    return subprocess.run([sys.executable, "-c", SCRIPT.format(loaded=loaded)],
                          capture_output=True, text=True, timeout=60)


def test_without_pythonfmu_it_is_a_normal_exit():
    proc = _run(False)
    assert proc.returncode == 3
    assert proc.stdout.splitlines() == ["work done", "python atexit ran"]


def test_after_pythonfmu_output_is_flushed_and_exit_handlers_are_skipped():
    proc = _run(True)
    assert proc.returncode == 3
    assert proc.stdout.splitlines() == ["work done"]
    assert proc.stderr == "to stderr"


def test_runner_marks_pythonfmu_fmus(tmp_path):
    """Only a pythonfmu FMU (resources/slavemodule.txt) sets the flag."""
    code = ("import sys; from eme_cosim.cosim import runner; "
            "from eme_cosim.fmu.pythonfmu_build import build_eme_fmu; "
            "from eme_cosim.data.locations import models_dir; "
            f"r = build_eme_fmu(models_dir() / 'presets' / 'paper_wf_an.json', r'{tmp_path}/p.fmu'); "
            "before = runner._PYTHONFMU['loaded']; "
            "fmu = runner.FmuRunner(r.path); fmu.close(); "
            "print(before, runner._PYTHONFMU['loaded']); runner.exit_process(0)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["False", "True"]
