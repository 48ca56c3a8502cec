"""Test helpers for the agent FMUs: step a real FMU through fmpy's FMU2Slave (fast, no mocks)."""

import functools

import numpy as np
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2LastSuccessfulTime

from hetcov.fmus.build import fmu_path
from hetcov.fmus.cache import unzipped

OUTPUTS = ("x", "y", "heading", "vx", "vy")


@functools.lru_cache(maxsize=None)
def fmu(kind):
    return fmu_path(kind)


@functools.lru_cache(maxsize=None)
def _unpacked(path):
    return read_model_description(str(path)), str(unzipped(path))


class Slave:
    """One Co-Simulation instance; parameters set before initialisation, inputs held over each step."""

    def __init__(self, kind, parameters=None, inputs=None, start_time=0.0, path=None):
        md, unzipdir = _unpacked(path or fmu(kind))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.types = {v.name: v.type for v in md.modelVariables}
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                             modelIdentifier=md.coSimulation.modelIdentifier, instanceName=kind)
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=start_time)
        self.fmu.enterInitializationMode()
        self.set(**(parameters or {}))
        self.set(**(inputs or {}))
        self.fmu.exitInitializationMode()
        self.t = start_time
        self._out = [self.vr[n] for n in OUTPUTS]

    def set(self, **values):
        for name, value in values.items():
            if self.types[name] == "Integer":
                self.fmu.setInteger([self.vr[name]], [int(value)])
            else:
                self.fmu.setReal([self.vr[name]], [float(value)])

    def get(self, *names):
        return np.array(self.fmu.getReal([self.vr[n] for n in names]))

    def outputs(self):
        return np.array(self.fmu.getReal(self._out))

    def step(self, h, **inputs):
        if inputs:
            self.set(**inputs)
        self.fmu.doStep(currentCommunicationPoint=self.t, communicationStepSize=h)
        self.t = self.t + h
        return self.outputs()

    def run(self, h, n, extra=()):
        """n steps of size h from t0; returns times (n+1,) and outputs (n+1, 5 + len(extra))."""
        rows = [np.concatenate([self.outputs(), self.get(*extra)]) if extra else self.outputs()]
        t0 = self.t
        for i in range(n):
            self.fmu.doStep(currentCommunicationPoint=t0 + i * h, communicationStepSize=h)
            out = self.outputs()
            rows.append(np.concatenate([out, self.get(*extra)]) if extra else out)
        self.t = t0 + n * h
        return t0 + h * np.arange(n + 1), np.array(rows)

    def fmu_time(self):
        return self.fmu.getRealStatus(fmi2LastSuccessfulTime)

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()
