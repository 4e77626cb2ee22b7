"""The linearised pantograph against time stepping, and its equivalent lumped parameters."""
import numpy as np
import pytest

from pantograph_fmu.multibody.integrator import Stepper, scheme_parameters
from pantograph_fmu.multibody.linear import base_transmissibility, equivalent_two_mass, modes, receptance_m_per_N
from pantograph_fmu.multibody.pantograph import build, default_parameters, working_height_m


@pytest.fixture(scope="module")
def pantograph():
    return build(default_parameters())


@pytest.mark.parametrize("frequency_Hz", [2.0, 8.0])
def test_receptance_matches_a_time_stepped_harmonic_response(pantograph, frequency_Hz):
    """A 2 N harmonic contact force from the static state; the steady part of the contact-strip
    height is fitted together with the free oscillation at the two natural frequencies."""
    system = pantograph.system
    stepper = Stepper(system, scheme_parameters("hht", hht_alpha=0.05), friction=False)
    nominal, amplitude = pantograph.parameters["drive.static_contact_force_N"], 2.0
    state = stepper.initial_state(system.reference_q, np.zeros(system.coordinate_count), pantograph.inputs(nominal))
    h = 1e-3
    t = np.arange(1, 8001) * h
    height = np.empty_like(t)
    for i, ti in enumerate(t):
        state = stepper.step(state, h, pantograph.inputs(nominal + amplitude * np.sin(2 * np.pi * frequency_Hz * ti)))
        height[i] = working_height_m(pantograph, state.q)
    natural, _ = modes(pantograph)
    basis = [np.ones_like(t)]
    for f in (frequency_Hz, *natural):
        basis += [np.sin(2 * np.pi * f * t), np.cos(2 * np.pi * f * t)]
    fit, *_ = np.linalg.lstsq(np.column_stack(basis), height - height[0], rcond=None)
    measured = (fit[1] - 1j * fit[2]) / amplitude       # z = Re(H e^{iωt}) F for F = sin: sin → −i
    expected = -receptance_m_per_N(pantograph, [frequency_Hz])[0]     # the input pushes the strip down
    assert abs(measured - expected) < 0.02 * abs(expected)


def test_static_receptance_is_the_two_springs_in_series(pantograph):
    lumped = equivalent_two_mass(pantograph)
    k1, k2 = lumped["head.stiffness_N_per_m"], lumped["frame.stiffness_N_per_m"]
    assert receptance_m_per_N(pantograph, [0.0])[0].real == pytest.approx(1 / k1 + 1 / k2, rel=1e-4)
    assert receptance_m_per_N(pantograph, [0.0], linkage_stuck=True)[0].real == pytest.approx(1 / k1, rel=1e-4)


def test_equivalent_two_mass_parameters(pantograph):
    p = pantograph.parameters
    lumped = equivalent_two_mass(pantograph)
    assert lumped["head.mass_kg"] == pytest.approx(p["head.mass_kg"], rel=1e-5)          # the head slides as one mass
    assert lumped["head.stiffness_N_per_m"] == pytest.approx(p["head.suspension_stiffness_N_per_m"], rel=1e-4)
    assert lumped["head.damping_Ns_per_m"] == pytest.approx(p["head.suspension_damping_Ns_per_m"], rel=1e-4)
    # the quasi-static stiffness the drive was set for, within what the suspension adds to the held characteristic
    assert lumped["frame.stiffness_N_per_m"] == pytest.approx(p["drive.quasi_static_stiffness_N_per_m"], rel=0.02)
    # the linkage's apparent mass at the head lies between the head support alone and all moving bodies
    moving = sum(p[f"{b}.mass_kg"] for b in ("lower_arm", "upper_arm", "lower_guide_rod", "upper_guide_rod",
                                              "head_support"))
    assert p["head_support.mass_kg"] < lumped["frame.mass_kg"] < moving
    assert abs(lumped["mass_coupling_kg"]) < 0.05


def test_head_response_to_a_heaving_base_against_the_linear_transmissibility(pantograph):
    """The base heaves 1 mm at 3 Hz under a constant contact force (the moving base of the time stepping
    against the linearised transmissibility)."""
    system = pantograph.system
    stepper = Stepper(system, scheme_parameters("hht", hht_alpha=0.05), friction=False)
    frequency_Hz, amplitude_m = 3.0, 1e-3
    omega = 2 * np.pi * frequency_Hz
    u = pantograph.inputs(pantograph.parameters["drive.static_contact_force_N"])
    v0 = np.zeros(system.coordinate_count)
    v0[1::3] = amplitude_m * omega                         # everything moves with the base at the start
    state = stepper.initial_state(system.reference_q, v0, u, base_velocity=[0.0, amplitude_m * omega, 0.0])
    h = 1e-3
    t = np.arange(1, 8001) * h
    height = np.empty_like(t)
    for i, ti in enumerate(t):
        base = amplitude_m * np.sin(omega * ti)
        state = stepper.step(state, h, u, base_pose=[0.0, base, 0.0],
                             base_velocity=[0.0, amplitude_m * omega * np.cos(omega * ti), 0.0])
        height[i] = working_height_m(pantograph, state.q)
    expected = base_transmissibility(pantograph, [frequency_Hz])[0]      # contact-strip height per base heave
    natural, _ = modes(pantograph)
    basis = [np.ones_like(t)]
    for f in (frequency_Hz, *natural):
        basis += [np.sin(2 * np.pi * f * t), np.cos(2 * np.pi * f * t)]
    fit, *_ = np.linalg.lstsq(np.column_stack(basis), height - height[0], rcond=None)
    measured = (fit[1] - 1j * fit[2]) / amplitude_m
    assert abs(measured - expected) < 0.02 * abs(expected)
    assert abs(expected - 1.0) > 0.1                        # the linkage does not simply ride along
    assert base_transmissibility(pantograph, [0.0])[0] == pytest.approx(1.0)      # slowly, it does
