"""Run several FMUs at once in a Python that cannot import eme_cosim.

Started by test_self_contained.py as ``python -I -S isolated_child.py JOB.json``: ``-I`` drops
the script folder, the working directory and PYTHON* variables from ``sys.path``, ``-S``
skips ``site`` so the editable install's path hook never runs. The job file names the
site-packages folders to add (numpy, scipy, fmpy live there), the FMUs with their inputs,
and the output file. Only fmpy's low-level API is used, nothing of eme-cosim.
"""

import json
import os
import sys


def main(job_path):
    with open(job_path) as handle:
        job = json.load(handle)
    sys.path.extend(job["site_packages"])
    result = {"eme_cosim_importable": True}
    try:
        import eme_cosim  # noqa: F401
    except ImportError:
        result["eme_cosim_importable"] = False
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    instances = []
    for spec in job["fmus"]:
        md = read_model_description(spec["path"])
        vr = {v.name: v.valueReference for v in md.modelVariables}
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(spec["path"]),
                        modelIdentifier=md.coSimulation.modelIdentifier,
                        instanceName=spec["name"])
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        in_refs = [vr[n] for n in spec["inputs"]]
        fmu.setReal(in_refs, [spec["inputs"][n][0] for n in spec["inputs"]])
        fmu.exitInitializationMode()
        instances.append((spec, fmu, in_refs, [vr[n] for n in spec["outputs"]], []))
    times = job["time"]
    for k in range(len(times)):
        for spec, fmu, in_refs, out_refs, rows in instances:
            fmu.setReal(in_refs, [spec["inputs"][n][k] for n in spec["inputs"]])
            rows.append(list(fmu.getReal(out_refs)))
            if k + 1 < len(times):
                fmu.doStep(times[k], times[k + 1] - times[k])
    result["outputs"] = {spec["name"]: rows for spec, _, _, _, rows in instances}
    result["modules"] = sorted(m for m in sys.modules if m.startswith(("emecosim_", "eme_slave",
                                                                       "ncl_slave")))
    for _, fmu, _, _, _ in instances:
        fmu.terminate()
        fmu.freeInstance()
    with open(job["out"], "w") as handle:
        json.dump(result, handle)


if __name__ == "__main__":
    main(sys.argv[1])
    # pythonfmu 0.7's exit-time destructor reads freed memory (see
    # eme_cosim.cosim.runner.exit_process, not importable here): skip the C exit handlers
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)
