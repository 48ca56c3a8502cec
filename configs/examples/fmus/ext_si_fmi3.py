"""An external single integrator as an FMI 3.0 Co-Simulation FMU, written for pythonfmu3.

Local east/north frame whose origin sits at world (2, 3), yaw in degrees, velocity outputs, and its
start position given as the start values of the state outputs `east`/`north` (no parameters).
Exact solution of p' = -k_p (p - target) per step.

Build:  python -m pythonfmu3 build -f ext_si_fmi3.py --no-external-tool
"""

import math

from pythonfmu3 import Fmi3Causality, Fmi3Initial, Fmi3Slave, Fmi3Variability, Float64


class ExtSiFmi3(Fmi3Slave):
    author = "hetcov examples"
    description = "Single integrator in a shifted east/north frame (FMI 3.0)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.time = 0.0
        self.target_e = self.target_n = 0.0
        self.k_p = 1.0
        self.east = self.north = 0.0
        self.vel_e = self.vel_n = 0.0
        self.yaw_deg = 0.0
        self.register_variable(Float64("time", causality=Fmi3Causality.independent,
                                       variability=Fmi3Variability.continuous))
        for name in ("target_e", "target_n"):
            self.register_variable(Float64(name, causality=Fmi3Causality.input, start=0.0))
        self.register_variable(Float64("k_p", causality=Fmi3Causality.parameter,
                                       variability=Fmi3Variability.tunable, start=1.0))
        for name in ("east", "north"):
            self.register_variable(Float64(name, causality=Fmi3Causality.output, start=0.0,
                                           variability=Fmi3Variability.continuous,
                                           initial=Fmi3Initial.exact))
        for name in ("vel_e", "vel_n", "yaw_deg"):
            self.register_variable(Float64(name, causality=Fmi3Causality.output,
                                           variability=Fmi3Variability.continuous))

    def _rates(self):
        self.vel_e = -self.k_p * (self.east - self.target_e)
        self.vel_n = -self.k_p * (self.north - self.target_n)
        if math.hypot(self.vel_e, self.vel_n) > 1e-12:
            self.yaw_deg = math.degrees(math.atan2(self.vel_n, self.vel_e))

    def exit_initialization_mode(self):
        self._rates()

    def do_step(self, current_time, step_size):
        decay = math.exp(-self.k_p * step_size)
        self.east = self.target_e + (self.east - self.target_e) * decay
        self.north = self.target_n + (self.north - self.target_n) * decay
        self.time = current_time + step_size
        self._rates()
        return True
