"""rigsim.testing, the pytest plugin, tested with pytester in pytest processes of their own:
a passing and a failing rig test (the failure's report carries the daemon's report and its
last samples), --rig-budget, two tests in parallel under pytest-xdist on instances of their
own, and the worked example's suite, whole and with a broken guard."""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import binary

pytest_plugins = ["pytester"]

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "hunting"


def run(pytester, *args):
    return pytester.runpytest_subprocess("-p", "no:cacheprovider", "--rig-sim", binary("rig-sim"),
                                         *args, timeout=300)


def test_a_passing_and_a_failing_rig_test(pytester):
    pytester.makepyfile(
        """
        import pytest

        @pytest.mark.rig(speed=2.0, kick_y=0.001)
        def test_steps(rig):
            assert (rig.tick, rig.sim_time_s) == (0, 0.0)
            got = rig.step(250)
            assert (rig.tick, len(got)) == (250, 250)
            assert list(got["sequence"]) == list(range(1, 251))
            rig.advance(0.25)
            assert rig.tick == 500 and abs(rig.sim_time_s - 0.5) < 1e-12
            s = rig.until(lambda s: s["y_m"] < 0, within=2.0)
            assert s["y_m"] < 0 and s["roller_speed_m_s"] == 2.0

        @pytest.mark.rig(speed=1.0)
        def test_fails(rig):
            rig.advance(0.1)
            rig.until(lambda s: s["roller_speed_m_s"] > 5.0, within=0.5)
        """
    )
    result = run(pytester, "-rA")
    result.assert_outcomes(passed=1, failed=1)
    out = result.stdout.str()
    assert "no sample satisfied the condition within 0.5 s" in out
    # The failure's report: the daemon's report and its last samples, the recording's path.
    assert "rig-sim report" in out and "600 ticks at 1000 Hz" in out
    assert re.search(r"rig-sim last 20 samples.*\n.*t = 0\.581 s, seq 581", out), out
    assert "recording: " in out and "exit: signal" in out


def test_a_broken_budget_fails_the_test(pytester):
    pytester.makepyfile(
        """
        def test_runs(rig):
            rig.advance(0.2)
        """
    )
    run(pytester, "--rig-budget", "compute.p50=1s").assert_outcomes(passed=1)
    result = run(pytester, "--rig-budget", "compute.max=1ns")
    result.assert_outcomes(failed=1)
    assert "a budget of --rig-budget compute.max=1ns failed (exit 4)" in result.stdout.str()


def test_parallel_tests_have_instances_of_their_own(pytester):
    pytester.makepyfile(
        """
        import os, pytest

        @pytest.mark.parametrize("n", range(4))
        def test_own(rig, n, tmp_path_factory):
            rig.set_speed(1.0 + n)
            for _ in range(20):
                got = rig.step(50)
                # Only this test's commands act on this rig.
                assert set(got["roller_setpoint_m_s"]) == {1.0 + n}
            assert rig.tick == 1000
            out = tmp_path_factory.getbasetemp().parent / f"instance-{n}"
            out.write_text(f"{rig.instance} {os.getpid()}")
        """
    )
    result = run(pytester, "-n", "2")
    result.assert_outcomes(passed=4)
    base = Path(str(pytester.path))
    found = [p.read_text().split() for p in base.rglob("instance-*")]
    assert len(found) == 4 and len({i for i, _ in found}) == 4, found
    assert len({pid for _, pid in found}) == 2, "the tests did not run in two workers"


def test_the_can_variant_says_why_it_is_skipped(pytester):
    pytester.makepyfile(
        """
        import pytest

        @pytest.mark.rig(can="vcan-nowhere")
        def test_on_can(rig_can):
            raise AssertionError("ran without the interface")
        """
    )
    result = run(pytester, "-rs")
    result.assert_outcomes(skipped=1)
    assert "no CAN interface vcan-nowhere here" in result.stdout.str()


def example(*, broken):
    env = dict(os.environ)
    if broken:
        env["HUNTING_GUARD_THRESHOLD_M"] = "1.0"
    return subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "--rig-sim",
         binary("rig-sim"), str(EXAMPLE)],
        env=env, capture_output=True, text=True, timeout=300,
    )


def test_the_example_suite_passes_and_a_broken_guard_fails_it():
    good = example(broken=False)
    assert good.returncode == 0, good.stdout + good.stderr
    assert "7 passed" in good.stdout
    bad = example(broken=True)
    assert bad.returncode == 1, bad.stdout + bad.stderr
    assert "2 failed, 5 passed" in bad.stdout, bad.stdout
    assert "the guard never tripped" in bad.stdout
