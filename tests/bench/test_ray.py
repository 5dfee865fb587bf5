"""The same sweep on a local Ray cluster gives the records a serial run gives."""

from __future__ import annotations

import warnings

import pytest
from bench_helpers import tiny

from baselines.controllers import RandomController, ScriptController
from baselines.runner import evaluate

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    ray = pytest.importorskip("ray")


def test_ray_backend_equals_serial():
    controllers = [ScriptController("hcp"), RandomController()]
    scenes = [tiny(max_cycles=200)]
    serial = evaluate(controllers, scenes, seeds=[0, 1])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # Ray's own start-up warnings are not ours
        distributed = evaluate(controllers, scenes, seeds=[0, 1], workers=2, backend="ray")
    assert distributed == serial
    assert not ray.is_initialized()  # a cluster the runner started is shut down


def test_ray_backend_on_an_existing_cluster_by_address():
    """``--address``: a cluster started apart (``ray start --head``) runs the sweep; the records
    are the serial run's, and the runner leaves that cluster running (it did not start it)."""
    import os
    import shutil
    import subprocess
    import sys
    import tempfile
    from pathlib import Path

    exe = Path(sys.executable).with_name("ray")
    ray_cli = str(exe) if exe.exists() else shutil.which("ray")
    if ray_cli is None:
        pytest.skip("the ray command line is not installed")
    port = "6391"
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}:{os.environ.get('PATH', '')}"}
    start = [ray_cli, "start", "--head", f"--port={port}", "--num-cpus=2"]
    start += ["--node-ip-address=127.0.0.1"]
    # a short temp dir: Ray's socket paths under pytest's tmp_path exceed the AF_UNIX limit
    temp = tempfile.mkdtemp(prefix="ray")
    start += ["--include-dashboard=false", f"--temp-dir={temp}", "--disable-usage-stats"]
    subprocess.run(start, check=True, capture_output=True, timeout=120, env=env)
    try:
        controllers = [ScriptController("hcp"), RandomController()]
        scenes = [tiny(max_cycles=200)]
        serial = evaluate(controllers, scenes, seeds=[0, 1])
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            on_cluster = evaluate(
                controllers,
                scenes,
                seeds=[0, 1],
                workers=2,
                backend="ray",
                address=f"127.0.0.1:{port}",
            )
        assert on_cluster == serial
        assert not ray.is_initialized()  # the driver disconnected again
        status = subprocess.run(
            [ray_cli, "status", f"--address=127.0.0.1:{port}"],
            capture_output=True,
            timeout=60,
            env=env,
        )
        assert status.returncode == 0  # the cluster is still up
    finally:
        subprocess.run([ray_cli, "stop", "--force"], capture_output=True, timeout=120, env=env)
        shutil.rmtree(temp, ignore_errors=True)
