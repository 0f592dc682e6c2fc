"""The installed ``amb`` command: analyze JSON, run summary, clear errors for bad input."""

from __future__ import annotations

import json
import os
import shutil
import subprocess

import numpy as np
import pytest

AMB = shutil.which("amb") or "amb"  # make test builds and sources it; missing = FileNotFoundError
pytestmark = pytest.mark.graph


def amb(*args: str, timeout: float = 180) -> subprocess.CompletedProcess:
    return subprocess.run([AMB, *args], capture_output=True, text=True, timeout=timeout,
                          env=dict(os.environ), stdin=subprocess.DEVNULL)


def test_analyze_json_keys_and_seed000_values():
    result = amb("analyze", "rigid_seed000", "--speeds", "0:3000:4", "--json")
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    for key in ("A", "B", "C_sensor", "C_actuator", "recollocation", "speeds", "max_real_part",
                "stable"):
        assert key in data
    assert np.array(data["A"]).shape == (8, 8)
    assert np.array(data["B"]).shape == (8, 4)
    np.testing.assert_allclose(data["recollocation"], [[0.9, 0.1], [-0.1, 1.1]], atol=1e-12)
    assert data["speeds"] == [0.0, 1000.0, 2000.0, 3000.0]
    assert len(data["max_real_part"]) == 4 and data["stable"] is True


def test_analyze_sensor_border_with_set():
    result = amb("analyze", "rigid_seed000", "--set", "sensors.positions=[-0.5412, 0.3608]",
                 "--set", "controller.input=raw", "--speeds", "0:3000:7", "--sensor-border", "1",
                 "--json")
    assert result.returncode == 0, result.stderr
    borders = json.loads(result.stdout)["stability_border_positions"]
    print(f"border positions of sensor plane 1: {borders}")
    assert any(abs((0.3608 - z) - 0.30) < 0.005 for z in borders)


@pytest.mark.parametrize(("args", "words"), [
    (["analyze", "rigid_seed000", "--set", "rotor.mass=-1", "--json"], "rotor.mass"),
    (["analyze", "rigid_seed000", "--set", "sensors.positions=[0.2, 0.2]"], "sensors.positions"),
    (["analyze", "rigid_seed000", "--set", "rotor.spin=1"], "rotor.spin: unknown key"),
    (["analyze", "no_such_config"], "no_such_config"),
    (["analyze", "rigid_seed000", "--speeds", "0:oops"], "--speeds"),
    (["run", "rigid_seed000", "--impulse", "x_z=0.01"], "x_z=0.01"),
    (["run", "rigid_seed000", "--impulse", "x_a=nan"], "x_a=nan"),
    (["run", "rigid_seed000", "--duration", "-1"], "positive"),
])
def test_bad_input_gives_a_clear_error_and_no_traceback(args, words):
    result = amb(*args)
    assert result.returncode == 2
    assert words in result.stderr
    assert "Traceback" not in result.stderr


def test_run_json_summary_from_three_processes():
    result = amb("run", "rigid_seed000", "--duration", "0.05", "--impulse", "x_a=0.01",
                 "--set", "rotor.speed=3000", "--json")
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    print(f"amb run: {summary['samples']} samples, {summary['steps_per_second']:.0f} steps/s")
    assert summary["stable"] is True
    assert set(summary["peak_displacement"]) == {"x_a", "x_b", "y_a", "y_b",
                                                 "x_c", "x_d", "y_c", "y_d"}
    assert summary["peak_displacement"]["y_a"] > 0  # gyroscopic coupling at 3000 rad/s
    assert 0 < summary["peak_current"]["x_a"] < 5.0
    assert summary["samples"] == 501


def test_run_reports_an_unstable_configuration():
    result = amb("run", "rigid_seed000", "--duration", "0.1", "--impulse", "x_a=0.001",
                 "--set", "sensors.positions=[-0.5412, -0.0392]", "--set", "controller.input=raw",
                 "--json")
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["stable"] is False
