"""Runs on a real two-node Ray cluster (a head and one worker node, each started with
``ray start`` as an operator would, on this machine): results as local runs give them,
SIGTERM as locally, failed runs counted and the exit non-zero. Marked ``cluster``; run
by ``make test`` whenever Ray is installed (it is in the dev extra)."""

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

import numpy as np
import pytest

pytest.importorskip("ray")
pytestmark = pytest.mark.cluster

ROOT = Path(__file__).parents[1]
RAY = str(Path(sys.executable).with_name("ray"))


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _finished_runs(out: Path) -> list[Path]:
    """The stored runs under ``out``: final names only (pathlib's glob also matches the
    hidden ``.name.PID-N.partial.npz`` a writer is filling, removed if it is stopped)."""
    return [p for p in (out / "runs").glob("*.npz") if not p.name.startswith(".")]


def _alive_nodes(address: str) -> int:
    code = (
        f"import logging, ray; ray.init(address={address!r}, logging_level=logging.ERROR)\n"
        "print(sum(n['Alive'] for n in ray.nodes()))"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    return int(p.stdout.strip() or 0)


def _token_auth() -> dict[str, str]:
    """The environment an operator gives every node and client of a cluster: Ray 2.52 has
    token authentication, and from 2.61 on every cluster requires it (a token generated
    once, the same on every node and in the process that connects)."""
    import ray

    major, minor = (int(v) for v in ray.__version__.split(".")[:2])
    if (major, minor) < (2, 52):
        return {}
    import secrets

    return {"RAY_AUTH_MODE": "token", "RAY_AUTH_TOKEN": secrets.token_hex(32)}


@pytest.fixture(scope="module")
def cluster() -> Iterator[str]:
    """``host:port`` of a head (1 CPU) and a worker node (1 CPU); stopped afterwards."""
    auth = _token_auth()
    saved = {k: os.environ.get(k) for k in auth}
    os.environ.update(auth)  # the nodes, this process and the CLI it starts share the token
    if auth:  # a local Ray run earlier in this process (another test file on this worker)
        # cached "no token": read the cluster's afresh
        from ray._private.authentication_test_utils import reset_auth_token_state

        reset_auth_token_state()
    port = _free_port()
    temp = Path(tempfile.mkdtemp(prefix="rayc", dir="/tmp"))  # short: Ray's socket paths
    common = ["--node-ip-address", "127.0.0.1", "--num-cpus", "1", "--block"]
    log = (temp / "nodes.log").open("w")
    head = subprocess.Popen([RAY, "start", "--head", "--port", str(port), "--include-dashboard",
                             "false", "--temp-dir", str(temp), *common], stdout=log, stderr=log)  # fmt: skip
    nodes = [head]
    address = f"127.0.0.1:{port}"
    try:
        deadline = time.time() + 90
        while time.time() < deadline:
            try:
                socket.create_connection(("127.0.0.1", port), timeout=1).close()
                break
            except OSError:
                time.sleep(0.5)
        nodes.append(subprocess.Popen([RAY, "start", "--address", address, *common], stdout=log,
                                      stderr=log))  # fmt: skip
        while time.time() < deadline and _alive_nodes(address) < 2:
            time.sleep(1)
        assert _alive_nodes(address) == 2, (temp / "nodes.log").read_text()[-3000:]
        yield address
    finally:
        for node in reversed(nodes):
            node.send_signal(signal.SIGTERM)
        for node in nodes:
            try:
                node.wait(timeout=60)
            except subprocess.TimeoutExpired:
                node.kill()
        log.close()
        shutil.rmtree(temp, ignore_errors=True)
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
        if auth:  # this process cached the cluster's token: forget it (as Ray's own tests do),
            # or a local Ray started later in this process would be refused
            from ray._private.authentication_test_utils import reset_auth_token_state

            reset_auth_token_state()


def _paper(out: Path, *flags: str) -> list[str]:
    return [sys.executable, "-m", "scenarios.cli", "paper", "--quick", "--only", "fig4",
            "--out", str(out), *flags]  # fmt: skip


def test_runs_on_the_cluster_are_the_local_runs(cluster: str, tmp_path: Path) -> None:
    from scenarios.paper.reproduce import reproduce
    from tests.test_paper import tiny_configs

    cfgs = tiny_configs(tmp_path / "cfg", episodes=80, reversal=30)
    local, remote = tmp_path / "local", tmp_path / "cluster"
    reproduce(local, quick=True, only="fig4,fig8", progress=False, video=False, config_dir=cfgs)
    reproduce(remote, quick=True, only="fig4,fig8", backend="ray", address=cluster,
              progress=False, video=False, config_dir=cfgs)  # fmt: skip
    files = sorted(p.name for p in (local / "runs").glob("*.npz"))
    assert files and files == sorted(p.name for p in (remote / "runs").glob("*.npz"))
    for name in files:
        with np.load(local / "runs" / name) as x, np.load(remote / "runs" / name) as y:
            for k in x.files:
                if k != "seconds":
                    assert np.array_equal(x[k], y[k]), (name, k)
    for csv in ("fig4.csv", "fig8.csv"):
        assert (local / csv).read_bytes() == (remote / csv).read_bytes()


def test_sigterm_on_the_cluster_stops_as_locally(cluster: str, tmp_path: Path) -> None:
    out = tmp_path / "p"
    proc = subprocess.Popen(_paper(out, "--backend", "ray", "--address", cluster), cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
    deadline = time.time() + 240
    while time.time() < deadline and not _finished_runs(out) and proc.poll() is None:
        time.sleep(0.2)
    assert proc.poll() is None, proc.communicate()
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert err.strip().splitlines()[-1] == (
        f"robotsim: interrupted by SIGTERM; finished runs are kept in {out}: rerun the same "
        "command to resume"
    ), err
    assert "Traceback" not in err and "Stack trace" not in err and "*** " not in err, err
    kept = len(_finished_runs(out))
    assert kept >= 1
    again = subprocess.run(_paper(out, "--backend", "ray", "--address", cluster), cwd=ROOT,
                           capture_output=True, text=True, timeout=600)  # fmt: skip
    assert again.returncode == 0, again.stderr
    assert len(_finished_runs(out)) == 6


FAILING = '''
from scenarios.runs import backends

real = backends._safe_execute


def failing(spec, initial=None):
    """Fails the seed-1 runs on the cluster's workers."""
    if spec.seed == 1:
        raise RuntimeError("boom on a worker")
    return real(spec, initial)
'''


def test_failed_runs_on_the_cluster_exit_1_with_their_count(
    cluster: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import importlib.util

    from ray import cloudpickle  # Ray's own copy pickles the tasks

    import scenarios.runs.backends as R
    from scenarios.cli import main

    path = tmp_path / "robotsim_failing_runs.py"
    path.write_text(FAILING)
    spec = importlib.util.spec_from_file_location("robotsim_failing_runs", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    cloudpickle.register_pickle_by_value(module)  # the workers cannot import it: sent whole
    monkeypatch.setattr(R, "_safe_execute", module.failing)
    out = tmp_path / "p"
    try:
        code = main(["paper", "--quick", "--only", "fig4", "--backend", "ray", "--address",
                     cluster, "--out", str(out)])  # fmt: skip
    finally:
        cloudpickle.unregister_pickle_by_value(module)
        del sys.modules[spec.name]
    err = capsys.readouterr().err
    assert code == 1, err[-3000:]
    assert "robotsim: error: 2 of 6 runs failed (the last: RuntimeError: boom on a worker)" in err
    assert f"the 4 others are stored in {out}; rerun the same command to retry" in err
    assert len(list((out / "runs").glob("*.npz"))) == 4 and (out / "verdicts.json").exists()
    assert os.environ.get("RAY_ADDRESS") is None  # nothing left pointing at the cluster
