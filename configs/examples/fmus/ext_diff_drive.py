"""An external differential-drive vehicle, written for PythonFMU (FMI 2.0 Co-Simulation): a plant
that takes a speed and turn-rate command, as a vehicle model from another tool would.

Its own names: commands `cmd_speed` (m/s) and `cmd_yaw_rate` (rad/s); pose `pos_e`, `pos_n` (east,
north, m) and `yaw` (rad, wrapped to (-pi, pi]); wheel speeds `wheel_l`, `wheel_r` (rad/s); start
pose `e0`, `n0`, `yaw0`. The commands become wheel-speed setpoints
    w_r* = (v + omega b / 2) / r,   w_l* = (v - omega b / 2) / r,
each clipped to +-wheel_max, and each wheel's motor follows its setpoint with a first-order lag
    w' = (w* - w) / motor_tau           (motor_tau = 0: the wheels take their setpoints at once)
and the vehicle moves with v = r (w_r + w_l) / 2, omega = r (w_r - w_l) / b. Integrated with classic
RK4 at steps of at most `internal_step` inside each doStep. No output depends directly on an input.

Build:  python configs/examples/fmus/build.py
"""

import math

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class ExtDiffDrive(Fmi2Slave):
    author = "hetcov examples"
    description = "Differential-drive vehicle with first-order wheel-motor lag and wheel-speed limits"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.cmd_speed = 0.0
        self.cmd_yaw_rate = 0.0
        self.wheel_radius = 0.1
        self.track = 0.3
        self.wheel_max = 10.0
        self.motor_tau = 0.3
        self.internal_step = 0.002
        self.e0 = self.n0 = self.yaw0 = 0.0
        self.pos_e = self.pos_n = self.yaw = 0.0
        self.wheel_l = self.wheel_r = 0.0
        self._theta = 0.0
        for name in ("cmd_speed", "cmd_yaw_rate"):
            self.register_variable(Real(name, causality=Fmi2Causality.input))
        for name in ("wheel_radius", "track", "wheel_max", "motor_tau", "internal_step", "e0", "n0", "yaw0"):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.tunable))
        for name in ("pos_e", "pos_n", "yaw", "wheel_l", "wheel_r"):
            self.register_variable(Real(name, causality=Fmi2Causality.output))

    def exit_initialization_mode(self):
        for name in ("wheel_radius", "track", "wheel_max", "internal_step"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)}")
        if not self.motor_tau >= 0:
            raise ValueError(f"motor_tau must be >= 0, got {self.motor_tau}")
        self.pos_e, self.pos_n, self._theta = self.e0, self.n0, self.yaw0
        self.yaw = math.atan2(math.sin(self._theta), math.cos(self._theta))
        self.wheel_l = self.wheel_r = 0.0

    def _setpoints(self):
        r, half = self.wheel_radius, self.track / 2
        clip = lambda w: max(-self.wheel_max, min(self.wheel_max, w))     # noqa: E731
        return (clip((self.cmd_speed - self.cmd_yaw_rate * half) / r),
                clip((self.cmd_speed + self.cmd_yaw_rate * half) / r))

    def _rates(self, state, targets):
        e, n, theta, wl, wr = state
        r, b = self.wheel_radius, self.track
        v, omega = r * (wr + wl) / 2, r * (wr - wl) / b
        lag = [(w_set - w) / self.motor_tau for w_set, w in zip(targets, (wl, wr))]
        return [v * math.cos(theta), v * math.sin(theta), omega, *lag]

    def do_step(self, current_time, step_size):
        targets = self._setpoints()
        state = [self.pos_e, self.pos_n, self._theta, self.wheel_l, self.wheel_r]
        steps = max(1, math.ceil(step_size / self.internal_step - 1e-9))
        dt = step_size / steps
        lagless = self.motor_tau == 0
        for _ in range(steps):
            if lagless:
                state[3], state[4] = targets
                r, b = self.wheel_radius, self.track
                v, omega = r * sum(targets) / 2, r * (targets[1] - targets[0]) / b
                # constant v, omega over the step: the exact arc
                theta = state[2]
                if abs(omega) > 1e-12:
                    state[0] += v / omega * (math.sin(theta + omega * dt) - math.sin(theta))
                    state[1] -= v / omega * (math.cos(theta + omega * dt) - math.cos(theta))
                else:
                    state[0] += v * math.cos(theta) * dt
                    state[1] += v * math.sin(theta) * dt
                state[2] = theta + omega * dt
                continue
            k1 = self._rates(state, targets)
            k2 = self._rates([s + dt / 2 * k for s, k in zip(state, k1)], targets)
            k3 = self._rates([s + dt / 2 * k for s, k in zip(state, k2)], targets)
            k4 = self._rates([s + dt * k for s, k in zip(state, k3)], targets)
            state = [s + dt / 6 * (a + 2 * b + 2 * c + d) for s, a, b, c, d in zip(state, k1, k2, k3, k4)]
        self.pos_e, self.pos_n, self._theta, self.wheel_l, self.wheel_r = state
        self.yaw = math.atan2(math.sin(self._theta), math.cos(self._theta))
        return True
