"""Find, read and build scripts: a shipped name (``hcp``) or a path to a ``.ost`` file."""

from __future__ import annotations

from functools import lru_cache
from importlib import resources
from pathlib import Path

from protocols.builder import Implementations, build
from protocols.errors import ScriptError
from protocols.model import Location
from protocols.parser import parse
from protocols.protocol_set import Script
from protocols.source import decode
from protocols.syntax import ScriptSyntax

SUFFIX = ".ost"


def shipped_dir() -> Path:
    return Path(str(resources.files("protocols").joinpath("scripts")))


def shipped_names() -> list[str]:
    """Names of the runnable shipped scripts (files that declare a protocol set)."""
    names = []
    for path in sorted(shipped_dir().glob("*" + SUFFIX)):
        if "\nprotocol " in path.read_text(encoding="utf-8"):
            names.append(path.stem)
    return names


def resolve(script: str | Path) -> Path:
    """Map a shipped name or a path to the script file; raise ScriptError if there is none."""
    candidate = Path(script)
    if candidate.suffix == SUFFIX or candidate.exists():
        if not candidate.is_file():
            raise ScriptError.at(None, f"script file {str(candidate)!r} does not exist")
        return candidate
    shipped = shipped_dir() / f"{script}{SUFFIX}"
    if shipped.is_file():
        return shipped
    raise ScriptError.at(
        None,
        f"unknown script {str(script)!r}: not a file, and not one of the "
        f"shipped scripts {', '.join(shipped_names())}",
    )


MAX_INCLUDE_DEPTH = 32
"""How deeply includes may nest: a script, a file it includes, a file that one includes, ..."""


def read_syntax(path: Path) -> ScriptSyntax:
    """Parse ``path`` and everything it includes into one syntax, included parts first."""
    return _read(path, (), None)


def read_text(path: Path, where: Location | None = None) -> str:
    """The text of a script file; ScriptError (at ``where``, the include naming it, if given)
    if it cannot be read, or at the first offending character if it is not UTF-8 text."""
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ScriptError.at(
            where, f"cannot read script file {str(path)!r}: {exc.strerror}"
        ) from None
    return decode(data, _display(path))


def script_files(script: str | Path) -> list[Path]:
    """The file of a script (shipped name or path) and every file it includes, the script's
    own first then in include order, each once: what a record must hash to pin the script."""
    out: list[Path] = []

    def walk(path: Path) -> None:
        if path.resolve() in out:
            return  # a file included twice; a cycle is load()'s error to report
        out.append(path.resolve())
        for name, loc in _parse(read_text(path), _display(path)).includes:
            walk(_include_target(name, path, loc))

    walk(resolve(script))
    return out


def _read(path: Path, chain: tuple[Path, ...], where: Location | None) -> ScriptSyntax:
    # ``chain``: the files that include this one, outermost first. Its length is bounded by
    # MAX_INCLUDE_DEPTH, so this recursion is too.
    own = _parse(read_text(path, where), _display(path))
    here = (*chain, path.resolve())
    merged = ScriptSyntax(file=own.file)
    for name, loc in own.includes:
        target = _include_target(name, path, loc)
        if target.resolve() in here:
            loop = here[here.index(target.resolve()) :]
            trail = " -> ".join(p.name for p in (*loop, target.resolve()))
            raise ScriptError.at(loc, f"include {name!r} forms a cycle: {trail}")
        if len(here) >= MAX_INCLUDE_DEPTH:
            raise ScriptError.at(
                loc,
                f"include {name!r}: includes nest deeper than {MAX_INCLUDE_DEPTH} files "
                f"(from {here[0].name}); flatten the chain",
            )
        _merge(merged, _read(target, here, loc))
    _merge(merged, own)
    merged.name, merged.title = own.name, own.title
    return merged


# A parse depends on the text and the name it is reported under only; the shipped base that
# every script includes is parsed once. ``_read`` never mutates a parsed syntax.
_parse = lru_cache(maxsize=32)(parse)


def _include_target(name: str, including: Path, loc: Location) -> Path:
    for folder in (including.parent, shipped_dir()):
        for candidate in (folder / name, folder / f"{name}{SUFFIX}"):
            if candidate.is_file():
                return candidate
    raise ScriptError.at(
        loc, f"include {name!r}: no such file next to {including.name} or among the shipped scripts"
    )


def _merge(into: ScriptSyntax, part: ScriptSyntax) -> None:
    into.states.extend(part.states)
    if part.initial is not None:
        into.initial = part.initial
    into.terminal.extend(part.terminal)
    into.sets.extend(part.sets)
    into.sends.extend(part.sends)
    into.decisions.extend(part.decisions)
    into.emits.extend(part.emits)
    into.behaviours.extend(part.behaviours)
    into.fates.extend(part.fates)
    into.modulesets.extend(part.modulesets)
    into.protocols.extend(part.protocols)
    into.robots.extend(part.robots)


def _display(path: Path) -> str:
    try:
        return str(path.resolve().relative_to(Path.cwd()))
    except ValueError:
        return str(path)


def load(script: str | Path, impl: Implementations | None = None) -> Script:
    """Read and build a script by shipped name or path, checked against ``impl``.

    ``impl`` defaults to the implementations the OST environment binds (see ``catalog``).
    """
    if impl is None:
        from protocols.catalog import default_catalog

        impl = default_catalog().implementations()
    return build(read_syntax(resolve(script)), impl)
