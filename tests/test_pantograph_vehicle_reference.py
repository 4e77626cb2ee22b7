"""The pantograph–vehicle model's outputs against a stored reference run (everything on: friction, the
vehicle with the pantograph's reaction, irregular track, head roll under a moving stagger, external
loads), written by the code before the model's step was compiled as one call: a change of the step's
implementation must leave its numbers alone (1e-12 relative; in fact bit for bit).

Every third step is first tried under a different contact force and thrown away, as a master's
fixed-point iteration does, so that a step repeated from the same state is covered too.

``python tests/test_pantograph_vehicle_reference.py --write`` writes the reference anew (only for a
change of the physics, with the reason in the commit)."""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

REFERENCE = Path(__file__).with_name("reference") / "pantograph_vehicle_1500_steps.json"
STEPS, EVERY, H = 1500, 100, 1e-3


def loads(inputs: tuple[str, ...], i: int, offset_N: float = 0.0) -> dict:
    """The inputs at the end of step i: a contact force swinging 85-135 N, a moving stagger, loads."""
    return {**dict.fromkeys(inputs, 0.0), "contact_force_N": 110.0 + 25.0 * np.sin(0.013 * i) + offset_N,
            "lateral_position_m": 0.2 * np.sin(0.005 * i), "head_force_z_N": 3.0 * np.sin(0.002 * i),
            "head_rolling_moment_Nm": 0.5 * np.cos(0.003 * i), "upper_arm_force_x_N": 1.0,
            "frame_electromagnetic_force_N": 0.1 * np.sin(0.02 * i)}


def reference_run(model, inputs: tuple[str, ...]) -> dict:
    """Outputs (by name, flattened) at the start and after every EVERY-th step, and the trial steps'."""
    state = model.initial_state(loads(inputs, 0), 0.0)
    kept, trials = [model.outputs(state)], []
    for i in range(STEPS):
        if i % 3 == 0:
            trial = model.step(state, loads(inputs, i + 1, offset_N=0.7), i * H, H)
            if (i + 1) % EVERY == 0:
                trials.append(model.outputs(trial))
        state = model.step(state, loads(inputs, i + 1), i * H, H)
        if (i + 1) % EVERY == 0:
            kept.append(model.outputs(state))
    return {"steps": kept, "trials": trials}


def test_outputs_are_the_reference_runs():
    from pantograph_fmu.multibody.pantograph import default_parameters
    from pantograph_fmu.vehicle_model import INPUTS, PantographVehicleModel

    reference = json.loads(REFERENCE.read_text(encoding="utf-8"))
    run = reference_run(PantographVehicleModel.from_parameters(default_parameters(), log=None), INPUTS)
    for part in ("steps", "trials"):
        assert len(run[part]) == len(reference[part]) > 0
        for got, expected in zip(run[part], reference[part]):
            assert list(got) == list(expected)
            for name in expected:
                a, b = np.atleast_1d(got[name]), np.atleast_1d(expected[name])
                assert np.all(np.abs(a - b) <= 1e-12 * np.abs(b)), (part, name, a, b)


if __name__ == "__main__" and sys.argv[1:] == ["--write"]:
    from pantograph_fmu.multibody.pantograph import default_parameters
    from pantograph_fmu.vehicle_model import INPUTS, PantographVehicleModel

    result = reference_run(PantographVehicleModel.from_parameters(default_parameters(), log=None), INPUTS)
    REFERENCE.write_text(json.dumps(result, indent=0) + "\n", encoding="utf-8")
    print(f"wrote {REFERENCE}")
