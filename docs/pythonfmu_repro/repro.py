"""pythonfmu 0.7: fmi2Instantiate with a resource location pythonfmu cannot read (segfaults).

Usage: python repro.py Minimal.fmu LOCATION, LOCATION "extracted" (the file URI of the
extracted resources folder: works) or any other URI, e.g. file:///nonexistent/resources.
"""
import pathlib, sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, defaultCallbacks, fmi2CoSimulation

fmu_path, location = sys.argv[1], sys.argv[2]
md = read_model_description(fmu_path)
fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(fmu_path),
                modelIdentifier=md.coSimulation.modelIdentifier, instanceName="m")
if location == "extracted":
    location = pathlib.Path(fmu.unzipDirectory, "resources").as_uri()
print("location", location, flush=True)
c = fmu.fmi2Instantiate(b"m", fmi2CoSimulation, md.guid.encode(), location.encode(),
                        defaultCallbacks, 0, 0)
print("instantiate returned", c, flush=True)
