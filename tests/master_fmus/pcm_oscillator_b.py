"""Test FMU: mass 2 on a spring to ground and on the coupling spring to mass 1.

    m x'' = -k x - kc (x - x_in(t))

Input x_in (mass 1's position), outputs F = kc (x - x_in), the coupling spring's
force on mass 1 (direct feedthrough of x_in), and x, v. Same integrator as
pcm_oscillator_a: trapezoidal rule with x_in interpolated linearly over the step.

``restore_drift`` (default 0) is added to x at every fmi2SetFMUstate: a faulty FMU
whose restore is not exact, for the master's replay check.
"""
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class PcmOscillatorB(Fmi2Slave):
    description = "pantocat master test: mass 2 with spring to ground and coupling spring"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.m = 1.0
        self.k = 10.0
        self.kc = 5.0
        self.x0 = 0.0
        self.v0 = 0.0
        self.restore_drift = 0.0
        self.x_in = 0.0
        self.x = 0.0
        self.v = 0.0
        self._x_in_start = 0.0
        for name in ("m", "k", "kc", "x0", "v0", "restore_drift"):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.fixed))
        self.register_variable(Real("x_in", causality=Fmi2Causality.input))
        self.register_variable(Real("F", causality=Fmi2Causality.output,
                                    getter=lambda: self.kc * (self.x - self.x_in)))
        self.register_variable(Real("x", causality=Fmi2Causality.output))
        self.register_variable(Real("v", causality=Fmi2Causality.output))

    def enter_initialization_mode(self):
        self.x, self.v = self.x0, self.v0

    def exit_initialization_mode(self):
        self.x, self.v = self.x0, self.v0
        self._x_in_start = self.x_in

    def do_step(self, current_time, step_size):
        h, m = step_size, self.m
        K = self.k + self.kc
        f0, f1 = self.kc * self._x_in_start, self.kc * self.x_in
        a0 = (f0 - K * self.x) / m
        x1 = (self.x + h * self.v + 0.25 * h * h * (a0 + f1 / m)) / (1.0 + 0.25 * h * h * K / m)
        a1 = (f1 - K * x1) / m
        self.v = self.v + 0.5 * h * (a0 + a1)
        self.x = x1
        self._x_in_start = self.x_in
        return True

    def _get_fmu_state(self):
        return {"x": self.x, "v": self.v, "x_in": self.x_in, "x_in_start": self._x_in_start,
                "m": self.m, "k": self.k, "kc": self.kc, "x0": self.x0, "v0": self.v0,
                "restore_drift": self.restore_drift}

    def _set_fmu_state(self, state):
        self.x, self.v = state["x"], state["v"]
        self.x_in, self._x_in_start = state["x_in"], state["x_in_start"]
        self.m, self.k, self.kc = state["m"], state["k"], state["kc"]
        self.x0, self.v0 = state["x0"], state["v0"]
        self.restore_drift = state["restore_drift"]
        self.x += self.restore_drift
