"""Manual stepping with fmpy's FMU2Slave: FMU state get/set mid-run and
serialisation give bit-identical continuations; foreign or corrupted state
bytes are refused; input derivatives are accepted; several instances."""

import shutil

import numpy as np
import pytest
from fmpy import extract
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave

from fmu_helpers import model_description, target_signals, tip_rest, variables

H = 0.01


class Slave:
    """An initialised FMU2Slave with the elongation inputs."""

    def __init__(self, path, name="slave"):
        md = model_description(path)
        self.unzipdir = extract(str(path))
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=self.unzipdir,
                             modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        v = variables(path)
        n = len(tip_rest(path))
        self.targets = [v[f"target[{i}].{c}"].valueReference for i in range(1, n + 1) for c in "xyz"]
        self.outputs = [x.valueReference for x in v.values() if x.causality == "output" and x.type == "Real"]
        self.signals = target_signals(path, "elongation")
        self.t = 0.0

    def step(self, derivatives=True):
        k = int(round(self.t / H))
        row = self.signals[k]
        values = [float(row[i + 1]) for i in range(len(self.targets))]
        self.fmu.setReal(self.targets, values)
        if derivatives:
            nxt = self.signals[k + 1]
            d = [(float(nxt[i + 1]) - values[i]) / H for i in range(len(self.targets))]
            self.fmu.setRealInputDerivatives(self.targets, [1] * len(d), d)
        self.fmu.doStep(currentCommunicationPoint=self.t, communicationStepSize=H)
        self.t = (k + 1) * H
        return self.fmu.getReal(self.outputs)

    def run(self, n):
        return np.array([self.step() for _ in range(n)])

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()
        shutil.rmtree(self.unzipdir, ignore_errors=True)


@pytest.fixture
def slave(tentacle_fmu):
    s = Slave(tentacle_fmu)
    yield s
    s.close()


def test_get_set_state_mid_run_continues_bit_identically(slave):
    slave.run(30)
    state = slave.fmu.getFMUstate()
    t = slave.t
    first = slave.run(30)
    slave.fmu.setFMUstate(state)
    slave.t = t
    again = slave.run(30)
    assert np.array_equal(first, again), f"max difference {np.max(np.abs(first - again))}"
    slave.fmu.freeFMUstate(state)


def test_serialised_state_continues_bit_identically_here_and_in_another_instance(slave, tentacle_fmu):
    slave.run(25)
    state = slave.fmu.getFMUstate()
    data = slave.fmu.serializeFMUstate(state)
    slave.fmu.freeFMUstate(state)
    t = slave.t
    first = slave.run(25)

    restored = slave.fmu.deSerializeFMUstate(data)
    slave.fmu.setFMUstate(restored)
    slave.fmu.freeFMUstate(restored)
    slave.t = t
    assert np.array_equal(first, slave.run(25))

    other = Slave(tentacle_fmu, "other")
    try:
        s = other.fmu.deSerializeFMUstate(data)
        other.fmu.setFMUstate(s)
        other.fmu.freeFMUstate(s)
        other.t = t
        assert np.array_equal(first, other.run(25))
    finally:
        other.close()


def test_corrupted_and_foreign_state_bytes_are_refused(slave, tentacle_fibres_fmu):
    slave.run(3)
    state = slave.fmu.getFMUstate()
    data = bytearray(slave.fmu.serializeFMUstate(state))
    slave.fmu.freeFMUstate(state)
    data[len(data) // 2] ^= 0xFF
    with pytest.raises(FMICallException):
        slave.fmu.deSerializeFMUstate(bytes(data))
    with pytest.raises(FMICallException):
        slave.fmu.deSerializeFMUstate(bytes(data[:40]))
    other = Slave(tentacle_fibres_fmu, "fibres")
    try:
        s = other.fmu.getFMUstate()
        foreign = other.fmu.serializeFMUstate(s)
        other.fmu.freeFMUstate(s)
    finally:
        other.close()
    with pytest.raises(FMICallException):
        slave.fmu.deSerializeFMUstate(foreign)
    # the instance is still usable
    slave.run(2)


def test_another_fmus_instance_and_state_are_refused(slave, tentacle_fibres_fmu):
    """Regression (FMI review, session 20): every FMU has its own copy of
    the library, and each counted its handles from the same start, so the
    other FMU's first state was also a valid state here, and setting it
    silently restored one of this instance's own."""
    slave.run(2)
    mine = slave.fmu.getFMUstate()
    other = Slave(tentacle_fibres_fmu, "fibres")
    try:
        assert other.fmu.component != slave.fmu.component  # (ints: the handles)
        theirs = other.fmu.getFMUstate()
        assert theirs.value != mine.value
        with pytest.raises(FMICallException):
            slave.fmu.setFMUstate(theirs)
        with pytest.raises(FMICallException):
            slave.fmu.freeFMUstate(theirs)
        other.fmu.freeFMUstate(theirs)  # still the other's, still live
    finally:
        other.close()
    before = slave.fmu.getReal(slave.outputs)
    slave.run(1)
    slave.fmu.setFMUstate(mine)  # this instance's own state is untouched
    assert slave.fmu.getReal(slave.outputs) == before
    slave.fmu.freeFMUstate(mine)


def test_variable_steps_and_wrong_calls(slave):
    slave.run(2)
    # a doStep at the wrong time is refused, then the right one works
    with pytest.raises(FMICallException):
        slave.fmu.doStep(currentCommunicationPoint=slave.t + 0.5, communicationStepSize=H)
    slave.fmu.doStep(currentCommunicationPoint=slave.t, communicationStepSize=0.025)
    slave.fmu.doStep(currentCommunicationPoint=slave.t + 0.025, communicationStepSize=0.005)
    with pytest.raises(FMICallException):
        slave.fmu.setReal([slave.targets[0]], [float("nan")])
    slave.fmu.setReal([slave.targets[0]], [-0.05])
    slave.fmu.doStep(currentCommunicationPoint=slave.t + 0.03, communicationStepSize=H)
    assert slave.fmu.getRealStatus(2) == pytest.approx(slave.t + 0.04)
