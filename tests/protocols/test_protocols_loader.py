"""Scripts cannot crash the loader (issue 8, item 6): any bytes, include chains and cycles,
duplicate labels and the states decisions may enter give one located ScriptError, through
``load``, ``python -m protocols check`` and the environment alike."""

from __future__ import annotations

import codecs
import subprocess
import sys
from pathlib import Path

import pytest

from protocols.errors import ScriptError
from protocols.loader import MAX_INCLUDE_DEPTH, load, shipped_dir

ROOT = Path(__file__).resolve().parents[2]
HCP = (shipped_dir() / "hcp.ost").read_bytes()
NUL_LINE = HCP[: HCP.index(b"# ours: reject late replies")].count(b"\n") + 1


def _problems(path: Path) -> list[tuple[str, str]]:
    with pytest.raises(ScriptError) as info:
        load(path)
    return [(str(loc), message) for loc, message in info.value.problems]


def _only(path: Path) -> tuple[str, str]:
    """The one problem of the script at ``path``, as (``file:line:column``, message)."""
    problems = _problems(path)
    assert len(problems) == 1, problems
    return problems[0]


def _write(folder: Path, data: bytes, name: str = "bad.ost") -> Path:
    path = folder / name
    path.write_bytes(data)
    return path


# -- bytes that are not UTF-8 text ---------------------------------------------------------
LATIN1 = b'include "ost-base"\n# caf\xe9 au lait\nstates BLOCKED\n'  # Latin-1 e-acute, line 2


@pytest.mark.parametrize(
    ("data", "where", "message"),
    [
        (LATIN1, "2:6", "byte 0xe9 is not UTF-8; a script is UTF-8 text: save the file as UTF-8"),
        (
            codecs.BOM_UTF16_LE + HCP.decode().encode("utf-16-le"),
            "1:1",
            "the file starts with a UTF-16 byte-order mark; a script is UTF-8 text: save the "
            "file as UTF-8",
        ),
        (
            HCP.decode().encode("utf-16-be"),  # no byte-order mark: NUL, then "#"
            "1:1",
            "a NUL character: the file looks like UTF-16; a script is UTF-8 text: save the "
            "file as UTF-8",
        ),
        (
            HCP.decode().encode("utf-32"),
            "1:1",
            "the file starts with a UTF-32 byte-order mark; a script is UTF-8 text: save the "
            "file as UTF-8",
        ),
        (
            HCP.replace(b"# ours: reject late replies", b"# ours: reject\0 late replies"),
            f"{NUL_LINE}:76",
            "a NUL character: a script is text, with no control characters but tab, form "
            "feed and line breaks",
        ),
        (
            b"states A\x01\n",
            "1:9",
            "control character '\\x01': a script is text, with no control characters but tab, "
            "form feed and line breaks",
        ),
        (
            codecs.BOM_UTF8 + "# é ".encode() + b"\xe9\n",
            "1:5",  # columns count characters, not bytes, and not the byte-order mark
            "byte 0xe9 is not UTF-8; a script is UTF-8 text: save the file as UTF-8",
        ),
    ],
    ids=["latin-1", "utf-16-bom", "utf-16-no-bom", "utf-32", "nul", "control", "bom-and-latin"],
)
def test_bytes_that_are_not_utf8_text_give_a_located_error(
    tmp_path: Path, data: bytes, where: str, message: str
) -> None:
    path = _write(tmp_path, data)
    assert _only(path) == (f"{path}:{where}", message)


def test_a_utf8_byte_order_mark_is_accepted(tmp_path: Path) -> None:
    plain = load(shipped_dir() / "hcp.ost")
    with_bom = load(_write(tmp_path, codecs.BOM_UTF8 + HCP, "hcp.ost"))
    assert [str(r) for r in with_bom.default.rules] == [str(r) for r in plain.default.rules]
    # columns on the first line count from after the mark: the second A is at column 11
    path = _write(tmp_path, codecs.BOM_UTF8 + b"states A, A\n")
    assert (f"{path}:1:11", "state A is declared twice") in _problems(path)


def test_check_prints_one_located_line_and_exits_1(tmp_path: Path) -> None:
    # issue 8: the real command printed a UnicodeDecodeError traceback
    path = _write(tmp_path, LATIN1)
    done = subprocess.run(
        [sys.executable, "-m", "protocols", "check", str(path)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=120,
        check=False,
    )
    assert (done.returncode, done.stdout) == (1, "")
    assert done.stderr.splitlines() == [
        f"{path}:2:6: byte 0xe9 is not UTF-8; a script is UTF-8 text: save the file as UTF-8"
    ]


def test_the_env_raises_value_error_with_the_location(tmp_path: Path) -> None:
    from ost_env import ost_v0

    path = _write(tmp_path, LATIN1)
    with pytest.raises(ValueError, match=rf"{path}:2:6: byte 0xe9 is not UTF-8") as info:
        ost_v0.parallel_env(script=str(path))
    assert not isinstance(info.value, UnicodeDecodeError)


def test_an_unreadable_include_is_located_at_the_include(tmp_path: Path) -> None:
    (tmp_path / "folder.ost").mkdir()  # exists, but is no file: looked up as "folder"
    path = _write(tmp_path, b'include "folder.ost"\n')
    where, message = _only(path)
    assert where == f"{path}:1:9"
    assert message.startswith("include 'folder.ost': no such file")


# -- include chains and cycles -------------------------------------------------------------
def _chain(folder: Path, length: int) -> Path:
    """Files f0 .. f{length-1}, each including the next; the last is a valid script."""
    last = b"states A\ninitial A\nmoduleset m for core raises D-go {\n}\nprotocol p = m\n"
    terminal = b"terminal A\n"
    for i in range(length):
        body = last + terminal if i == length - 1 else f'include "f{i + 1}"\n'.encode()
        _write(folder, body, f"f{i}.ost")
    return folder / "f0.ost"


def test_an_include_chain_2000_deep_is_a_located_error(tmp_path: Path) -> None:
    # issue 8: RecursionError
    top = _chain(tmp_path, 2000)
    where, message = _only(top)
    depth = MAX_INCLUDE_DEPTH
    assert where == f"{tmp_path / f'f{depth - 1}.ost'}:1:9"
    assert message == (
        f"include 'f{depth}': includes nest deeper than {depth} files (from f0.ost); "
        f"flatten the chain"
    )


def test_an_include_chain_of_the_limit_loads(tmp_path: Path) -> None:
    script = load(_chain(tmp_path, MAX_INCLUDE_DEPTH))
    assert [s.name for s in script.default.states] == ["A"]


def test_an_include_cycle_names_its_files(tmp_path: Path) -> None:
    _write(tmp_path, b'include "b"\n', "a.ost")
    _write(tmp_path, b'include "c"\n', "b.ost")
    c = _write(tmp_path, b'states A\ninclude "b.ost"\n', "c.ost")
    assert _only(tmp_path / "a.ost") == (
        f"{c}:2:9",
        "include 'b.ost' forms a cycle: b.ost -> c.ost -> b.ost",
    )


def test_sibling_includes_are_no_cycle(tmp_path: Path) -> None:
    _write(tmp_path, b"states A\n", "s.ost")
    _write(tmp_path, b"initial A\n", "i.ost")
    text = b'include "s"\ninclude "i"\nmoduleset m for core raises D-go {\n}\nprotocol p = m\n'
    path = _write(tmp_path, text + b"terminal A\n")
    assert load(path).default.initial.name == "A"
