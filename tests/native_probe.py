"""The plain fmpy script of the binary's exit test (run as ``python native_probe.py FMU``).

Instantiate, free, instantiate again, initialise, 200 steps, terminate, free, exit: the
sequence that made pythonfmu 0.7.0's binary abort at process exit.  Prints the last outputs.
"""
import sys

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

path = sys.argv[1]
md = read_model_description(path)
folder = extract(path)
kwargs = dict(guid=md.guid, unzipDirectory=folder, modelIdentifier=md.coSimulation.modelIdentifier,
              instanceName="probe")
outputs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
fmu = FMU2Slave(**kwargs)
fmu.instantiate()
fmu.freeInstance()
fmu = FMU2Slave(**kwargs)
fmu.instantiate()
fmu.setupExperiment(startTime=0.0)
fmu.enterInitializationMode()
fmu.exitInitializationMode()
for k in range(200):
    fmu.doStep(currentCommunicationPoint=k * 1e-3, communicationStepSize=1e-3)
values = fmu.getReal(outputs)
fmu.terminate()
fmu.freeInstance()
print(repr(values[:3]))
