"""The loads from outside on the multibody pantograph: their input names and what they mean.

Plain data, without numpy: ``pantograph.describe`` gives the pantograph's system inputs of these
names, ``vehicle_model`` takes them as the pantograph–vehicle model's inputs, and the FMU's variable
table (``fmu/pantograph_vehicle_slave.py``, which reads this module when it is loaded) describes
them from here.

>>> list(EXTERNAL_INPUTS)[:3], len(DESCRIPTIONS)
(['head_force_x_N', 'head_force_z_N', 'head_moment_Nm'], 12)
"""
# the bodies with external force inputs (the force-table FMUs' loads, at each body's centre of mass)
LOADED_BODIES = {"head": "the head (collector strips)", "upper_arm": "the upper arm", "lower_arm": "the lower arm"}
EXTERNAL_INPUTS = {}
for _body, _what in LOADED_BODIES.items():
    EXTERNAL_INPUTS[f"{_body}_force_x_N"] = (
        f"external longitudinal force on {_what} at its centre of mass, along the pantograph's x axis (lower-arm "
        "pivot towards the knee: the direction of travel with vehicle.pantograph_knee_leading)")
    EXTERNAL_INPUTS[f"{_body}_force_z_N"] = f"external vertical force on {_what} at its centre of mass, upwards"
    EXTERNAL_INPUTS[f"{_body}_moment_Nm"] = (f"external pitching moment on {_what} (about the lateral axis, x "
                                             "towards z positive)")
# the electromagnetic FMU's loads (vertical, upwards): on the head at its centre of mass, on the frame at E
# (inputs of their own: the aerodynamic FMU's outputs feed the ones above)
ELECTROMAGNETIC_INPUTS = {
    "head_electromagnetic_force_N": ("electromagnetic vertical force on the head (the electromagnetic FMU's "
                                     "head_force_N), upwards, at its centre of mass"),
    "frame_electromagnetic_force_N": ("electromagnetic load on the frame as the vertical force at the head support, "
                                      "upwards, at the upper arm's head pivot E (the electromagnetic FMU's "
                                      "frame_force_N: the same virtual work)")}
# out of the chain's plane: the head's roll on its left and right springs (``head_roll``)
ROLLING_MOMENT_INPUT = "head_rolling_moment_Nm"
DESCRIPTIONS = {**EXTERNAL_INPUTS, **ELECTROMAGNETIC_INPUTS,
                ROLLING_MOMENT_INPUT: ("external rolling moment on the head, about the longitudinal axis (+x), "
                                       "lifting the left (+y) side; it turns the head on its left and right springs")}
