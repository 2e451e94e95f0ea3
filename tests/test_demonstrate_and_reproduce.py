"""One diagram from a demonstration to the UR5 reproducing it, and the reproduction diagram playing a retimed motion.

Oracles: `CartesianDmp.fit` on what an independent `DemoRecorder` recorded, the offline `reproduce` +
`retime` of the learnt model's rollout, finite differences of the configurations the controller commanded,
and the analytic FK of those configurations against the CDMP's own offline rollout.
"""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from reproduction_testing import edge_path_demos, reproduction_map, reproduction_robot

from glfd_drake.cdmp import CartesianDmp
from glfd_drake.demo import Demonstration
from glfd_drake.diagrams import (
    build_demonstrate_and_reproduce_diagram,
    build_reproduction_diagram,
    simulate_reproduction,
)
from glfd_drake.reproduction import reproduce
from glfd_drake.reproduction.retiming import RetimingLimits, retime, retimed_report
from glfd_drake.systems.pose_sources import DemoPoseSource


def _speed_ratio(joints, velocity):
    return float((np.abs(np.diff(joints.q, axis=0)) / np.diff(joints.t)[:, None] / velocity).max())


@pytest.fixture(scope="module")
def demonstration():
    t, X, _ = edge_path_demos(reproduction_map(), count=1, seed=4, samples_per_edge=40)[0]
    return Demonstration.from_poses(t, X)


@pytest.mark.slow
def test_reproduction_diagram_plays_the_retimed_motion_within_the_limits(demonstration):
    gha_map, robot = reproduction_map(), reproduction_robot()
    model = CartesianDmp(50).fit(demonstration)
    joints, _ = reproduce(gha_map, model.rollout(dt=0.01), robot=robot)
    duration = model.tau * _speed_ratio(joints, robot.velocity) / 3.0  # the CDMP's tau: 3x too fast
    # the path sampled densely (1 ms): retiming times the path between its samples as the spline through them
    fast_joints, fast_report = reproduce(gha_map, model.rollout(dt=0.001, duration=duration), robot=robot)
    assert "velocity_limit" in fast_report.reason_counts
    retiming = retime(fast_joints, RetimingLimits.for_robot(robot), arm=robot.arm, sample_period=0.01)

    diagram = build_reproduction_diagram(
        gha_map.scenario,
        gha_map,
        model,
        period=0.01,
        duration=duration,
        robot=robot,
        time_scaling=retiming.time_scaling,
    )
    played = simulate_reproduction(diagram)
    assert played["joints"].duration == pytest.approx(retiming.duration, abs=0.011)
    assert np.all(played["status"] == 0)  # not one sample fails, velocity_limit included
    count = min(len(played["joints"]), len(retiming.joints))
    np.testing.assert_allclose(played["joints"].q[:count], retiming.joints.q[:count], atol=1e-3)
    padded = np.vstack([played["joints"].q[:1], played["joints"].q, played["joints"].q[-1:]])
    speed = np.abs(np.diff(padded, axis=0)) / 0.01
    acceleration = np.abs(np.diff(padded, n=2, axis=0)) / 0.01**2
    assert (speed <= robot.velocity * 1.01).all()
    assert (acceleration <= robot.acceleration * 1.05).all()


@pytest.mark.slow
def test_one_diagram_demonstrates_learns_and_reproduces(demonstration, tmp_path):
    gha_map, robot = reproduction_map(), reproduction_robot()
    path = tmp_path / "demo.csv"
    demonstration.to_csv(path)
    source = DemoPoseSource.replay(str(path))
    diagram = build_demonstrate_and_reproduce_diagram(
        gha_map.scenario,
        gha_map,
        source,
        None,
        record=True,
        reproduce_options=dict(robot=robot, learner_options=dict(period=0.01, n_kernels=50)),
    )
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    diagram.GetInputPort("learn").FixValue(context, [0.0])
    end = source.end_time()
    simulator.AdvanceTo(end - 0.5)
    assert diagram.GetOutputPort("motion_start").Eval(context)[0] == -1.0  # still demonstrating
    simulator.AdvanceTo(end + 0.1)
    learnt = diagram.GetOutputPort("model").Eval(context)
    assert learnt.version == 1

    recorded = diagram.GetSubsystemByName("demo_recorder").demonstration()
    expected = CartesianDmp(50).fit(recorded)
    np.testing.assert_array_equal(learnt.model.weights, expected.weights)
    assert learnt.num_samples == recorded.num_samples

    # the verdict is the offline one: reproduce the learnt model's rollout, retime it
    joints, report = reproduce(gha_map, learnt.model.rollout(dt=min(0.01, learnt.model.tau / 500)), robot=robot)
    offline = retime(joints, RetimingLimits.for_robot(robot), arm=robot.arm, sample_period=0.01)
    assert learnt.report.failures == retimed_report(report, offline).failures
    assert learnt.report.reproducible
    assert learnt.time_scaling.duration == pytest.approx(offline.duration)

    # the ghost's controller follows the learnt motion on the retimed clock
    start = diagram.GetOutputPort("motion_start").Eval(context)[0]
    assert end <= start <= end + 0.1
    period = diagram.GetSubsystemByName("gha_ik_controller").period
    first = max(np.ceil(start / period) + 2, np.ceil(context.get_time() / period))
    times = np.arange(first, np.floor((start + offline.duration) / period)) * period
    q, status = [], []
    for t in times:
        simulator.AdvanceTo(t + 1e-6)
        q.append(diagram.GetOutputPort("ghost_q").Eval(context).copy())
        status.append(int(diagram.GetOutputPort("ghost_status").Eval(context)[0]))
    q = np.array(q)
    assert set(status) == {0}
    assert (np.abs(np.diff(q, axis=0)) / period <= robot.velocity * 1.01).all()
    rollout = learnt.model.rollout(dt=0.001)
    p_WT = robot.arm.fk_world(q)[:, :3, 3]
    distance = np.linalg.norm(p_WT[:, None, :] - rollout.p[None, :, :], axis=2).min(axis=1)
    assert distance.max() < 1e-3  # on the learnt path
    reached = np.linalg.norm(p_WT[-1] - rollout.p[-1])
    assert reached < 0.05


@pytest.fixture(scope="module")
def meshcat():
    from pydrake.geometry import Meshcat, MeshcatParams

    return Meshcat(MeshcatParams(host="localhost"))


@pytest.mark.slow
def test_glfd_guide_reproduce_learns_at_the_source_end_and_plays_the_motion(demonstration, tmp_path, meshcat):
    import io

    from glfd_drake.experiments.guide import run_guide

    map_path = reproduction_map().save(tmp_path / "map.npz")
    demo_path = tmp_path / "demo.csv"
    demonstration.to_csv(demo_path)
    out = io.StringIO()
    code = run_guide(
        map_path=str(map_path),
        source_spec=f"replay:{demo_path}",
        realtime_rate=0.0,
        meshcat=meshcat,
        out=out,
        reproduce=True,
    )
    text = out.getvalue()
    assert code == 0, text
    assert "learnt a CDMP from" in text and "gha: reproducible" in text and "retimed to the robot's limits" in text
    final_time = float(text.split("t = ")[-1].split(" s")[0])
    assert final_time > demonstration.duration + 1.0  # the session ran on while the ghost played the motion


@pytest.mark.slow
def test_the_learn_button_in_the_live_page_fits_the_demonstration_so_far(demonstration, tmp_path, meshcat):
    import msgpack

    from glfd_drake.experiments.live_reproduction import LEARN_BUTTON, LiveReproduction

    gha_map, robot = reproduction_map(), reproduction_robot()
    path = tmp_path / "demo.csv"
    demonstration.to_csv(path)
    source = DemoPoseSource.replay(str(path))
    options = dict(robot=robot, learner_options=dict(period=0.01, end_time=None))
    diagram = build_demonstrate_and_reproduce_diagram(
        gha_map.scenario, gha_map, source, meshcat, reproduce_options=options
    )
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    learning = LiveReproduction(diagram, context, meshcat)
    simulator.AdvanceTo(1.0)
    assert learning.Poll() == [] and learning.learnt.version == 0
    meshcat._InjectWebsocketMessage(msgpack.packb({"type": "button", "name": LEARN_BUTTON}))
    assert learning.Poll() == []  # the click reached the learn input; the learner answers at its next update
    simulator.AdvanceTo(1.05)
    messages = learning.Poll()
    learnt = learning.learnt
    assert learnt.version == 1 and 95 <= learnt.num_samples <= 101  # the first second, at 100 Hz
    assert any("learnt a CDMP from" in message for message in messages)
    assert learning.EndTime(None) is None  # a live source's session goes on (and can learn again)


@pytest.mark.slow
def test_glfd_guide_reproduce_on_the_command_line_exits_with_the_verdict(demonstration, tmp_path, capsys):
    from glfd_drake import cli

    map_path = reproduction_map().save(tmp_path / "map.npz")
    demo_path = tmp_path / "demo.csv"
    demonstration.to_csv(demo_path)
    code = cli.main(["guide", str(map_path), "--source", f"replay:{demo_path}", "--realtime", "0", "--reproduce"])
    out = capsys.readouterr().out
    assert code == 0, out
    assert "learnt a CDMP" in out and "gha: reproducible" in out
