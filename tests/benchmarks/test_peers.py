"""Peers are found by what is installed: a missing one is "not installed", an installed one that
fails is an error, mpe2's simple_spread is the newest version shipped, and no peer prints a
library warning (pytest turns warnings into errors)."""

from __future__ import annotations

import os
import types

import pytest

from benchmarks import peers


def test_a_peer_that_is_not_installed_reports_none(monkeypatch):
    monkeypatch.setitem(peers.PEERS, "ghost", ("gym", "no-such-peer-distribution", "Ghost-v0"))
    assert not peers.installed("no-such-peer-distribution")
    assert peers.peer_steps_per_second("ghost", 10) is None


def test_an_installed_peer_that_fails_to_import_is_an_error(monkeypatch):
    monkeypatch.setitem(peers.PEERS, "broken", ("pz", "no_such_module_for_ost_bench", "8"))
    monkeypatch.setattr(peers, "installed", lambda package: True)
    with pytest.raises(
        peers.PeerError, match=r"installed but failed.*no_such_module_for_ost_bench"
    ):
        peers.peer_steps_per_second("broken", 10)


def test_simple_spread_is_the_newest_version_shipped(tmp_path):
    for name in ("simple_spread_v3", "simple_spread_v10", "simple_spread_v4", "simple_tag_v9"):
        (tmp_path / f"{name}.py").write_text("", encoding="utf-8")
    fake = types.SimpleNamespace(__path__=[str(tmp_path)], __name__="fake", __version__="9")
    assert peers.spread_module(fake) == "fake.simple_spread_v10"
    (tmp_path / "simple_spread_v3.py").unlink()
    (tmp_path / "simple_spread_v10.py").unlink()
    (tmp_path / "simple_spread_v4.py").unlink()
    with pytest.raises(peers.PeerError, match="no simple_spread"):
        peers.spread_module(fake)


@pytest.mark.parametrize("name", list(peers.PEERS))
def test_each_installed_peer_steps_without_warnings(name):
    package = peers.PEERS[name][1]
    # .ci/clients main installs the bench extra and asks for every peer (OST_REQUIRE_CLIENTS=1).
    if not peers.installed(package) and os.environ.get("OST_REQUIRE_CLIENTS") != "1":
        pytest.skip(f"{package} is not installed (the bench extra)")
    rate = peers.peer_steps_per_second(name, 20)
    assert rate is not None and rate > 0
