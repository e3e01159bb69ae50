"""Scaling out (issue 27): the same seed gives the same dataset serially, with two worker processes, on a local Ray
instance and on a two-node Ray cluster started on this machine, bit for bit.

The collection is small and real: 2 objects x 2 trials x 1 condition of the real trial, one of the objects from a
user catalog, so the catalog has to reach every worker (processes, local Ray and the cluster's nodes) as well.

Everything Ray runs in subprocesses of its own, never in the pytest process. A two-node test written before
(`git show c185de9`) started its cluster in the pytest process with `ray.cluster_utils.Cluster` and hung in a
fresh-clone CI run: the driver's `ray.init(address=...)` waited in `Node._init_gcs_client` for over 8 minutes. What
that process shared with the rest of the run is what this test leaves out: an earlier in-process `ray.init` of the
same pytest process (test_dataset.py's local Ray test runs before it), Ray's default /tmp/ray (its session
folders and `ray_current_cluster`, read by `address="auto"`), the `RAY_*` variables of the environment
(`RAY_ADDRESS`, and `RAY_AUTH_MODE`, which `Cluster` sets in the pytest process; a token in ~/.ray/auth_token
makes the mode matter), Ray's default ports, and Ray's fixed 30 s for a starting node to register (at load 20-30
the head missed it in 8 of 11 starts). Which of these made it hang was not pinned down (it did not recur
here); this test takes all of them out:

- each node is `ray start --block` in a process session of its own, with its own temp dir, explicit ports that
  were free a moment before, authentication disabled, no dashboard, and every inherited `RAY_*` variable removed;
  a node waits for its registration for REGISTRATION_TIMEOUT_S instead of 30 s (this file run as a script: Ray's
  command line with `services.get_node` retried);
- the drivers are `workbench collect --backend ray --address HEAD` and, for the local instance, `workbench collect
  --backend ray` with a `RAY_TMPDIR` of its own: each a process of its own, with the same kind of environment;
- every wait has a bound and fails with what was waited for and the tail of that process's log;
- teardown stops only the processes this test started, each in a session of its own: SIGTERM to each `ray start
  --block` (which stops its node's processes; SIGINT to a collector), then SIGKILL to that process group, whatever
  is left of it.

The collections overlap (the local Ray one runs from the start, the serial and parallel ones in this process while
the nodes start): Ray's start-ups spend much of their time waiting, and the test's time is what CI pays for.

The head has no CPUs for tasks and the second node two, so Ray can run the one-CPU trial tasks on the second node
only: the trials run on another node than the head's, the runner and the results cross between two object stores.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import pandas as pd
import pytest

from fingerprint import TIMINGS, differences, frame_fingerprint
from test_user_catalog import user_catalog
from workbench.data.dataset import collect, read_dataset

pytestmark = [pytest.mark.slow, pytest.mark.ray]

REPO = Path(__file__).resolve().parents[1]
OBJECTS = "my_plum,plum"
TRIALS = 2
CONDITIONS = "benchmark"
SEED = 3
#: Bounds for a slow, busy 2-core machine; none of them is what makes the test pass.
START_TIMEOUT_S = 300
REGISTRATION_TIMEOUT_S = 240
COLLECT_TIMEOUT_S = 600
STOP_TIMEOUT_S = 30
#: What `ray start --block` prints once its node is up and registered with the cluster.
STARTED = "This command will now block"


def _free_ports(n: int) -> list[int]:
    """`n` distinct TCP ports that were free on this machine a moment ago."""
    sockets = [socket.socket() for _ in range(n)]
    try:
        for s in sockets:
            s.bind(("", 0))
        return [s.getsockname()[1] for s in sockets]
    finally:
        for s in sockets:
            s.close()


def _ray_env(temp_dir: Path) -> dict[str, str]:
    """This process's environment without its `RAY_*` variables, for a Ray process of this test only."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("RAY_")}
    env.update(
        RAY_TMPDIR=str(temp_dir),  # a local instance's temp dir and where `address="auto"` would look
        RAY_AUTH_MODE="disabled",  # whatever ~/.ray holds: every process of this test agrees on the mode
        RAY_USAGE_STATS_ENABLED="0",
        RAY_GRACEFUL_SHUTDOWN_DRAIN_TIMEOUT_S="0",  # a test node has nothing to drain: stop at once
        # the workers import workbench and the test modules from this checkout, however it is installed
        PYTHONPATH=os.pathsep.join(p for p in (str(REPO), str(REPO / "tests"), env.get("PYTHONPATH")) if p),
    )
    return env


def _tail(path: Path, lines: int = 30) -> str:
    try:
        return "\n".join(path.read_text(errors="replace").splitlines()[-lines:])
    except OSError:
        return "(no log)"


class _Node:
    """One `ray start --block` process (this file run as a script), its log and its process group."""

    def __init__(self, name: str, argv: list[str], *, env: dict[str, str], log: Path):
        self.name, self.log = name, log
        with log.open("w") as out:
            self.process = subprocess.Popen([sys.executable, __file__, "start", *argv, "--block"], env=env,
                                            cwd=log.parent, stdout=out, stderr=subprocess.STDOUT,
                                            start_new_session=True)  # fmt: skip

    def wait_started(self, deadline: float) -> None:
        """Return once the node says it is up; fail with its log if it exits or the deadline passes."""
        while STARTED not in self.log.read_text(errors="replace"):
            if self._exited():
                pytest.fail(f"the Ray {self.name} node exited before it started; its log ({self.log}) ends:\n"
                            f"{_tail(self.log)}")  # fmt: skip
            if time.monotonic() > deadline:
                pytest.fail(f"the Ray {self.name} node did not start within {START_TIMEOUT_S} s; its log "
                            f"({self.log}) ends:\n{_tail(self.log)}")  # fmt: skip
            time.sleep(0.2)

    def _exited(self) -> bool:
        return _exited(self.process)

    def stop(self) -> None:
        """SIGTERM to `ray start` (it stops its node's processes), then SIGKILL to whatever is left of its group."""
        _end_group(self.process, signal.SIGTERM)


def _exited(process: subprocess.Popen) -> bool:
    """Whether the process has exited, leaving it unreaped: while it is a zombie its process id, which names its
    process group, cannot be reused, so `_end_group` signals that group and no other."""
    return os.waitid(os.P_PID, process.pid, os.WEXITED | os.WNOHANG | os.WNOWAIT) is not None


def _end_group(process: subprocess.Popen, first: signal.Signals) -> None:
    """Send `first` to a process this test started in a session of its own, give it STOP_TIMEOUT_S to exit, then
    SIGKILL its process group (what is left of it: the processes it started) and reap it. Idempotent."""
    if process.returncode is not None:
        return
    if not _exited(process):
        process.send_signal(first)
        deadline = time.monotonic() + STOP_TIMEOUT_S
        while not _exited(process) and time.monotonic() < deadline:
            time.sleep(0.1)
    try:
        os.killpg(process.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    process.wait()


def _node_ports(ports: list[int]) -> list[str]:
    names = ("--node-manager-port", "--object-manager-port", "--dashboard-agent-listen-port",
             "--dashboard-agent-grpc-port", "--runtime-env-agent-port", "--metrics-export-port")  # fmt: skip
    return [arg for name, port in zip(names, ports, strict=True) for arg in (name, str(port))]


class TwoNodeCluster:
    """A Ray head (started at once) and a second node (started by `start_second`) on this machine.

    Starting in steps lets the test collect while the nodes start. `stop` ends every process it started.

    Attributes:
        address: the head's address, for `--address`.
        env: the environment of every Ray process of this cluster, its drivers' too.
    """

    def __init__(self, *, head_cpus: int, second_cpus: int):
        self.temp_dir = Path(tempfile.mkdtemp(prefix="wb-ray-", dir="/tmp"))  # short: socket paths fit 107 bytes
        self.env = _ray_env(self.temp_dir)
        self._ports = _free_ports(15)
        self.address = f"127.0.0.1:{self._ports[0]}"
        self._second_cpus = second_cpus
        self._deadline = time.monotonic() + START_TIMEOUT_S
        self.nodes = [_Node("head", ["--head", "--port", str(self._ports[0]),
                                     "--ray-client-server-port", str(self._ports[1]),
                                     "--dashboard-port", str(self._ports[2]), "--include-dashboard=false",
                                     "--num-cpus", str(head_cpus), *_node_ports(self._ports[3:9]), *self._common()],
                            env=self.env, log=self.temp_dir / "head.log")]  # fmt: skip

    def _common(self) -> list[str]:
        return ["--node-ip-address", "127.0.0.1", "--num-gpus", "0", "--temp-dir", str(self.temp_dir),
                "--disable-usage-stats"]  # fmt: skip

    def start_second(self) -> None:
        """Wait for the head to be up, then launch the second node (it joins the head's address)."""
        self.nodes[0].wait_started(self._deadline)
        self.nodes.append(_Node("second", ["--address", self.address, "--num-cpus", str(self._second_cpus),
                                           *_node_ports(self._ports[9:15]), *self._common()],
                                env=self.env, log=self.temp_dir / "second.log"))  # fmt: skip

    def wait_ready(self) -> None:
        """Wait for both nodes to be up and registered."""
        if len(self.nodes) < 2:
            self.start_second()
        for node in self.nodes:
            node.wait_started(self._deadline)

    def stop(self) -> None:
        """Stop the nodes (the second first) and remove the cluster's temp dir."""
        try:
            for node in reversed(self.nodes):
                node.stop()
        finally:
            shutil.rmtree(self.temp_dir, ignore_errors=True)


@pytest.fixture
def cluster() -> Iterator[TwoNodeCluster]:
    """A head with no CPUs for tasks and a second node with two, on 127.0.0.1; the head is starting."""
    pytest.importorskip("ray")
    c = TwoNodeCluster(head_cpus=0, second_cpus=2)
    try:
        yield c
    finally:
        c.stop()


class _Collection:
    """`workbench collect` of this test's small collection in a process (and session) of its own, started at once.

    Attributes:
        out: the dataset it writes.
    """

    def __init__(self, out: Path, *, catalog: Path, env: dict[str, str], options: list[str]):
        self.out = out
        out.parent.mkdir(parents=True, exist_ok=True)
        self.argv = [sys.executable, "-m", "workbench.commands.cli", "collect", "--objects", OBJECTS,
                     "--trials", str(TRIALS), "--conditions", CONDITIONS, "--seed", str(SEED),
                     "--catalog", str(catalog), "--out", str(out), "--no-progress", *options]  # fmt: skip
        self.log = out.with_name("collect.log")
        with self.log.open("w") as log:
            self.process = subprocess.Popen(self.argv, cwd=REPO, env=env, stdout=log, stderr=subprocess.STDOUT,
                                            start_new_session=True)  # fmt: skip
        self._deadline = time.monotonic() + COLLECT_TIMEOUT_S

    def result(self) -> pd.DataFrame:
        """Wait for it (at most COLLECT_TIMEOUT_S from its start) and read its dataset; fail with its output."""
        what = " ".join(self.argv[3:])
        while not _exited(self.process):
            if time.monotonic() > self._deadline:
                self.stop()
                pytest.fail(f"{what} did not finish within {COLLECT_TIMEOUT_S} s; its output ends:\n"
                            f"{_tail(self.log)}")  # fmt: skip
            time.sleep(0.2)
        self.stop()
        output = self.log.read_text(errors="replace")
        assert self.process.returncode == 0, f"{what} failed (status {self.process.returncode}):\n{output}"
        n = 2 * TRIALS
        assert f"{n} trials (ok" in output and f"0 resumed, {n} run" in output, output
        return read_dataset(self.out)

    def stop(self) -> None:
        """SIGINT (a collector stops as after Ctrl-C), then SIGKILL to what is left of its session's group."""
        _end_group(self.process, signal.SIGINT)


def _assert_same_dataset(expected: pd.DataFrame, actual: pd.DataFrame, what: str) -> None:
    """The same rows, columns and bits (NaN equal to NaN), the wall-clock timing columns left out."""
    diff = differences(frame_fingerprint(expected), frame_fingerprint(actual))
    assert not diff, f"{what} differs from the serial dataset:\n" + "\n".join(diff)
    columns = [c for c in expected.columns if c not in TIMINGS]
    pd.testing.assert_frame_equal(expected[columns], actual[columns], check_exact=True)  # a readable diff too


@pytest.fixture
def local_ray(tmp_path) -> Iterator[Path]:
    """A temp dir for a local Ray instance (its `RAY_TMPDIR`), removed afterwards."""
    folder = Path(tempfile.mkdtemp(prefix="wb-ray-", dir="/tmp"))
    try:
        yield folder
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def test_the_same_seed_gives_the_same_dataset_serial_parallel_local_ray_and_two_node_ray(cluster, local_ray,
                                                                                           tmp_path):  # fmt: skip
    catalog = user_catalog(tmp_path / "cat")
    # Ray's start-ups wait a lot (polls, registrations): the four collections overlap so that the 2 cores stay busy
    on_ray = _Collection(tmp_path / "ray" / "d.parquet", catalog=catalog, env=_ray_env(local_ray),
                         options=["--backend", "ray", "--workers", "2"])  # fmt: skip
    try:
        common = dict(objects=OBJECTS, trials=TRIALS, conditions=CONDITIONS, seed=SEED, progress=False,
                      catalog=catalog)  # fmt: skip
        serial = collect(out=tmp_path / "serial" / "d.parquet", workers=1, **common)
        assert len(serial) == 2 * TRIALS and set(serial["object"]) == {"my_plum", "plum"}
        assert set(serial["status"]) == {"ok"}, serial[["object", "status", "message"]]
        cluster.start_second()
        parallel = collect(out=tmp_path / "parallel" / "d.parquet", workers=2, **common)
        _assert_same_dataset(serial, parallel, "the dataset of 2 worker processes")
        cluster.wait_ready()
        two_nodes = _Collection(tmp_path / "cluster" / "d.parquet", catalog=catalog, env=cluster.env,
                                options=["--backend", "ray", "--address", cluster.address]).result()  # fmt: skip
        _assert_same_dataset(serial, two_nodes, "the two-node Ray cluster's dataset")
        _assert_same_dataset(serial, on_ray.result(), "the local Ray instance's dataset")
    finally:
        on_ray.stop()
    for out in (tmp_path / "parallel", tmp_path / "cluster", tmp_path / "ray"):  # the user catalog reached them all
        manifest = read_dataset(out / "d.parquet").attrs["workbench"]
        assert manifest["config"]["catalog"] == serial.attrs["workbench"]["config"]["catalog"]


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


if __name__ == "__main__":
    # Ray's own command line (`ray start ...`), with a node's registration waited for REGISTRATION_TIMEOUT_S
    # rather than Ray's fixed 30 s (ray/_private/node.py polls `services.get_node` for that long, then gives up).
    import ray._private.services as services
    from ray.scripts.scripts import main

    from ray._private.utils import set_kill_on_parent_death_linux

    set_kill_on_parent_death_linux()  # a node does not outlive the test that started it (its processes share fate)
    services.get_node = _patient_get_node(services.get_node)
    sys.argv[0] = "ray"
    sys.exit(main())
