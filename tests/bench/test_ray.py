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
