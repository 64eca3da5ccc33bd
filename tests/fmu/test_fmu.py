"""rig_sim.fmu in FMPy, a real FMI 3.0 importer, against the daemon's own lockstep run of
the same config (its samples.csv): the oracle is the daemon, the FMU is built from the same
model code, so a drift of either side fails here."""

import math
import subprocess
import sys

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from conftest import COLUMNS, STATE, Log, Stepper, instance, lockstep

SPEED = {"nonlinear": 3.5, "linear": 2.0}  # m/s: hunting (bounded by the flange); decaying
KICK_Y_M = 0.001
KICK_AT_S = 4.995  # on the 1 ms and the 0.37 ms grids alike (13500 x 0.37 ms), at speed
DURATION_S = 7.0


def scenario(speed_m_s):
    return f"""
[scenario]
name = "fmu comparison"
duration-s = {DURATION_S}
[[event]]
at-s = 0.0
speed-m-s = {speed_m_s}
[[event]]
at-s = {KICK_AT_S}
kick = {{ y-m = {KICK_Y_M}, psi-rad = 0.0 }}
"""


def relative_error(a, b):
    """max |a - b| over max |b| (0 for two zero channels)."""
    scale = np.max(np.abs(b))
    return float(np.max(np.abs(a - b)) / scale) if scale > 0 else float(np.max(np.abs(a)))


@pytest.mark.parametrize("name", ["nonlinear", "linear", "default"])
def test_fmpy_validates_the_fmu(fmus, name):
    assert validate_fmu(str(fmus[name][1])) == []


@pytest.mark.parametrize("name", ["nonlinear", "linear"])
def test_simulate_fmu_at_1_ms_is_the_lockstep_run(fmus, name, tmp_path):
    """FMPy's simulate_fmu with a speed step and a kick, against `rig-sim run --clock virtual`
    with the same config and inputs: every output to 1e-9 of its range."""
    config, fmu = fmus[name]
    speed = SPEED[name]
    daemon = lockstep(config, scenario(speed), tmp_path)
    inputs = np.array(
        [(0.0, speed, False, KICK_Y_M), (KICK_AT_S, speed, True, KICK_Y_M)],
        dtype=[("time", float), ("roller_speed_setpoint", float), ("kick", bool), ("kick_y", float)],
    )
    result = simulate_fmu(str(fmu), stop_time=DURATION_S, step_size=1e-3, output_interval=1e-3,
                          input=inputs, output=list(COLUMNS))
    # FMPy records t = 0 (before the first step); the daemon's first sample is after it.
    assert len(result) == len(daemon["sim_time_s"]) + 1
    assert np.allclose(result["time"][1:], daemon["sim_time_s"], rtol=0, atol=1e-9)
    for output, column in COLUMNS.items():
        error = relative_error(result[output][1:].astype(float), daemon[column])
        assert error <= 1e-9, f"{output}: {error:.3g} of its range off {column}"
    # It is the run it claims: the kick shows, and above v_c it hunts.
    y = daemon["y_m"]
    assert np.max(np.abs(y)) >= 0.5 * KICK_Y_M
    late = np.abs(y[-500:]).max()
    if name == "nonlinear":
        assert late > 1.5 * KICK_Y_M, f"3.5 m/s is above v_c: the limit cycle, not {late} m"
    else:
        assert late < 0.5 * KICK_Y_M, f"2.0 m/s is below v_c: the kick decays, not {late} m"


def by_hand(fmu, step_s, speed, parameters=None, duration_s=DURATION_S, kick_at_s=KICK_AT_S,
            names=STATE, events=None):
    """The FMU stepped at step_s for duration_s, kicked at kick_at_s, `events` {step: inputs}
    set before their step: the outputs `names` after each step."""
    d = read_model_description(str(fmu))
    unzipped = extract(str(fmu))
    s = Stepper(unzipped, d, "alone", parameters)
    steps = round(duration_s / step_s)
    kick_step = round(kick_at_s / step_s)
    s.set(roller_speed_setpoint=speed, kick_y=KICK_Y_M)
    rows = []
    for n in range(steps):
        if n == kick_step:
            s.set(kick=True)
        s.set(**(events or {}).get(n, {}))
        s.step(step_s)
        rows.append(s.get(names))
    s.close()
    return np.array(rows)


@pytest.mark.parametrize("name", ["nonlinear", "linear"])
def test_a_10_ms_step_ticks_the_daemon_s_1_ms(fmus, name, tmp_path):
    """A 10 ms communication step is ten of the config's 1 ms ticks: at every 10 ms point the
    daemon's state (inputs that change on the 10 ms grid)."""
    config, fmu = fmus[name]
    daemon = lockstep(config, scenario(SPEED[name]).replace(f"at-s = {KICK_AT_S}", "at-s = 5.0"), tmp_path)
    fmu_state = by_hand(fmu, 0.01, SPEED[name], kick_at_s=5.0)
    for i, output in enumerate(STATE):
        want = daemon[COLUMNS[output]][9::10]
        error = relative_error(fmu_state[:, i], want)
        assert error <= 1e-9, f"{output}: {error:.3g}"


@pytest.mark.parametrize("name", ["nonlinear", "linear"])
def test_a_step_off_the_tick_grid_converges_to_the_daemon(fmus, name, tmp_path):
    """0.37 ms steps (ticks of 0.37 ms, their own substeps): at the common points of both grids
    (every 37 ms) the state agrees with the daemon's 1 ms run to 1e-4 of its range, the
    linear plant's to 1e-7 (measured 4.0e-5 and 1.3e-8: docs/fmu.md; at these speeds every
    tick takes one RK4 substep, its speed band). Halving the step (0.185 ms) converges: for
    the nonlinear plant the two FMU runs lie at least four times nearer each other than
    either lies to the 1 ms run (measured 7x: what is left is the 1 ms run's own error; the
    flange's kink keeps the order below RK4's fourth)."""
    config, fmu = fmus[name]
    daemon = lockstep(config, scenario(SPEED[name]), tmp_path)
    bound = {"nonlinear": 1e-4, "linear": 1e-7}[name]
    errors, common = {}, {}
    for step_s, every in [(0.00037, 100), (0.000185, 200)]:
        fmu_state = by_hand(fmu, step_s, SPEED[name])
        common[step_s] = fmu_state[every - 1::every]
        worst = 0.0
        for i, output in enumerate(STATE):
            want = daemon[COLUMNS[output]][36::37]
            got = fmu_state[every - 1::every][: len(want)]
            error = relative_error(got[:, i], want[: len(got)])
            print(f"{name} {output}: {step_s * 1e3} ms against 1 ms: {error:.3g} of the range")
            assert error <= bound, f"{output} at {step_s} s: {error:.3g}"
            worst = max(worst, error)
        errors[step_s] = worst
    if name == "nonlinear":
        n = min(len(common[0.00037]), len(common[0.000185]))
        between = max(relative_error(common[0.000185][:n, i], common[0.00037][:n, i])
                      for i in range(len(STATE)))
        print(f"nonlinear: 0.185 ms against 0.37 ms: {between:.3g}; against 1 ms {errors}")
        assert between <= 0.25 * min(errors.values()), (between, errors)


def test_clamp_and_rotor_inputs_are_the_daemon_s_gimbal_and_rotor_events(fmus, tmp_path):
    """gimbal_locked, rotor_driven and rotor_speed_command set in step mode act as the daemon's
    scenario events at the same ticks (clamp at 5.5 s, a driven rotor at 150 rad/s at 6.0 s,
    release at 6.3 s, passive again at 6.6 s), the sensors with them."""
    config, fmu = fmus["nonlinear"]
    text = scenario(2.9) + """
[[event]]
at-s = 5.5
gimbal = "locked"
[[event]]
at-s = 6.0
rotor = "driven"
rotor-rad-s = 150.0
[[event]]
at-s = 6.3
gimbal = "free"
[[event]]
at-s = 6.6
rotor = "passive"
"""
    daemon = lockstep(config, text, tmp_path)
    events = {5500: {"gimbal_locked": True},
              6000: {"rotor_driven": True, "rotor_speed_command": 150.0},
              6300: {"gimbal_locked": False}, 6600: {"rotor_driven": False}}
    names = STATE + ["rotor_speed", "laser_y", "gimbal_xi"]
    got = by_hand(fmu, 1e-3, 2.9, names=names, events=events)
    for i, output in enumerate(names):
        error = relative_error(got[:, i], daemon[COLUMNS[output]])
        assert error <= 1e-9, f"{output}: {error:.3g}"
    rotor = daemon["rotor_rad_s"]
    assert rotor[6100] == 150.0 and rotor[5000] != 150.0  # the events did act


def test_two_instances_in_one_process_are_independent(fmus):
    """Two instances of one FMU, stepped in turn, with different masses: each gives what it
    gives alone, and they differ."""
    _, fmu = fmus["nonlinear"]  # with the sensors' noise: none may be shared
    d = read_model_description(str(fmu))
    unzipped = extract(str(fmu))
    heavy = {"wheelset.mass-kg": 25.0}
    names = STATE + ["laser_y", "gimbal_xi"]
    a = Stepper(unzipped, d, "a")
    b = Stepper(unzipped, d, "b", heavy)
    out_a, out_b = [], []
    for s in (a, b):
        s.set(roller_speed_setpoint=2.0, kick_y=KICK_Y_M, kick=True)
    for _ in range(1500):
        a.step(1e-3)
        b.step(1e-3)
        out_a.append(a.get(names))
        out_b.append(b.get(names))
    a.close()
    b.close()
    alone_a = by_hand(fmu, 1e-3, 2.0, duration_s=1.5, kick_at_s=0.0, names=names)
    alone_b = by_hand(fmu, 1e-3, 2.0, heavy, duration_s=1.5, kick_at_s=0.0, names=names)
    assert np.array_equal(np.array(out_a), alone_a)
    assert np.array_equal(np.array(out_b), alone_b)
    assert relative_error(np.array(out_a)[:, 0], np.array(out_b)[:, 0]) > 1e-3


@pytest.mark.parametrize("value", [math.nan, -17.0, math.inf, 1e300])
def test_bad_parameter_values_are_refused_with_fmi3_error_and_a_log_message(fmus, value):
    _, fmu = fmus["linear"]
    d = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in d.modelVariables}
    log = Log()
    f = instance(extract(str(fmu)), d, "bad", log)
    f.enterInitializationMode(startTime=0.0)
    with pytest.raises(FMICallException) as refused:
        f.setFloat64([vr["wheelset.mass-kg"]], [value])
    assert refused.value.status == 3  # fmi3Error
    errors = [m for status, category, m in log.messages if status == 3]
    assert errors and "wheelset.mass-kg" in errors[-1] and "must lie in" in errors[-1], log.messages
    # Refused means unchanged: the mass is still the config's, and the instance steps on.
    assert f.getFloat64([vr["wheelset.mass-kg"]]) == [17.0]
    f.exitInitializationMode()
    f.doStep(0.0, 1e-3)
    # Tunable, so also checked in step mode.
    with pytest.raises(FMICallException):
        f.setFloat64([vr["wheelset.mass-kg"]], [value])
    assert "wheelset.mass-kg" in log.messages[-1][2]
    f.doStep(1e-3, 1e-3)
    f.terminate()
    f.freeInstance()


def test_bad_inputs_and_steps_are_refused(fmus):
    _, fmu = fmus["linear"]
    d = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in d.modelVariables}
    log = Log()
    f = instance(extract(str(fmu)), d, "bad", log)
    f.enterInitializationMode(startTime=0.0)
    f.exitInitializationMode()
    for name, value in [("roller_speed_setpoint", 99.0), ("kick_y", math.nan),
                        ("rotor_speed_command", 1e4), ("lateral_excitation", 1e300),
                        ("y", 0.0)]:
        with pytest.raises(FMICallException):
            f.setFloat64([vr[name]], [value])
        assert name in log.messages[-1][2], log.messages[-1]
    for step in [0.0, -1e-3, math.nan]:
        with pytest.raises(FMICallException):
            f.doStep(0.0, step)
    f.terminate()
    f.freeInstance()


def test_a_tunable_parameter_changed_mid_run_is_the_daemon_s_set_event(fmus, tmp_path):
    """wheelset.conicity set through FMI in step mode at 4.0 s acts from the next step, as the
    daemon's scenario `set = { conicity = ... }` at 4.0 s does (the daemon's oracle)."""
    config, fmu = fmus["nonlinear"]
    text = scenario(3.0) + """
[[event]]
at-s = 4.0
set = { conicity = 0.06 }
"""
    daemon = lockstep(config, text, tmp_path)
    d = read_model_description(str(fmu))
    s = Stepper(extract(str(fmu)), d, "tuned")
    s.set(roller_speed_setpoint=3.0, kick_y=KICK_Y_M)
    rows = []
    for n in range(round(DURATION_S / 1e-3)):
        if n == round(KICK_AT_S / 1e-3):
            s.set(kick=True)
        if n == 4000:
            s.set(**{"wheelset.conicity": 0.06})
        s.step(1e-3)
        rows.append(s.get(STATE))
    s.close()
    rows = np.array(rows)
    for i, output in enumerate(STATE):
        error = relative_error(rows[:, i], daemon[COLUMNS[output]])
        assert error <= 1e-9, f"{output}: {error:.3g}"


MISUSE_HOST = r'''
import ctypes, sys
from fmpy import extract, read_model_description
from fmpy.fmi3 import FMU3Slave
fmu = sys.argv[1]
d = read_model_description(fmu)
f = FMU3Slave(guid=d.guid, unzipDirectory=extract(fmu),
              modelIdentifier=d.coSimulation.modelIdentifier, instanceName="misuse")
f.instantiate(loggingOn=False)
f.enterInitializationMode(startTime=0.0)
f.exitInitializationMode()
f.doStep(0.0, 1e-3)
lib, token = f.dll, f.component
lib.fmi3FreeInstance.argtypes = [ctypes.c_void_p]
lib.fmi3FreeInstance.restype = None
lib.fmi3DoStep.restype = ctypes.c_int
lib.fmi3FreeInstance(token)
lib.fmi3FreeInstance(token)                                   # freed twice
lib.fmi3FreeInstance(ctypes.c_void_p(0x12345678))             # never instantiated
lib.fmi3Terminate.argtypes = [ctypes.c_void_p]
after = lib.fmi3Terminate(token)                              # a call after free
foreign = lib.fmi3Terminate(ctypes.c_void_p(0x12345678))
print("after_free", after, "foreign", foreign, flush=True)
'''


def test_an_instance_freed_twice_or_foreign_is_refused_and_the_host_survives(fmus, tmp_path):
    """FMI hosts that free twice or pass a stale pointer: the library answers fmi3Error with a
    line on standard error (there is no instance to log through), never an abort or a read of
    freed memory (the earlier library aborted on the second free). In a subprocess host, so a
    crash would show as its exit status."""
    _, fmu = fmus["linear"]
    script = tmp_path / "host.py"
    script.write_text(MISUSE_HOST)
    out = subprocess.run([sys.executable, str(script), str(fmu)], capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, (out.returncode, out.stdout, out.stderr)
    assert "after_free 3 foreign 3" in out.stdout, out.stdout  # fmi3Error
    lines = [l for l in out.stderr.splitlines() if "is not a live instance" in l]
    assert len(lines) == 4, out.stderr  # two frees and two calls refused, each said
    assert sum("fmi3FreeInstance" in l for l in lines) == 2, out.stderr
