"""An external single integrator as an FMI 3.0 Model Exchange-only FMU, written for pythonfmu3.

No Co-Simulation interface: the FMU only gives derivatives, hetcov integrates it. States `px`, `py`
(outputs, start values settable), inputs `tx`, `ty`, gain `k`; no heading or velocity outputs.

Build:  python -m pythonfmu3 build -f ext_si_me.py --no-external-tool
"""

from pythonfmu3 import (Fmi3Causality, Fmi3Initial, Fmi3SlaveBase, Fmi3Variability, Float64,
                        ModelExchange)


class ExtSiMe(Fmi3SlaveBase, ModelExchange):
    author = "hetcov examples"
    description = "Single integrator, Model Exchange only (FMI 3.0)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.time = 0.0
        self.tx = self.ty = 0.0
        self.k = 1.0
        self.px = self.py = 0.0
        self.der_px = self.der_py = 0.0
        self.register_variable(Float64("time", causality=Fmi3Causality.independent,
                                       variability=Fmi3Variability.continuous))
        for name in ("tx", "ty"):
            self.register_variable(Float64(name, causality=Fmi3Causality.input, start=0.0))
        self.register_variable(Float64("k", causality=Fmi3Causality.parameter,
                                       variability=Fmi3Variability.fixed, start=1.0))
        states = {}
        for name in ("px", "py"):
            var = Float64(name, causality=Fmi3Causality.output, start=0.0,
                          variability=Fmi3Variability.continuous, initial=Fmi3Initial.exact)
            self.register_variable(var)
            states[name] = var.value_reference
        for name in ("px", "py"):
            self.register_variable(Float64(f"der_{name}", causality=Fmi3Causality.local,
                                           variability=Fmi3Variability.continuous,
                                           derivative=states[name]))

    def get_continuous_state_derivatives(self):
        self.der_px = -self.k * (self.px - self.tx)
        self.der_py = -self.k * (self.py - self.ty)
        return [self.der_px, self.der_py]
