"""Ray for real: a local cluster of two nodes started with ``ray start``, a landscape and a Hydra sweep on it, and a
node killed in the middle of a landscape.

Each node is a ``ray start --block`` process of its own session (``start_new_session``) with a temp dir of its own,
so the test stops exactly the processes it started, by their session id, and never another user's Ray. The drivers
run in subprocesses, with ``RAY_ADDRESS`` or ``ray.init(address=...)``, as on a real cluster (docs/cluster.md).
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("ray")
if not sys.platform.startswith("linux"):
    pytest.skip("the nodes are found and stopped through /proc", allow_module_level=True)

RAY = Path(sys.executable).with_name("ray")
START_TIMEOUT_S = 60
# The objective of the landscapes below: an open-loop HalfCheetah trajectory on the MuJoCo engine (2,400
# parameters); a point is one 20 s episode, ~10 ms.
OBJECTIVE = 'TrajectoryObjective("HalfCheetah-v5", horizon_s=20, control_hz=20, engine="mujoco")'

# A sweep of two tiny jobs (as tests/test_app.py's): PPO and CMA-ES on the pendulum, 3 x 3 slices.
TINY_SWEEP = ["algo=ppo,cmaes", "env=pendulum", "horizon_s=2", "total_timesteps=1000", "+budgets.ppo=128",
              "landscape.resolution=3", "landscape.slices=2", "landscape.final_resolution=5", "progress=false"]

# The driver: the landscape evaluated in this process and on the cluster, both saved. Each chunk the cluster
# evaluates is logged (a hash of its points) in a file named by the node that ran it.
DRIVER = f'''
import hashlib, json, os, sys, time
import numpy as np
import ray
from landscape_gym.grid.planes import random_plane
from landscape_gym.grid.landscape import evaluate
from landscape_gym.objectives.base import Objective
from landscape_gym.objectives.trajectory import TrajectoryObjective

out, resolution, batch, nodes, how = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4]), sys.argv[5]


class Traced(Objective):
    """The objective, each call logged under the Ray node that made it."""

    def __init__(self, inner, folder):
        super().__init__(dim=inner.dim, center=inner.center, sense=inner.sense, name=inner.name, label=inner.label)
        self.inner, self.folder = inner, folder

    def metadata(self):
        return self.inner.metadata()

    def _evaluate(self, X):
        node = ray.get_runtime_context().get_node_id()
        with open(os.path.join(self.folder, node), "a") as fh:
            fh.write(hashlib.sha1(X.tobytes()).hexdigest() + "\\n")
        return self.inner(X)


f = {OBJECTIVE}
plane = random_plane(f.center, seed=1)
reference = evaluate(f, plane, extent=0.5, resolution=resolution, batch_size=batch)
if how == "init":  # else RAY_ADDRESS, which the backend reads
    ray.init(address=os.environ.pop("RAY_ADDRESS"), log_to_driver=False)
    while sum(n["Alive"] for n in ray.nodes()) < nodes:
        time.sleep(0.1)
os.makedirs(os.path.join(out, "trace"), exist_ok=True)
ls = evaluate(Traced(f, os.path.join(out, "trace")), plane, extent=0.5, resolution=resolution, batch_size=batch,
              backend="ray", chunk_dir=os.path.join(out, "chunks"))
dead = [n["NodeID"] for n in ray.nodes() if not n["Alive"]]
np.savez(os.path.join(out, "values.npz"), reference=reference.values, ray=ls.values)
with open(os.path.join(out, "run.json"), "w") as fh:
    json.dump({{"dead": dead, "evaluated_now": ls.metadata["n_evaluated_now"]}}, fh)
'''


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _session_pids(sid: int) -> list[int]:
    """The processes of session ``sid`` (a node: its ``ray start``, GCS, raylet, agents and Ray workers)."""
    pids = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except (OSError, IndexError):
            continue
        if int(fields[3]) == sid:
            pids.append(int(stat.parent.name))
    return pids


def _kill_session(sid: int) -> None:
    for pid in _session_pids(sid):
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


class LocalRayCluster:
    """Ray nodes on this machine, one CPU each: a head and any number of worker nodes, stopped by their pids."""

    def __init__(self) -> None:
        self.port = _free_port()
        self.address = f"127.0.0.1:{self.port}"
        self.nodes: dict[str, tuple[subprocess.Popen, Path]] = {}
        self.started: list[tuple[subprocess.Popen, Path]] = []
        # A dead node is declared dead after ~2 s instead of Ray's default ~15 s (5 failed health checks, 3 s apart).
        self.env = {**os.environ, "RAY_USAGE_STATS_ENABLED": "0", "RAY_health_check_period_ms": "500",
                    "RAY_health_check_timeout_ms": "1000", "RAY_health_check_failure_threshold": "3"}
        self.env.pop("RAY_ADDRESS", None)

    def _ports(self) -> list[str]:
        # Every port a node would take by default is given: two nodes on one host must not share one.
        return [f"--dashboard-agent-listen-port={_free_port()}", f"--dashboard-agent-grpc-port={_free_port()}",
                f"--metrics-export-port={_free_port()}", f"--runtime-env-agent-port={_free_port()}"]

    def launch(self, name: str) -> None:
        """Start node ``name`` (the first one is the head) without waiting for it; a worker node launched while the
        head is starting waits for it."""
        temp = Path(tempfile.mkdtemp(prefix=f"lg-ray-{name}-", dir="/tmp"))  # short: Ray's socket paths
        if not self.nodes:
            args = ["--head", f"--port={self.port}", "--include-dashboard=false",
                    f"--ray-client-server-port={_free_port()}", f"--dashboard-port={_free_port()}"]
        else:
            args = [f"--address={self.address}"]
        with open(temp / "start.log", "w") as log:
            proc = subprocess.Popen([str(RAY), "start", "--block", "--num-cpus=1", "--node-ip-address=127.0.0.1",
                                     f"--temp-dir={temp}", "--disable-usage-stats", *args, *self._ports()],
                                    stdout=log, stderr=subprocess.STDOUT, start_new_session=True, env=self.env)
        self.nodes[name] = (proc, temp)
        self.started.append((proc, temp))

    def wait(self, name: str) -> None:
        """Wait until node ``name`` has joined the cluster."""
        proc, temp = self.nodes[name]
        deadline = time.monotonic() + START_TIMEOUT_S
        while "Ray runtime started" not in (temp / "start.log").read_text():
            if proc.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"ray node {name} did not start:\n{(temp / 'start.log').read_text()[-3000:]}")
            time.sleep(0.1)

    def start(self, *names: str) -> None:
        """Start the nodes ``names`` at once and wait until they have all joined."""
        for name in names:
            self.launch(name)
        for name in names:
            self.wait(name)

    def alive(self, name: str) -> bool:
        """Whether node ``name`` was started and its ``ray start`` still runs."""
        return name in self.nodes and self.nodes[name][0].poll() is None

    def kill(self, name: str) -> None:
        """SIGKILL every process of node ``name``: the node dies as a machine that fails would."""
        proc, _ = self.nodes[name]
        _kill_session(proc.pid)
        proc.wait(timeout=30)

    def node_id(self, name: str) -> str:
        """The Ray node id of node ``name`` (from its raylet's command line)."""
        proc, _ = self.nodes[name]
        for pid in _session_pids(proc.pid):
            try:
                args = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
            except OSError:
                continue
            for arg in args:
                if arg.startswith(b"--node_id="):
                    return arg.split(b"=", 1)[1].decode()
        raise RuntimeError(f"no raylet found for ray node {name}")

    def worker_logs(self, name: str) -> str:
        """What the Ray worker processes of node ``name`` printed."""
        _, temp = self.nodes[name]
        return "".join(p.read_text(errors="replace") for p in temp.glob("session_*/logs/worker-*.out"))

    def stop(self) -> None:
        """SIGTERM each node's ``ray start`` (it stops its processes), then SIGKILL what is left; remove the dirs."""
        for proc, _ in self.started:
            if proc.poll() is None:
                proc.terminate()
        for proc, temp in reversed(self.started):
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                pass
            _kill_session(proc.pid)
            if proc.poll() is None:
                proc.wait(timeout=30)
            shutil.rmtree(temp, ignore_errors=True)


@pytest.fixture(scope="module")
def _cluster():
    if not RAY.exists():
        pytest.skip(f"no `ray` command next to {sys.executable}")
    c = LocalRayCluster()
    try:
        c.start("head", "worker")
        yield c
    finally:
        c.stop()


@pytest.fixture
def cluster(_cluster):
    """The cluster of the module with its two nodes (the worker node started again if a test killed it)."""
    if not _cluster.alive("worker"):
        _cluster.start("worker")
    return _cluster


def _driver(cluster: LocalRayCluster, out: Path, resolution: int, batch: int, nodes: int, how: str) -> subprocess.Popen:
    (out / "driver.py").write_text(DRIVER)
    env = {**os.environ, "RAY_ADDRESS": cluster.address}
    return subprocess.Popen([sys.executable, str(out / "driver.py"), str(out), str(resolution), str(batch), str(nodes),
                             how], cwd=out, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def _finish(proc: subprocess.Popen, timeout: float = 240) -> str:
    try:
        output, _ = proc.communicate(timeout=timeout)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, output[-4000:]
    return output


def test_the_ray_launcher_config_connects_to_a_running_cluster():
    pytest.importorskip("hydra_plugins.hydra_ray_launcher")
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra

    from landscape_gym.cli.config import register_configs

    register_configs()
    GlobalHydra.instance().clear()
    try:
        with initialize_config_module(config_module="landscape_gym.conf", version_base="1.3"):
            cfg = compose("config", overrides=["hydra/launcher=ray_cluster"], return_hydra_config=True)
    finally:
        GlobalHydra.instance().clear()
    ray_cfg = cfg.hydra.launcher.ray
    assert cfg.hydra.launcher._target_ == "hydra_plugins.hydra_ray_launcher.ray_launcher.RayLauncher"
    # No object store size: Ray refuses one when it connects to a running cluster (the plugin's default is 75 MiB).
    assert ray_cfg.init.address == "auto" and "object_store_memory" in ray_cfg.init
    assert ray_cfg.init.object_store_memory is None
    assert ray_cfg.remote.num_cpus == 1 and ray_cfg.remote.max_retries == 3


@pytest.mark.slow
def test_a_landscape_on_two_nodes_equals_the_in_process_one(cluster, tmp_path):
    out = _finish(_driver(cluster, tmp_path, resolution=9, batch=8, nodes=2, how="env"))
    values = np.load(tmp_path / "values.npz")
    np.testing.assert_array_equal(values["ray"], values["reference"])  # bit for bit
    traces = {p.name: p.read_text().split() for p in (tmp_path / "trace").iterdir()}
    assert len(traces) == 2, (traces, out[-2000:])  # both nodes evaluated chunks
    assert sum(map(len, traces.values())) == 11  # 81 points, 8 a chunk: each of the 11 chunks once


@pytest.mark.slow
def test_a_hydra_sweep_through_the_ray_launcher_runs_its_jobs_on_both_nodes(cluster, tmp_path):
    pytest.importorskip("hydra_plugins.hydra_ray_launcher")
    sweep = tmp_path / "sweep"
    out = subprocess.run([sys.executable, "-m", "landscape_gym.cli.run", "-m", "hydra/launcher=ray_cluster",
                          f"hydra.launcher.ray.init.address={cluster.address}", *TINY_SWEEP,
                          f"hydra.sweep.dir={sweep}"], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    assert "Ray Launcher is launching 2 jobs" in out.stdout + out.stderr
    rows = list(csv.DictReader((sweep / "summary.csv").open()))
    assert sorted(r["algo"] for r in rows) == ["cmaes", "ppo"] and all(r["status"] == "done" for r in rows), rows
    for r in rows:
        summary = json.loads((sweep / r["job"] / "summary.json").read_text())
        assert summary["algo"] == r["algo"] and (sweep / r["job"] / "final_landscape.npz").exists()
    # One CPU a node, one CPU a job: the two jobs ran at once, one on each node.
    for node in ("head", "worker"):
        assert "landscape-gym: done in" in cluster.worker_logs(node), node


@pytest.mark.slow
def test_a_node_killed_mid_landscape_loses_nothing(cluster, tmp_path):
    """Ray runs the chunks of the dead node again (``max_retries``): the landscape completes, bit for bit."""
    doomed = cluster.node_id("worker")
    proc = _driver(cluster, tmp_path, resolution=15, batch=16, nodes=2, how="init")
    try:
        # Kill the node as soon as it has begun a chunk (~0.2 s of work): that chunk is lost with it.
        trace = tmp_path / "trace" / doomed
        deadline = time.monotonic() + 120
        while not (trace.exists() and trace.read_text()):
            assert proc.poll() is None and time.monotonic() < deadline, "the node never began a chunk"
            time.sleep(0.005)
        cluster.kill("worker")
    finally:
        out = _finish(proc)
    values = np.load(tmp_path / "values.npz")
    np.testing.assert_array_equal(values["ray"], values["reference"])
    run = json.loads((tmp_path / "run.json").read_text())
    assert doomed in run["dead"] and run["evaluated_now"] == 225, (run, out[-2000:])
    traces = {p.name: set(p.read_text().split()) for p in (tmp_path / "trace").iterdir()}
    lost = traces.pop(doomed)
    # The chunk the node had begun was evaluated again on the head; every chunk was evaluated.
    assert lost & set().union(*traces.values()), (lost, traces)
    assert len(set().union(lost, *traces.values())) == 15
