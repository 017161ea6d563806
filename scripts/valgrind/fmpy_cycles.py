"""Instantiate / simulate / free cycles of the FMU through FMPy's FMU2Slave, for valgrind.

    valgrind --leak-check=full --errors-for-leak-kinds=definite python fmpy_cycles.py FMU [N]

The FMU is extracted once; each cycle loads the library, instantiates, initializes, does a few steps, reads the
outputs, saves/serializes/restores an FMU state, terminates and frees the instance.
"""

from __future__ import annotations

import sys

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave


def main(fmu: str, cycles: int) -> None:
    md = read_model_description(fmu)
    unzipdir = extract(fmu)
    outputs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
    speed = next(v.valueReference for v in md.modelVariables if v.name == "vehicle.speed")
    for i in range(cycles):
        # FMPy's freeInstance also unloads the library, so each cycle loads it anew
        # (dlopen/dlclose of the cdylib 1000 times, as FMPy's simulate_fmu does per run).
        slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                          modelIdentifier=md.coSimulation.modelIdentifier, instanceName="valgrind")
        slave.instantiate()
        slave.setReal([speed], [40.0 + i % 10])
        slave.setupExperiment(startTime=0.0, stopTime=1.0)
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        for k in range(3):
            slave.doStep(currentCommunicationPoint=k * 0.01, communicationStepSize=0.01)
        values = slave.getReal(outputs)
        assert all(v == v for v in values)
        state = slave.getFMUstate()
        blob = slave.serializeFMUstate(state)
        state2 = slave.deSerializeFMUstate(blob)
        slave.setFMUstate(state2)
        slave.freeFMUstate(state)
        slave.freeFMUstate(state2)
        slave.terminate()
        slave.freeInstance()
    print(f"fmpy_cycles: {cycles} cycles done")


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else 1000)
