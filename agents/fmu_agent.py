"""One agent FMU instance behind the SPEC section 3 contract, stepped through fmpy."""

import ctypes
import shutil
import tempfile
import threading
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2Real, fmi2ValueReference

from orchestrator.errors import HetcovError

INPUTS = ("x_ref", "y_ref", "mass")
OUTPUTS = ("x", "y", "heading", "vx", "vy")

_unzipped: dict = {}
_unzip_lock = threading.Lock()


def _unzip(fmu_path):
    """Extract each FMU once per process; instances share the directory (and the loaded library)."""
    key = str(Path(fmu_path).resolve())
    with _unzip_lock:
        if key not in _unzipped:
            _unzipped[key] = (extract(key, unzipdir=tempfile.mkdtemp(prefix="hetcov-fmu-")),
                              read_model_description(key))
        return _unzipped[key]


def cleanup_unzipped():
    with _unzip_lock:
        for directory, _ in _unzipped.values():
            shutil.rmtree(directory, ignore_errors=True)
        _unzipped.clear()


class FmuAgent:
    """An FMI 2.0 co-simulation FMU exposing the contract variables under their own names."""

    def __init__(self, fmu_path, name, parameters, start_time=0.0, mapping=None):
        if mapping:
            raise HetcovError(f"agent {name}: variable mappings need the external-FMU adapter")
        self.name = name
        self.path = Path(fmu_path)
        self.time = float(start_time)
        unzipdir, md = _unzip(self.path)
        self.model_description = md
        self._variables = {v.name: v for v in md.modelVariables}
        missing = [n for n in INPUTS + OUTPUTS if n not in self._variables]
        if missing:
            raise HetcovError(f"{self.path.name}: lacks contract variables {', '.join(missing)}")
        self._fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                              modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        self._in_vr = (fmi2ValueReference * 3)(*[self._variables[n].valueReference for n in INPUTS])
        self._out_vr = (fmi2ValueReference * 5)(*[self._variables[n].valueReference for n in OUTPUTS])
        self._in_val = (fmi2Real * 3)()
        self._out_val = (fmi2Real * 5)()
        self._out = np.frombuffer(self._out_val, dtype=np.float64)
        self._parameters = dict(parameters)
        self._instantiated = False

    def initialize(self):
        fmu = self._fmu
        fmu.instantiate()
        self._instantiated = True
        fmu.setupExperiment(startTime=self.time)
        fmu.enterInitializationMode()
        for name, value in self._parameters.items():
            var = self._variables.get(name)
            if var is None:
                raise HetcovError(f"{self.path.name}: has no parameter '{name}'")
            if var.type == "Real":
                fmu.setReal([var.valueReference], [float(value)])
            elif var.type in ("Integer", "Enumeration"):
                fmu.setInteger([var.valueReference], [int(value)])
            elif var.type == "Boolean":
                fmu.setBoolean([var.valueReference], [bool(value)])
            else:
                fmu.setString([var.valueReference], [str(value)])
        fmu.exitInitializationMode()
        return self.outputs()

    def outputs(self):
        self._fmu.fmi2GetReal(self._fmu.component, self._out_vr, 5, self._out_val)
        return self._out.copy()

    def step(self, t, h, x_ref, y_ref, mass):
        fmu = self._fmu
        vals = self._in_val
        vals[0], vals[1], vals[2] = x_ref, y_ref, mass
        fmu.fmi2SetReal(fmu.component, self._in_vr, 3, vals)
        fmu.fmi2DoStep(fmu.component, t, h, 1)
        self.time = t + h
        return self.outputs()

    def close(self):
        if self._instantiated:
            self._instantiated = False
            try:
                self._fmu.terminate()
            finally:
                self._fmu.freeInstance()
