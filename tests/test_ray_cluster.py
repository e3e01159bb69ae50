"""A collection on a two-node Ray cluster started on this machine (`ray.cluster_utils.Cluster`: a head and a
second node, each its own raylet and object store) gives the local dataset bit for bit: the driver is
`workbench collect --backend ray --address HEAD`, a separate process joining the cluster as a user's would.

The head has no CPUs for tasks (as a cluster's head often has not) and the second node two, so Ray can place every
one-CPU trial task on the second node only: the trials run on another node than the driver's, the runner and the
results cross between the two object stores."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from workbench.data.dataset import collect
from workbench.data.schema import read_dataset

pytestmark = [pytest.mark.slow, pytest.mark.ray]

REPO = Path(__file__).resolve().parents[1]
OBJECTS = "golf_ball,tennis_ball"
#: The dataset's wall-clock columns: they differ between any two runs.
TIMING = ["wall_time_s", "step_time_s"]
#: Bounds for a slow, busy 2-core machine (at load 10 the cluster came up in 55 s and this collection ran in 44 s).
START_TIMEOUT_S = 300
COLLECT_TIMEOUT_S = 900


#: Ray gives a starting node a fixed 30 s to register with the cluster (ray/_private/node.py: it polls
#: `ray._private.services.get_node` until then); on this 2-core machine at load 20-30 the head missed it in 8 of 11
#: starts. The test's nodes poll for REGISTRATION_TIMEOUT_S instead, and a start that still fails is cleaned up and
#: tried again, this many times. (At load 25-30 a raylet also gave up waiting for its metrics agent's port file, some
#: 35 s after it started, and the test could not start a cluster at all; at load 10 one came up in 55 s.)
START_ATTEMPTS = 2
REGISTRATION_TIMEOUT_S = 300


def _patient_get_node(get_node):
    """`get_node` retried until the node is registered or REGISTRATION_TIMEOUT_S have passed."""

    def patient(*args, **kwargs):
        deadline = time.monotonic() + REGISTRATION_TIMEOUT_S
        while True:
            try:
                return get_node(*args, **kwargs)
            except RuntimeError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.5)

    return patient


def _descendants() -> set[int]:
    """The process ids of this process's children and their children (/proc: Linux)."""
    parents: dict[int, int] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:  # the process ended while being read
            continue
        parents[int(stat.parent.name)] = int(fields[1])
    found, frontier = set(), {os.getpid()}
    while frontier:
        frontier = {pid for pid, ppid in parents.items() if ppid in frontier} - found
        found |= frontier
    return found


def _start_cluster():
    from ray.cluster_utils import Cluster

    for attempt in range(1, START_ATTEMPTS + 1):
        before = _descendants()
        # no dashboard: its start-up competes for the 30 s. No token: Cluster would otherwise write one into
        # ~/.ray; every port is on the loopback address
        c = Cluster(initialize_head=False, enable_token_auth=False)
        try:
            c.add_node(num_cpus=0, node_ip_address="127.0.0.1", include_dashboard=False)
            c.add_node(num_cpus=2, node_ip_address="127.0.0.1")
            c.wait_for_nodes(timeout=START_TIMEOUT_S)
            return c
        except Exception as exc:
            if "timed out during startup" not in str(exc) or attempt == START_ATTEMPTS:
                c.shutdown()
                raise
            c.shutdown()
            # the node that missed its 30 s is not the cluster's yet: its processes are this test's own children
            for pid in _descendants() - before:
                try:
                    os.kill(pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass


@pytest.fixture
def cluster():
    """A head node (no CPUs for tasks) and a second node (2 CPUs), on 127.0.0.1; shut down whatever the test did."""
    ray = pytest.importorskip("ray")
    import ray._private.services as services

    get_node = services.get_node
    services.get_node = _patient_get_node(get_node)
    try:
        c = _start_cluster()
    finally:
        services.get_node = get_node
    try:
        yield c
    finally:
        if ray.is_initialized():
            ray.shutdown()
        c.shutdown()


def _cpus_by_node(address: str) -> list[float]:
    """The CPUs of each live node of the cluster, as Ray sees them."""
    import ray

    ray.init(address=address, log_to_driver=False)
    try:
        return sorted(node["Resources"].get("CPU", 0.0) for node in ray.nodes() if node["Alive"])
    finally:
        ray.shutdown()


def test_a_collection_on_two_ray_nodes_equals_the_serial_one(cluster, tmp_path):
    assert _cpus_by_node(cluster.address) == [0.0, 2.0]  # two nodes; the trials can run on the second only
    out = tmp_path / "ray" / "d.parquet"
    argv = [sys.executable, "-m", "workbench.commands.cli", "collect", "--objects", OBJECTS, "--trials", "1",
            "--out", str(out), "--backend", "ray", "--address", cluster.address, "--seed", "3", "--no-progress"]
    run = subprocess.run(argv, cwd=REPO, env=dict(os.environ), capture_output=True, text=True,
                         timeout=COLLECT_TIMEOUT_S)
    assert run.returncode == 0, run.stderr
    assert "4 trials (ok" in run.stdout and "0 resumed, 4 run" in run.stdout, run.stdout

    on_ray = read_dataset(out)
    serial = collect(objects=OBJECTS, trials=1, out=tmp_path / "serial" / "d.parquet", workers=1, seed=3,
                     progress=False)
    assert len(serial) == 4
    pd.testing.assert_frame_equal(on_ray.drop(columns=TIMING), serial.drop(columns=TIMING))
