"""The node graph (one executor and three processes) against the in-process library simulation."""

from __future__ import annotations

import numpy as np
import pytest

from amb_bench.graph import run_graph
from amb_bench.simulation import simulate

DURATION = 0.03
IMPULSE = {"x_a": 0.01, "y_b": -0.005}
OVERRIDES = ["rotor.speed=1500"]


def assert_same_trajectory(graph, library) -> None:
    for name in ("state", "sensor_position", "currents"):
        got, want = getattr(graph, name), getattr(library, name)
        assert got.shape == want.shape
        scale = np.max(np.abs(want))
        error = np.max(np.abs(got - want))
        print(f"{name}: max deviation {error:.3e} of scale {scale:.3e}")
        assert error <= 1e-9 * scale


@pytest.mark.parametrize("processes", [False, True], ids=["one_executor", "three_processes"])
def test_graph_equals_library_simulation(processes, domain_id):
    from amb_plant.config import load_config

    config = load_config("rigid_seed000", OVERRIDES)
    run = run_graph(config, OVERRIDES, DURATION, IMPULSE, processes=processes,
                    domain_id=domain_id, timeout=120)
    library = simulate(config, DURATION, IMPULSE)
    steps = len(library.time) - 1
    print(f"{'processes' if processes else 'executor'}: {steps} steps in {run.wall_time:.2f} s "
          f"= {steps / run.wall_time:.0f} steps/s")
    assert_same_trajectory(run.trajectory, library)


def test_lockstep_runs_are_identical(domain_id):
    from amb_plant.config import load_config

    config = load_config("rigid_seed000")
    first = run_graph(config, [], 0.01, {"x_b": 0.02}, processes=False, domain_id=domain_id)
    second = run_graph(config, [], 0.01, {"x_b": 0.02}, processes=False, domain_id=domain_id)
    assert np.array_equal(first.trajectory.state, second.trajectory.state)
    assert np.max(np.abs(first.trajectory.state)) > 0
