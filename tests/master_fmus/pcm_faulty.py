"""Test FMU: integrates y' = u exactly (u held over the step), with faults on request.

- its output y is NaN (``bad_value`` = 0) or +Inf (1) after a step that ends in
  [bad_from, bad_until) and is longer than ``bad_above_step``;
- with ``discard_probability`` > 0 it answers fmi2Discard (do_step returns False) at
  random steps, drawn from a generator seeded with ``seed`` and the number of
  do_step calls so far (not part of the FMU state, so a retried step draws anew);
- with ``interrupt_at`` it sends SIGINT to its own process once, inside the first do_step
  from that time on (as a Ctrl-C arriving while the FMU computes);
- it logs every step at which it misbehaves, as pythonfmu lets a slave;
- it holds ``ballast_MiB`` of memory from initialization on (for the soak test).
"""
import os
import random
import signal

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Status


class PcmFaulty(Fmi2Slave):
    description = "pantocat master test: NaN, Inf or fmi2Discard on request"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.bad_from = 1e300
        self.bad_until = 1e300
        self.bad_above_step = 0.0
        self.bad_value = 0
        self.discard_probability = 0.0
        self.seed = 0
        self.interrupt_at = 1e300
        self.interrupted = False
        self.ballast_MiB = 0.0
        self.ballast = b""
        self.u = 1.0
        self.x = 0.0
        self.y = 0.0
        self.calls = 0
        for name in ("bad_from", "bad_until", "bad_above_step", "discard_probability", "interrupt_at",
                     "ballast_MiB"):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.tunable))
        for name in ("bad_value", "seed"):
            self.register_variable(Integer(name, causality=Fmi2Causality.parameter,
                                           variability=Fmi2Variability.fixed))
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output))

    def exit_initialization_mode(self):
        self.ballast = bytes(range(256)) * int(self.ballast_MiB * 4096)  # written: resident

    def do_step(self, current_time, step_size):
        self.calls += 1
        if current_time >= self.interrupt_at and not self.interrupted:
            self.interrupted = True
            os.kill(os.getpid(), signal.SIGINT)
            sum(range(1000))  # more of the slave's code runs after the signal: Python handles it here
        if random.Random(self.seed * 1_000_003 + self.calls).random() < self.discard_probability:
            self.log(f"discarding the step at t={current_time:g}", Fmi2Status.discard)
            return False
        self.x += self.u * step_size
        end = current_time + step_size
        if self.bad_from <= end < self.bad_until and step_size > self.bad_above_step * (1 + 1e-9):
            self.log(f"bad output at t={end:g}", Fmi2Status.warning)
            self.y = float("nan") if self.bad_value == 0 else float("inf")
        else:
            self.y = self.x
        return True

    def _get_fmu_state(self):
        return {"x": self.x, "y": self.y, "u": self.u}

    def _set_fmu_state(self, state):
        self.x, self.y, self.u = state["x"], state["y"], state["u"]
