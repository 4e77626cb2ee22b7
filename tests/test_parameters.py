"""Parameter files: every entry has a source; bad values are refused with the key named."""
from __future__ import annotations

import re

import pytest

from catenary_fmu.parameters import check_consistency, default_parameters as catenary_defaults
from modelkit.parameters import ParameterError, ParameterSet
from pantograph_fmu.parameters import default_parameters as pantograph_defaults


# The unit suffixes a parameter's name may end in (SI, as the file's header says).
UNITS = ("_N", "_m", "_kg", "_kg_per_m", "_Nm2", "_N_per_m", "_Ns_per_m", "_s", "_per_s", "_rad", "_kmh", "_m_per_s")
# Numbers without a unit, each for its reason; flags and choices are dimensionless by type.
DIMENSIONLESS = {"geometry.n_spans", "geometry.elements_per_span", "solver.shape_max_iterations",
                 "solver.max_active_set_iterations", "solver.hht_alpha"}
# Where a value comes from: a tag of shared/reference/en50318.md, or a stated reference.
SOURCE = re.compile(r"\[(std|lit|paper|derived|choose)\]|EN 50318|multidomain\.md|issue|published|literature|same scheme|README")


@pytest.mark.parametrize("load", [catenary_defaults, pantograph_defaults])
def test_every_parameter_has_a_source_and_a_unit_or_is_dimensionless(load):
    for name, value, source in load().sources():
        assert SOURCE.search(source), f"{name}: source {source!r} names no reference or tag"
        if isinstance(value, (bool, str)) or name in DIMENSIONLESS:
            continue
        assert name.endswith(UNITS), f"{name} does not end in a unit ({', '.join(UNITS)})"


def test_a_unitless_or_unsourced_entry_would_be_caught():
    bad = ParameterSet.from_toml_text('[a]\ntension = { value = 1.0, source = "because" }')
    with pytest.raises(AssertionError, match="names no reference"):
        test_every_parameter_has_a_source_and_a_unit_or_is_dimensionless(lambda: bad)
    unitless = ParameterSet.from_toml_text('[a]\ntension = { value = 1.0, source = "[lit]" }')
    with pytest.raises(AssertionError, match="does not end in a unit"):
        test_every_parameter_has_a_source_and_a_unit_or_is_dimensionless(lambda: unitless)


@pytest.mark.parametrize("name,value,message", [
    ("contact_wire.tension_N", "-20000", "must be positive"),
    ("contact_wire.tension_N", "twenty", "expects a number"),
    ("geometry.n_spans", "2.5", "expects an integer"),
    ("geometry.span_length_m", "0", "must be positive"),
    ("droppers.linear", "maybe", "expects a boolean"),
    ("solver.integrator", "rk4", "must be one of"),
    ("contact_wire.linear_mass_kg_per_m", "nan", "not a finite number"),
])
def test_bad_values_are_refused_naming_the_key(name, value, message):
    p = catenary_defaults()
    with pytest.raises(ParameterError, match=message) as err:
        p.override(name, value)
    assert name in str(err.value)


def test_unknown_key_is_refused_with_a_suggestion():
    with pytest.raises(ParameterError, match=r"unknown parameter 'tension_N'.*contact_wire.tension_N"):
        catenary_defaults().override("tension_N", "1")


def test_overrides_do_not_touch_the_defaults():
    changed = catenary_defaults().with_overrides({"contact_wire.tension_N": 18000})
    assert changed["contact_wire.tension_N"] == 18000.0 and catenary_defaults()["contact_wire.tension_N"] == 20000.0


def test_a_file_entry_without_source_is_refused():
    with pytest.raises(ParameterError, match="'a.x_m' has no 'source'"):
        ParameterSet.from_toml_text("[a]\nx_m = { value = 1.0 }")


def test_malformed_toml_names_the_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[a\nx = 1")
    with pytest.raises(ParameterError, match="bad.toml: not a valid TOML file"):
        ParameterSet.from_file(bad)


def test_droppers_outside_the_span_are_refused():
    p = catenary_defaults().with_overrides({"geometry.dropper_positions_m": "[5.0, 30.0, 65.0]"})
    with pytest.raises(ParameterError, match="dropper_positions_m"):
        check_consistency(p)
