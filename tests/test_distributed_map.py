"""Distributed and resumable map builds give exactly the serial build's map.

Oracle: `GhaMap.build` run serially in this process on the small test scene (525 poses). Every other build
-- on a Dask LocalCluster of 2 worker processes, with a worker dying mid-chunk, in a local process pool
that loses a process, interrupted and resumed from its chunk directory -- must reproduce its arrays bit for
bit (configs, subspaces, R*, classes, edges, the edges' certified pieces). Since the wavefront runs, the
candidate pairs and the lifted graph run on the workers too (`wavefront_chunks`), these builds cover those
stages on every executor.
"""

import os
from pathlib import Path

import distributed  # the [dist] extra, also in [test]
import numpy as np
import pytest

from glfd_drake.gha.chunk_store import ChunkStore
from glfd_drake.gha.executors import ProcessPoolMapExecutor
from glfd_drake.gha.map_chunks import CRASH_ONCE_ENVIRONMENT_VARIABLE, ChunkOptions
from glfd_drake.gha.region import GhaMap

pytestmark = pytest.mark.slow  # every test here builds maps with worker processes or a Dask cluster

SMALL_SCENE = Path(__file__).parent / "data" / "small_scene.yaml"
# Small chunks so that the 525-pose scene makes 9 IK + collision chunks and a few dozen edge chunks.
OPTIONS = ChunkOptions(pose_chunk_size=64, edge_chunk_size=256)


def assert_same_map(actual: GhaMap, expected: GhaMap):
    for name in ("poses", "configs", "subspace", "region", "pose_class", "edges"):
        a, b = getattr(actual, name), getattr(expected, name)
        assert a.dtype == b.dtype and a.shape == b.shape, name
        # Bitwise: NaN patterns equal and every float the same bytes.
        assert a.tobytes() == b.tobytes(), f"{name} differs from the serial build"
    # The IK slot masks (object updates use them) and the certified pieces of every stored edge, too.
    assert actual.ik_free_mask is not None and actual.ik_free_mask.tobytes() == expected.ik_free_mask.tobytes()
    assert (actual.edge_pieces is None) == (expected.edge_pieces is None)
    if expected.edge_pieces is not None:
        for a, b in zip(actual.edge_pieces, expected.edge_pieces):
            assert a.dtype == b.dtype and a.tobytes() == b.tobytes(), "edge pieces differ from the serial build"
    assert actual.metadata["statistics"]["subspace_costs"] == expected.metadata["statistics"]["subspace_costs"]
    assert actual.metadata["statistics"]["roots"] == expected.metadata["statistics"]["roots"]


@pytest.fixture(scope="module")
def serial_map():
    return GhaMap.build(SMALL_SCENE, progress=False)


@pytest.fixture(scope="module")
def crash_flag(tmp_path_factory):
    return tmp_path_factory.mktemp("crash") / "crash_once"


@pytest.fixture(scope="module")
def dask_client(crash_flag):
    # Workers inherit the environment when they are spawned (and when the nanny restarts one), so the
    # fault-injection flag path must be set before the cluster starts; the flag file itself exists only
    # inside the lost-worker test.
    previous = os.environ.get(CRASH_ONCE_ENVIRONMENT_VARIABLE)
    os.environ[CRASH_ONCE_ENVIRONMENT_VARIABLE] = str(crash_flag)
    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0", silence_logs=40
    )
    client = distributed.Client(cluster)
    yield client
    client.close()
    cluster.close()
    if previous is None:
        os.environ.pop(CRASH_ONCE_ENVIRONMENT_VARIABLE, None)
    else:
        os.environ[CRASH_ONCE_ENVIRONMENT_VARIABLE] = previous


def test_dask_local_cluster_build_equals_serial_build(serial_map, dask_client):
    assert len(dask_client.scheduler_info()["workers"]) == 2
    gha_map = GhaMap.build(SMALL_SCENE, progress=False, executor=dask_client, chunk_options=OPTIONS)
    assert_same_map(gha_map, serial_map)
    stats = gha_map.metadata["statistics"]
    assert stats["distributed"]["chunks_computed"]["candidates"] == 9  # ceil(525 / 64)
    assert stats["distributed"]["chunks_computed"]["edges"] >= stats["num_edge_checks"] / 256
    # The workers checked exactly the edge samples the serial build checked in-process.
    assert stats["num_edge_sample_checks"] == serial_map.metadata["statistics"]["num_edge_sample_checks"]
    assert stats["num_edge_checks"] == serial_map.metadata["statistics"]["num_edge_checks"]
    # Every wavefront run, the candidate pairs and the lifted graph's blocks ran on the cluster too.
    planner = stats["distributed"]["planner"]
    assert planner["chunks_computed"]["runs"] == stats["num_runs"] == serial_map.metadata["statistics"]["num_runs"]
    assert planner["chunks_computed"]["pairs"] == 9 and planner["chunks_computed"]["directed"] == 9


def test_worker_lost_mid_chunk_is_rerun_and_the_map_is_unchanged(serial_map, dask_client, crash_flag):
    pids_before = set(dask_client.run(os.getpid).values())
    crash_flag.write_text("the first worker to remove this file exits in the middle of its chunk")
    gha_map = GhaMap.build(SMALL_SCENE, progress=False, executor=dask_client, chunk_options=OPTIONS)
    assert not crash_flag.exists(), "no worker took the crash flag"
    assert_same_map(gha_map, serial_map)
    dask_client.wait_for_workers(2, timeout=60)
    pids_after = set(dask_client.run(os.getpid).values())
    assert pids_before - pids_after, "no worker process was lost"


def test_process_pool_rebuilt_after_a_lost_process_gives_the_same_map(serial_map, tmp_path, monkeypatch):
    flag = tmp_path / "crash_once"
    flag.write_text("crash")
    monkeypatch.setenv(CRASH_ONCE_ENVIRONMENT_VARIABLE, str(flag))  # inherited by the spawned workers
    executor = ProcessPoolMapExecutor(2)
    try:
        gha_map = GhaMap.build(SMALL_SCENE, progress=False, executor=executor, chunk_options=OPTIONS)
    finally:
        executor.close()
    assert not flag.exists()
    assert executor.num_pool_rebuilds == 1
    assert_same_map(gha_map, serial_map)


class _Interrupt(Exception):
    pass


def test_interrupted_build_resumes_from_finished_chunks_only(serial_map, dask_client, tmp_path):
    finished_first = []
    interrupt_after = 12  # 9 IK + collision chunks, then 3 edge chunks of the first planner round

    def interrupt(stage, name):
        finished_first.append(name)
        if len(finished_first) == interrupt_after:
            raise _Interrupt

    with pytest.raises(_Interrupt):
        GhaMap.build(
            SMALL_SCENE,
            progress=False,
            executor=dask_client,
            resume_dir=tmp_path,
            chunk_options=ChunkOptions(OPTIONS.pose_chunk_size, OPTIONS.edge_chunk_size, interrupt),
        )
    (build_directory,) = [path for path in tmp_path.iterdir() if path.is_dir()]
    on_disk = sorted(path.stem for path in build_directory.glob("*.npz"))
    assert on_disk == sorted(finished_first)
    assert sum(name.startswith("edges-") for name in on_disk) == 3

    computed_on_resume = []
    gha_map = GhaMap.build(
        SMALL_SCENE,
        progress=False,
        resume_dir=tmp_path,
        chunk_options=ChunkOptions(
            OPTIONS.pose_chunk_size, OPTIONS.edge_chunk_size, lambda stage, name: computed_on_resume.append(name)
        ),
    )
    assert_same_map(gha_map, serial_map)
    assert not set(computed_on_resume) & set(finished_first), "a finished chunk was computed again"
    distributed_stats = gha_map.metadata["statistics"]["distributed"]
    assert distributed_stats["chunks_loaded"] == {"candidates": 9, "edges": 3}
    assert sum(distributed_stats["chunks_computed"].values()) == len(computed_on_resume)
    # A third build finds every chunk and computes none.
    again = GhaMap.build(SMALL_SCENE, progress=False, resume_dir=tmp_path, chunk_options=OPTIONS)
    assert_same_map(again, serial_map)
    assert again.metadata["statistics"]["distributed"]["chunks_computed"] == {}


def test_chunk_store_keys_by_build_description_and_ignores_torn_files(tmp_path):
    store = ChunkStore(tmp_path, dict(scenario_hash="abc", seed=0))
    other_seed = ChunkStore(tmp_path, dict(scenario_hash="abc", seed=1))
    assert store.directory != other_seed.directory
    arrays = dict(free=np.array([True, False]), configs=np.arange(12.0).reshape(2, 6))
    store.save("edges-0", arrays)
    loaded = ChunkStore(tmp_path, dict(seed=0, scenario_hash="abc")).load("edges-0")  # key order irrelevant
    np.testing.assert_array_equal(loaded["free"], arrays["free"])
    np.testing.assert_array_equal(loaded["configs"], arrays["configs"])
    assert other_seed.load("edges-0") is None
    (store.directory / "edges-1.npz").write_bytes(b"PK\x03\x04 torn")
    assert store.load("edges-1") is None
    assert not list(store.directory.glob(".*.tmp")), "a temporary file was left behind"


def test_cli_map_resume_writes_the_serial_map_and_reuses_every_chunk(serial_map, tmp_path, capsys):
    from glfd_drake.cli import main

    arguments = [
        "map",
        str(SMALL_SCENE),
        "--quiet",
        "--resume",
        str(tmp_path / "build"),
        "--chunk-poses",
        "128",
        "--chunk-edges",
        "1024",
    ]
    assert main(arguments + ["-o", str(tmp_path / "first.npz")]) == 0
    assert "computed {'candidates': 5" in capsys.readouterr().out  # ceil(525 / 128)
    assert main(arguments + ["-o", str(tmp_path / "second.npz")]) == 0
    assert "computed {}, resumed {'candidates': 5" in capsys.readouterr().out
    for name in ("first.npz", "second.npz"):
        assert_same_map(GhaMap.load(tmp_path / name), serial_map)


def test_worker_refuses_a_scenario_that_hashes_differently_on_its_machine():
    from glfd_drake.errors import GlfdInputError
    from glfd_drake.gha.map_chunks import ScenarioSpec, worker_context
    from glfd_drake.scenario import load_scenario

    spec = ScenarioSpec.of(load_scenario(SMALL_SCENE))
    forged = ScenarioSpec(spec.yaml_text, "0" * 64, spec.label)
    with pytest.raises(GlfdInputError, match="hashes to"):
        worker_context(forged)


def test_any_process_pool_executor_the_caller_owns_gives_the_same_map(serial_map):
    import concurrent.futures
    import multiprocessing

    with concurrent.futures.ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn")) as pool:
        gha_map = GhaMap.build(
            SMALL_SCENE,
            progress=False,
            executor=pool,
            chunk_options=ChunkOptions(pose_chunk_size=256, edge_chunk_size=2048),
        )
    assert_same_map(gha_map, serial_map)
    assert gha_map.metadata["statistics"]["distributed"]["executor"] == "ProcessPoolExecutor"
