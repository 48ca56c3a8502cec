"""An external single integrator, written for PythonFMU (FMI 2.0 Co-Simulation).

It follows none of hetcov's names: setpoint `u_x_target`/`u_y_target`, position `pos_x`/`pos_y`,
heading `psi_deg` in degrees (the direction of motion), gain `gain`, start position `px0`/`py0`.
It has no velocity outputs. `hold` (Boolean) freezes it; `steps` (Integer) counts steps. Each step it uses the exact solution of p' = -gain (p - u) with u held,
p(t+h) = u + (p(t) - u) exp(-gain h), a different method from hetcov's own RK4 FMU.

Build:  python -m pythonfmu build -f ext_single_integrator.py --no-external-tool
"""

import math

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real


class ExtSingleIntegrator(Fmi2Slave):
    author = "hetcov examples"
    description = "Single integrator p' = -gain (p - u) with foreign variable names"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u_x_target = 0.0
        self.u_y_target = 0.0
        self.gain = 1.0
        self.px0 = 0.0
        self.py0 = 0.0
        self.pos_x = 0.0
        self.pos_y = 0.0
        self.psi_deg = 0.0
        self.steps = 0
        self.hold = False
        self.register_variable(Real("u_x_target", causality=Fmi2Causality.input))
        self.register_variable(Real("u_y_target", causality=Fmi2Causality.input))
        for name in ("gain", "px0", "py0"):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.tunable))
        self.register_variable(Boolean("hold", causality=Fmi2Causality.parameter,
                                       variability=Fmi2Variability.tunable))
        for name in ("pos_x", "pos_y", "psi_deg"):
            self.register_variable(Real(name, causality=Fmi2Causality.output))
        self.register_variable(Integer("steps", causality=Fmi2Causality.output))

    def exit_initialization_mode(self):
        if not self.gain > 0:
            raise ValueError(f"gain must be positive, got {self.gain}")
        self.pos_x, self.pos_y = self.px0, self.py0

    def do_step(self, current_time, step_size):
        self.steps += 1
        if self.hold:
            return True
        dx, dy = self.u_x_target - self.pos_x, self.u_y_target - self.pos_y
        if math.hypot(dx, dy) > 1e-12:
            self.psi_deg = math.degrees(math.atan2(dy, dx))
        decay = math.exp(-self.gain * step_size)
        self.pos_x = self.u_x_target - dx * decay
        self.pos_y = self.u_y_target - dy * decay
        return True
