"""Replay: a controller re-run on recorded measurements, and a bag published again over DDS."""

from __future__ import annotations

import random
import subprocess
import time

import numpy as np
import pytest

from amb_bench.bag.reader import open_bag
from amb_bench.bag.replay import RECORDED_CURRENTS, replay_through
from amb_bench.bag.scenarios import record_scenario
from amb_bench.cli import main
from amb_controller.registry import build_controller
from amb_plant.config import load_config


@pytest.fixture(scope="module")
def pd_bag(tmp_path_factory):
    folder = tmp_path_factory.mktemp("replay") / "pd"
    record_scenario("impulse_standstill", folder)
    return folder


def test_lqr_through_recorded_pd_run(pd_bag, tmp_path):
    original = open_bag(pd_bag)
    replay_through(original, "controller=lqr", tmp_path / "lqr")
    replayed = open_bag(tmp_path / "lqr")
    assert replayed.run_info["through"] == "controller=lqr"
    lqr = build_controller(load_config("rigid_seed000", ["controller.type=lqr"]))
    want = [lqr.update(np.array(m.position), np.array(m.velocity)).currents
            for m in original.iter_topic("/amb/displacement_collocated")]
    got = [np.array(m.current) for m in replayed.iter_topic("/amb/currents")]
    assert np.array_equal(np.array(got), np.array(want))
    recorded = [list(m.current) for m in replayed.iter_topic(RECORDED_CURRENTS)]
    assert recorded == [list(m.current) for m in original.iter_topic("/amb/currents")]
    assert not np.allclose(np.array(got), np.array(recorded))  # a different controller
    assert {m.active_controller for m in replayed.iter_topic("/amb/controller_status")} == {"lqr"}
    assert main(["assess", str(tmp_path / "lqr"), "--json"]) == 0


def test_replay_through_bad_spec_is_a_clear_error(pd_bag, tmp_path, capsys):
    assert main(["replay", str(pd_bag), "--through", "controller", "-o",
                 str(tmp_path / "x")]) == 2
    assert "--through" in capsys.readouterr().err


def test_lockstep_replay_over_dds_delivers_every_message(pd_bag, tmp_path):
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    from amb_bench.bag.replay_node import BagPlayer
    from amb_bench.graph import executable, graph_environment

    domain = random.randint(101, 200)
    original = open_bag(pd_bag)
    topics = sorted(original.topics)
    out = tmp_path / "again"
    recorder = subprocess.Popen(
        [executable("amb_bench", "recorder_node"), "--ros-args", "-p", f"output:={out}",
         "-p", f"topics:={topics!r}", "-p", "gate_topic:=''"],
        env=graph_environment(domain), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
        text=True)
    context = Context()
    rclpy.init(context=context, domain_id=domain)
    try:
        player = BagPlayer(original, context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(player)
        assert player.wait_for_subscribers(executor, 30.0)
        time.sleep(0.5)  # the recorder's readers match its writers' side a little later
        start = time.monotonic()  # lockstep from the command line (short writer heartbeat)
        done = subprocess.run(["amb", "replay", str(pd_bag), "--lockstep"],
                              env=graph_environment(domain), capture_output=True, text=True,
                              timeout=120)
        lockstep_wall = time.monotonic() - start
        assert done.returncode == 0, done.stderr
        assert f"published {len(original.messages)} messages" in done.stdout
        start = time.monotonic()
        player.play(rate=0.5, lockstep=False)  # recorded timing slowed to half speed
        paced_wall = time.monotonic() - start
        time.sleep(0.5)
        player.destroy_node()
    finally:
        recorder.send_signal(2)  # SIGINT: the recorder finalizes the bag
        output, _ = recorder.communicate(timeout=30)
        context.try_shutdown()
    print(output.strip().splitlines()[-1], f"lockstep {lockstep_wall:.2f} s, paced "
          f"{paced_wall:.2f} s")
    span = (original.messages[-1].log_time - original.messages[0].log_time) * 1e-9
    assert paced_wall >= span / 0.5
    again = open_bag(out)
    for topic in topics:  # rmw pads the CDR to 8 bytes: compare the decoded messages
        sent = [repr(m) for m in original.iter_topic(topic)]
        received = [repr(m) for m in again.iter_topic(topic)]
        assert len(sent) > 0
        assert received == sent + sent  # both plays, every message, in order


def test_static_observer_through_reproduces_the_recorded_collocated_signals(pd_bag, tmp_path):
    original = open_bag(pd_bag)
    replay_through(original, "observer=static", tmp_path / "static")
    replayed = open_bag(tmp_path / "static")
    want = np.array([m.position for m in original.iter_topic("/amb/displacement_collocated")])
    got = np.array([m.position for m in replayed.iter_topic("/amb/displacement_collocated")])
    assert got.shape == want.shape == (501, 4)
    assert np.max(np.abs(got - want)) <= 1e-12 * np.max(np.abs(want))
