"""The plain fmpy script of the FMI 3.0 binary's exit test (``python native_probe3.py FMU``).

Instantiate, free, instantiate again, initialise, 200 steps, terminate, free, exit.  Prints the
last outputs.
"""
import sys

from fmpy import extract, read_model_description
from fmpy.fmi3 import FMU3Slave

path = sys.argv[1]
md = read_model_description(path)
folder = extract(path)
kwargs = dict(guid=md.instantiationToken, unzipDirectory=folder,
              modelIdentifier=md.coSimulation.modelIdentifier, instanceName="probe")
outputs = [v for v in md.modelVariables if v.causality == "output"]
size = sum(int(v.dimensions[0].start) if v.dimensions else 1 for v in outputs)
fmu = FMU3Slave(**kwargs)
fmu.instantiate()
fmu.freeInstance()
fmu = FMU3Slave(**kwargs)
fmu.instantiate()
fmu.enterInitializationMode(startTime=0.0)
fmu.exitInitializationMode()
for k in range(200):
    fmu.doStep(currentCommunicationPoint=k * 1e-3, communicationStepSize=1e-3)
values = fmu.getFloat64([v.valueReference for v in outputs], nValues=size)
fmu.terminate()
fmu.freeInstance()
print(repr(values[:3]))
