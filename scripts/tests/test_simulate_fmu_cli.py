"""simulate_fmu.py's command line: every option's help states its default, and --set reads
booleans as ``vbi --set`` does (true/false in any letter case, never 1/0)."""

from __future__ import annotations

import re
import subprocess
import sys
from types import SimpleNamespace

import pytest

import simulate_fmu
from conftest import SCRIPTS


def help_text() -> str:
    out = subprocess.run([sys.executable, str(SCRIPTS / "simulate_fmu.py"), "--help"],
                         capture_output=True, text=True, check=True)
    return out.stdout


def option_helps(text: str) -> dict[str, str]:
    """``{"--step": "communication step ..."}`` from argparse's option list."""
    body = text.split("options:", 1)[1]
    helps: dict[str, str] = {}
    for block in re.split(r"\n  (?=-)", "\n" + body):
        block = block.strip()
        if not block:
            continue
        name = block.split()[0].rstrip(",")
        helps[name] = " ".join(block.split())
    return helps


def test_every_option_states_its_default():
    text = help_text()
    assert "see above" not in text
    helps = option_helps(text)
    assert set(helps) == {"-h", "--fmu", "--preset", "--set", "--step", "--stop-time", "--out"}
    for name, h in helps.items():
        if name in ("-h", "--out"):
            continue
        assert "default:" in h, h
    assert "(required)" in helps["--out"]
    experiment = simulate_fmu.committed_default_experiment()
    assert f"{experiment['stepSize']} s for VehicleBridge.fmu" in helps["--step"]
    assert f"{experiment['stopTime']} s for VehicleBridge.fmu" in helps["--stop-time"]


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
