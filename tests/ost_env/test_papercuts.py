"""Small things a newcomer hit (issue 9, item 6): a contradictory flag, the record's seconds,
the episode file that replays its episode, the render legend."""

from __future__ import annotations

import hashlib
import json
import re
from importlib import metadata

import pytest

from baselines import episode
from baselines.replay import replay, replay_info
from ost_env import ObjectSpec, OSTConfig, ost_v0
from ost_env.render_palette import LEGEND_ROW
from protocols.loader import shipped_dir

SPEC = ObjectSpec(location=(5.0, 5.0), destination=(15.0, 15.0), n_required=1)


def test_depots_with_an_explicit_scene_is_an_error() -> None:
    """depots only places random objects' destinations: with objects it was silently ignored."""
    with pytest.raises(ValueError, match="depots=True contradicts objects"):
        OSTConfig(objects=(SPEC,), depots=True)
    assert OSTConfig(objects=(SPEC,), depots=False).depots is False


@pytest.mark.parametrize(("ticks", "dt", "seconds"), [(3, 0.1, 0.3), (7, 0.3, 2.1), (9, 0.7, 6.3)])
def test_seconds_are_rounded(ticks: int, dt: float, seconds: float) -> None:
    """3 x 0.1 is 0.30000000000000004 in floats: the record says 0.3."""
    env = ost_v0.parallel_env(n_robots=2, n_objects=2, n_max=1, max_cycles=ticks, dt=dt)
    env.reset(seed=0)
    while env.agents:
        env.step({a: 0 for a in env.agents})
    record = env.episode_record()
    assert record["ticks"] == ticks
    assert json.dumps(record["seconds"]) == json.dumps(seconds)


def test_episode_file_holds_what_replays_it(tmp_path) -> None:
    assert episode.main(["--no-gif", "--seed", "3", "--out", str(tmp_path)]) in (0, 1)
    saved = json.loads((tmp_path / "episode.json").read_text(encoding="utf-8"))
    info = saved.pop("replay")
    assert info["seed"] == 3
    assert OSTConfig.from_dict(info["config"]) == OSTConfig()  # the full default config
    base = hashlib.sha256((shipped_dir() / "ost-base.ost").read_bytes()).hexdigest()
    own = hashlib.sha256((shipped_dir() / "hcp.ost").read_bytes()).hexdigest()
    assert info["script"] == {"name": "hcp", "files": {"hcp.ost": own, "ost-base.ost": base}}
    assert info["versions"]["ost-env"] == metadata.version("ost-env")
    assert {"python", "numpy", "pymunk", "pettingzoo", "gymnasium"} <= info["versions"].keys()
    assert replay(info) == saved  # the same episode, played again from the file alone


def test_replay_refuses_a_changed_script(tmp_path) -> None:
    script = tmp_path / "mine.ost"
    script.write_text((shipped_dir() / "hcp.ost").read_text(encoding="utf-8"), encoding="utf-8")
    env = ost_v0.parallel_env(script=str(script), n_robots=2, n_objects=2, n_max=2)
    env.reset(seed=1)
    info = replay_info(env)
    assert replay(info)["script"] == "hcp"
    script.write_text(script.read_text(encoding="utf-8") + "\n# edited\n", encoding="utf-8")
    with pytest.raises(ValueError, match=r"mine\.ost changed"):
        replay(info)


def test_replay_info_needs_an_episode() -> None:
    with pytest.raises(RuntimeError, match="reset"):
        replay_info(ost_v0.parallel_env())


def test_legend_explains_every_mark_and_fits_the_frame() -> None:
    """The grey object-to-destination lines, the cell grid and the sensing ring were unnamed."""
    env = ost_v0.parallel_env(render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    renderer = env._renderer
    drawn: list[tuple[str, int]] = []
    plain = renderer._text

    def spy(surface, text, pos, *args, **kwargs):
        drawn.append((text, pos[1]))
        return plain(surface, text, pos, *args, **kwargs)

    renderer._text = spy
    env.render()
    labels = {text for text, _ in drawn}
    assert {"grey line: from object", "cell (thin grey grid)", "sensing range"} <= labels
    assert {"covered cell", "next cell to sweep", "destination", "delivered"} <= labels
    assert max(y for _, y in drawn) + LEGEND_ROW <= frame.shape[0]  # nothing cut off


@pytest.mark.parametrize(
    ("argv", "said"),
    [
        (["--seed", "-1"], "argument --seed: must be an int >= 0, got -1"),
        (["--every", "0"], "argument --every: must be an int >= 1, got 0"),
        (["--every", "-3", "--no-gif"], "argument --every: must be an int >= 1, got -3"),
        (["--script", "nope"], "argument --script: unknown script 'nope'"),
    ],
)
def test_the_main_job_refuses_bad_arguments_before_writing(
    tmp_path, capsys, argv: list[str], said: str
) -> None:
    """They were tracebacks (numpy's seed check, the GIF writer's, a ScriptError), after the
    rule diagram had already been written."""
    with pytest.raises(SystemExit) as exc:
        episode.main([*argv, "--out", str(tmp_path / "out")])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("usage: python -m baselines.episode") and said in err
    assert not (tmp_path / "out").exists()


def test_the_main_job_names_the_users_script_file(tmp_path, capsys) -> None:
    script = tmp_path / "mine.ost"
    text = (shipped_dir() / "hcp.ost").read_text(encoding="utf-8")
    script.write_text(text.replace("include", "includ", 1), encoding="utf-8")
    with pytest.raises(SystemExit):
        episode.main(["--script", str(script), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert re.search(r"argument --script: \S*mine\.ost:\d+:\d+: ", err), err
    assert not (tmp_path / "out").exists()
