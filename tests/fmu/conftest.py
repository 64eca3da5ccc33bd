"""The FMU suite's helpers: an FMU built by `rig-sim fmu build` from a config, the same
config's lockstep daemon run (its samples.csv), and an FMU stepped by hand through FMPy's
FMI 3.0 binding."""

import csv
import itertools
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "pyhelpers"))

from rigdaemon import REPO, binary  # noqa: E402

# FMU output -> samples.csv column (docs/fmu.md lists the same).
COLUMNS = {
    "y": "y_m",
    "psi": "psi_rad",
    "xi": "xi_rad",
    "y_dot": "y_dot_m_s",
    "psi_dot": "psi_dot_rad_s",
    "xi_dot": "xi_dot_rad_s",
    "laser_y": "laser_y_m",
    "encoder_count": "encoder_count",
    "roller_speed": "roller_speed_m_s",
    "roller_setpoint": "roller_setpoint_m_s",
    "roller_angle": "roller_angle_rad",
    "gimbal_xi": "gimbal_xi_rad",
    "rotor_speed": "rotor_rad_s",
}
STATE = ["y", "psi", "xi", "y_dot", "psi_dot", "xi_dot"]

# A linear plant: the paper's law, no flange, no saturation (the end stops stay).
LINEAR = """
[contact]
flange = false
creep-saturation = false
"""

# The default nonlinear plant with the realistic sensor chain on: the laser's response time,
# ADC, linearity and measuring offset, a gimbal encoder with noise, the encoder x4.
SENSORS = """
[laser]
response-time-s = 0.0007
adc-bits = 14
linearity-error-fs = 0.001
measuring-offset-m = 0.02
noise-sigma-m = 3e-6

[gimbal-sensor]
model = "encoder"
resolution-rad = 2e-4
noise-sigma-rad = 1e-4

[roller]
encoder-decoding = "x4"
"""

_instances = itertools.count()


def config_file(directory, text):
    path = Path(directory) / "rig.toml"
    path.write_text(text)
    return path


def build_fmu(config, out):
    subprocess.run(
        [binary("rig-sim"), "fmu", "build", "--config", str(config), "--out", str(out)],
        check=True,
        capture_output=True,
        text=True,
    )
    return out


def lockstep(config, scenario_text, directory):
    """`rig-sim run --clock virtual --time-scale 0` of a scenario: samples.csv as columns."""
    directory = Path(directory)
    scenario = directory / "scenario.toml"
    scenario.write_text(scenario_text)
    record = directory / "rec"
    instance = f"fmu-{os.getpid()}-{next(_instances)}"
    proc = subprocess.run(
        [binary("rig-sim"), "run", "--config", str(config), "--no-can", "--clock", "virtual",
         "--time-scale", "0", "--instance", instance, "--scenario", str(scenario),
         "--record", str(record)],
        capture_output=True, text=True, timeout=600,
    )
    assert proc.returncode == 0, proc.stderr
    with open(record / "samples.csv") as f:
        rows = list(csv.DictReader(f))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


class Log:
    """The FMU's log messages, as FMPy's callback receives them."""

    def __init__(self):
        self.messages = []

    def __call__(self, environment, status, category, message):
        self.messages.append((status, category.decode(), message.decode()))


def instance(fmu_dir, description, name, log=None):
    from fmpy.fmi3 import FMU3Slave

    fmu = FMU3Slave(guid=description.guid, unzipDirectory=str(fmu_dir),
                    modelIdentifier=description.coSimulation.modelIdentifier,
                    instanceName=name)
    fmu.instantiate(loggingOn=True, logMessage=log)
    return fmu


class Stepper:
    """One FMU instance stepped by hand at `step_s` (time = n x step, exactly), inputs set
    at step numbers."""

    def __init__(self, fmu_dir, description, name, parameters=None, log=None):
        self.vr = {v.name: v.valueReference for v in description.modelVariables}
        self.fmu = instance(fmu_dir, description, name, log)
        self.fmu.enterInitializationMode(startTime=0.0)
        for key, value in (parameters or {}).items():
            self.fmu.setFloat64([self.vr[key]], [value])
        self.fmu.exitInitializationMode()
        self.n = 0

    def set(self, **inputs):
        for name, value in inputs.items():
            if isinstance(value, bool):
                self.fmu.setBoolean([self.vr[name]], [value])
            else:
                self.fmu.setFloat64([self.vr[name]], [float(value)])

    def step(self, step_s):
        self.fmu.doStep(self.n * step_s, step_s)
        self.n += 1

    def get(self, names):
        return np.array(self.fmu.getFloat64([self.vr[n] for n in names]))

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


@pytest.fixture(scope="session")
def fmus(tmp_path_factory):
    """The FMUs of the suite's configs, each built once: name -> (config, fmu)."""
    built = {}
    for name, text in [("nonlinear", SENSORS), ("linear", LINEAR), ("default", "")]:
        d = tmp_path_factory.mktemp(name)
        config = config_file(d, text)
        built[name] = (config, build_fmu(config, d / "rig_sim.fmu"))
    return built


@pytest.fixture
def repo():
    return REPO
