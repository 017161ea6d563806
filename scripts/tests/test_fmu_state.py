"""FMU state round trips through FMPy's FMU2Slave reproduce the outputs bit for bit.

get/setFMUstate and serialize/deSerializeFMUstate must restore everything that determines
the future outputs, so the repeated trajectories are compared with ``==`` (no tolerance).
"""

import shutil

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

import simulate_fmu

STEP = 1e-3


@pytest.fixture(scope="module")
def unzipped(fmu_path):
    d = extract(str(fmu_path))
    yield d, read_model_description(d)
    shutil.rmtree(d, ignore_errors=True)


def _instance(unzipped, name, start_values=None):
    unzipdir, md = unzipped
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    byname = {v.name: v for v in md.modelVariables}
    for key, value in (start_values or {}).items():
        v = byname[key]
        if v.type == "Real":
            fmu.setReal([v.valueReference], [float(value)])
        elif v.type == "Integer":
            fmu.setInteger([v.valueReference], [int(value)])
        else:
            fmu.setBoolean([v.valueReference], [bool(value)])
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    return fmu


def _outputs_vr(md):
    return [v.valueReference for v in md.modelVariables if v.causality == "output"]


def _run(fmu, vrs, t0, n):
    """n steps of STEP from t0 (times t0 + i*STEP); returns the outputs after each step."""
    rows = []
    for i in range(n):
        t = t0 + i * STEP
        fmu.doStep(currentCommunicationPoint=t, communicationStepSize=STEP)
        rows.append(fmu.getReal(vrs))
    return np.array(rows)


def _close(fmu):
    fmu.terminate()
    fmu.freeInstance()


def test_get_set_state_round_trip(unzipped):
    _, md = unzipped
    vrs = _outputs_vr(md)
    fmu = _instance(unzipped, "a", simulate_fmu.preset_values("hyperloop-tube"))
    _run(fmu, vrs, 0.0, 100)                      # up to t = 0.1 s, axles on the beam
    t0 = 100 * STEP
    state = fmu.getFMUstate()
    at_state = np.array(fmu.getReal(vrs))
    first = _run(fmu, vrs, t0, 150)               # across the rear axle leaving at 0.2 s
    fmu.setFMUstate(state)
    assert np.array_equal(np.array(fmu.getReal(vrs)), at_state)
    again = _run(fmu, vrs, t0, 150)
    assert np.array_equal(first, again)
    # Restoring the same state twice works too.
    fmu.setFMUstate(state)
    assert np.array_equal(_run(fmu, vrs, t0, 150), first)
    fmu.freeFMUstate(state)
    _close(fmu)


def test_serialize_deserialize_round_trip(unzipped):
    _, md = unzipped
    vrs = _outputs_vr(md)
    params = simulate_fmu.preset_values("hyperloop-tube")
    fmu = _instance(unzipped, "a", params)
    _run(fmu, vrs, 0.0, 100)
    t0 = 100 * STEP
    state = fmu.getFMUstate()
    blob = fmu.serializeFMUstate(state)
    assert isinstance(blob, bytes) and len(blob) > 0
    assert fmu.serializeFMUstate(state) == blob, "serialization is not deterministic"
    first = _run(fmu, vrs, t0, 150)

    # Same instance: deserialize and restore.
    restored = fmu.deSerializeFMUstate(blob)
    fmu.setFMUstate(restored)
    assert np.array_equal(_run(fmu, vrs, t0, 150), first)
    fmu.freeFMUstate(restored)
    fmu.freeFMUstate(state)
    _close(fmu)

    # A fresh instance, initialized with the same parameters, continues identically.
    other = _instance(unzipped, "b", params)
    restored = other.deSerializeFMUstate(blob)
    other.setFMUstate(restored)
    assert np.array_equal(_run(other, vrs, t0, 150), first)
    other.freeFMUstate(restored)
    _close(other)


def test_deserialized_state_carries_parameters(unzipped):
    """An FMU state is the complete state, parameters included (FMI 2.0, 2.1.8): a fresh
    instance with the default (train-bridge) parameters that restores a hyperloop state
    continues the hyperloop trajectory."""
    _, md = unzipped
    vrs = _outputs_vr(md)
    fmu = _instance(unzipped, "a", simulate_fmu.preset_values("hyperloop-tube"))
    _run(fmu, vrs, 0.0, 100)
    t0 = 100 * STEP
    state = fmu.getFMUstate()
    blob = fmu.serializeFMUstate(state)
    first = _run(fmu, vrs, t0, 50)
    fmu.freeFMUstate(state)
    _close(fmu)

    other = _instance(unzipped, "b")
    restored = other.deSerializeFMUstate(blob)
    other.setFMUstate(restored)
    assert np.array_equal(_run(other, vrs, t0, 50), first)
    other.freeFMUstate(restored)
    _close(other)
