"""Fuzz: mutated shipped scripts (byte flips, insertions and deletions, line duplications,
deletions and swaps, truncations) either pass ``check`` or fail with one ScriptError whose every
problem has a location inside a real file; never another exception.

Seeded: a failing case prints its seed, file and mutations, and reruns identically. The default
run tries a few hundred cases; ``-m slow`` tries many more.
"""

from __future__ import annotations

import io
import random
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import pytest

from protocols.cli import main
from protocols.errors import ScriptError
from protocols.loader import load, shipped_dir
from protocols.protocol_set import Script

ROOT = Path(__file__).resolve().parents[2]
SOURCES = {
    "hcp.ost": shipped_dir() / "hcp.ost",
    "hcp-literal.ost": shipped_dir() / "hcp-literal.ost",
    "hcp-no-deadlock-handling.ost": shipped_dir() / "hcp-no-deadlock-handling.ost",
    "ost-base.ost": shipped_dir() / "ost-base.ost",  # mutated, and included by an intact hcp
    "polite.ost": ROOT / "docs" / "examples" / "polite.ost",
}
# Fragments worth inserting: the language's punctuation and keywords, bytes that are not text.
FRAGMENTS = [
    b"{", b"}", b"(", b")", b",", b":", b"~", b"-", b"=", b'"', b"#", b"\n", b"\0", b"\xe9",
    b"\xef\xbb\xbf", b"\xff\xfe", b"moduleset", b"include", b'include "hcp"', b"states X",
    b"terminal IDLE", b"decision M-resolution may enter IDLE", b"keep R-help in ~AVAIL",
    b"robots 0 use hcp", b"H2:", b"M-resolution", b"S-help", b"C-nothing", b"if",
]  # fmt: skip


def _mutate(data: bytes, rng: random.Random) -> tuple[bytes, list[str]]:
    """Apply one to three random mutations; return the bytes and what was done."""
    done: list[str] = []
    for _ in range(rng.randint(1, 3)):
        op = rng.choice(["flip", "byte", "insert", "delete", "dup", "drop", "swap", "truncate"])
        at = rng.randrange(len(data) + 1)
        lines = data.split(b"\n")
        line = rng.randrange(len(lines))
        if op == "flip" and data:
            at = min(at, len(data) - 1)
            data = data[:at] + bytes([data[at] ^ (1 << rng.randrange(8))]) + data[at + 1 :]
        elif op == "byte" and data:
            at = min(at, len(data) - 1)
            data = data[:at] + bytes([rng.randrange(256)]) + data[at + 1 :]
        elif op == "insert":
            data = data[:at] + rng.choice(FRAGMENTS) + data[at:]
        elif op == "delete":
            data = data[:at] + data[at + rng.randint(1, 12) :]
        elif op == "dup":
            data = b"\n".join(lines[: line + 1] + lines[line:])
        elif op == "drop":
            data = b"\n".join(lines[:line] + lines[line + 1 :])
        elif op == "swap":
            other = rng.randrange(len(lines))
            lines[line], lines[other] = lines[other], lines[line]
            data = b"\n".join(lines)
        else:
            data = data[:at]
        done.append(f"{op}@{at}/{line}")
    return data, done


def _assert_located(error: ScriptError, case: str) -> None:
    """Every problem names a file that exists, and a line and column inside it."""
    for loc, message in error.problems:
        assert loc is not None, f"{case}: no location for {message!r}"
        path = Path(loc.file) if Path(loc.file).is_absolute() else ROOT / loc.file
        lines = path.read_bytes().split(b"\n")
        assert 1 <= loc.line <= len(lines), f"{case}: line {loc.line} outside {path}: {message}"
        # columns count characters, at most as many as the line has bytes (a UTF-8 BOM none)
        width = len(lines[loc.line - 1].removeprefix(b"\xef\xbb\xbf"))
        assert 1 <= loc.column <= width + 1, f"{case}: column {loc.column}: {message}"


def _run_case(folder: Path, name: str, seed: int, with_cli: bool) -> bool:
    """One mutated script; True if it loaded. Fails the test on anything but ScriptError."""
    rng = random.Random(f"{name}:{seed}")
    data, done = _mutate(SOURCES[name].read_bytes(), rng)
    case = f"{name} seed {seed} {done}"
    target = folder / name
    target.write_bytes(data)
    if name == "ost-base.ost":  # an intact hcp next to it includes the mutated base
        (folder / "hcp.ost").write_bytes(SOURCES["hcp.ost"].read_bytes())
        target = folder / "hcp.ost"
    try:
        script = load(target)
    except ScriptError as exc:
        _assert_located(exc, case)
        loaded = False
        expected_err = str(exc)
    except Exception as exc:  # the point of the test: nothing else escapes
        pytest.fail(f"{case}: {type(exc).__name__}: {exc}")
    else:
        assert isinstance(script, Script)
        loaded = True
        expected_err = ""
    if with_cli:  # the command says the same: exit 1 with the error lines, or 0
        out, err = io.StringIO(), io.StringIO()
        with redirect_stdout(out), redirect_stderr(err):
            status = main(["check", str(target)])
        assert (status, err.getvalue()) == (0 if loaded else 1, expected_err + "\n" * (not loaded))
    return loaded


def _fuzz(folder: Path, name: str, seeds: range) -> tuple[int, int]:
    loaded = sum(_run_case(folder, name, seed, with_cli=seed % 10 == 0) for seed in seeds)
    return loaded, len(seeds)


@pytest.mark.parametrize("name", sorted(SOURCES))
def test_mutated_scripts_pass_or_fail_located(tmp_path: Path, name: str) -> None:
    loaded, tried = _fuzz(tmp_path, name, range(60))
    # the mutations are not all fatal (a flipped comment byte, a duplicated comment line) nor
    # all harmless: both outcomes occur, or the fuzz would test nothing
    assert 0 < loaded < tried, (loaded, tried)


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(SOURCES))
def test_mutated_scripts_pass_or_fail_located_many(tmp_path: Path, name: str) -> None:
    loaded, tried = _fuzz(tmp_path, name, range(60, 2060))
    assert 0 < loaded < tried, (loaded, tried)
