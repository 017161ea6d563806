"""simulate_fmu.py's command line: --set reads booleans as ``vbi --set`` does (true/false in
any letter case, never 1/0)."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

import simulate_fmu


def fake_model_description():
    return SimpleNamespace(modelVariables=[
        SimpleNamespace(name="contact.totalDerivative", type="Boolean"),
        SimpleNamespace(name="beam.modes", type="Integer"),
    ])


@pytest.mark.parametrize("raw, value", [("true", True), ("TRUE", True), ("False", False)])
def test_booleans_in_any_letter_case(raw, value):
    md = fake_model_description()
    assert simulate_fmu.parse_assignment(f"contact.totalDerivative={raw}", md) == (
        "contact.totalDerivative", value)


@pytest.mark.parametrize("raw", ["1", "0", "yes", ""])
def test_other_boolean_spellings_are_refused_by_name(raw):
    md = fake_model_description()
    with pytest.raises(ValueError, match=r"contact\.totalDerivative.*true or false"):
        simulate_fmu.parse_assignment(f"contact.totalDerivative={raw}", md)
