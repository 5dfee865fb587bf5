"""Script text from bytes: UTF-8 (a byte-order mark accepted), with every other input reported
as a located :class:`ScriptError` instead of a decoding exception.

A script is UTF-8 text. Bytes that are not UTF-8 (a Latin-1 ``é``), UTF-16 or UTF-32 files and
control characters (NUL and the other C0 codes but tab, line feed, carriage return and form
feed) are refused with the file, line and column of the first offending character, so that an
editor can jump to it.
"""

from __future__ import annotations

import codecs
import re

from protocols.errors import ScriptError
from protocols.model import Location

# Byte-order marks of encodings a script is not written in; UTF-32 first, since its little-endian
# mark starts with UTF-16's.
_FOREIGN_BOMS = (
    (codecs.BOM_UTF32_LE, "UTF-32"),
    (codecs.BOM_UTF32_BE, "UTF-32"),
    (codecs.BOM_UTF16_LE, "UTF-16"),
    (codecs.BOM_UTF16_BE, "UTF-16"),
)
# Every C0 control character but the whitespace the grammar ignores (tab, line feed, form feed,
# carriage return), and DEL.
_CONTROL = re.compile(r"[\x00-\x08\x0b\x0e-\x1f\x7f]")
_SAVE_AS = "a script is UTF-8 text: save the file as UTF-8"


def decode(data: bytes, file: str) -> str:
    """The text of a script file's bytes; raise ScriptError at the first byte that is not
    UTF-8 text. A leading UTF-8 byte-order mark is dropped (columns count from after it)."""
    for bom, encoding in _FOREIGN_BOMS:
        if data.startswith(bom):
            raise ScriptError.at(
                Location(file, 1, 1),
                f"the file starts with a {encoding} byte-order mark; {_SAVE_AS}",
            )
    if data.startswith(codecs.BOM_UTF8):
        data = data[len(codecs.BOM_UTF8) :]
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        where = _byte_location(data, exc.start, file)
        raise ScriptError.at(where, _bad_bytes(data, exc)) from None
    check_characters(text, file, utf16_hint=_looks_like_utf16(data))
    return text


def check_characters(text: str, file: str, utf16_hint: bool = False) -> None:
    """Raise ScriptError at the first control character the grammar does not allow."""
    found = _CONTROL.search(text)
    if found is not None:
        char = found.group()
        name = "a NUL character" if char == "\0" else f"control character {char!r}"
        why = (
            f"the file looks like UTF-16; {_SAVE_AS}"
            if utf16_hint
            else "a script is text, with no control characters but tab, form feed and line breaks"
        )
        raise ScriptError.at(text_location(text, found.start(), file), f"{name}: {why}")


def text_location(text: str, index: int, file: str) -> Location:
    """The 1-based line and column of character ``index`` of ``text``."""
    line_start = text.rfind("\n", 0, index) + 1
    return Location(file, text.count("\n", 0, index) + 1, index - line_start + 1)


def _byte_location(data: bytes, offset: int, file: str) -> Location:
    # Everything before the first undecodable byte is valid UTF-8: count its characters.
    line_start = data.rfind(b"\n", 0, offset) + 1
    column = len(data[line_start:offset].decode("utf-8")) + 1
    return Location(file, data.count(b"\n", 0, offset) + 1, column)


def _bad_bytes(data: bytes, exc: UnicodeDecodeError) -> str:
    shown = " ".join(f"0x{b:02x}" for b in data[exc.start : min(exc.end, exc.start + 4)])
    noun = "byte" if exc.end - exc.start == 1 else "bytes"
    hint = " (the file looks like UTF-16)" if _looks_like_utf16(data) else ""
    return f"{noun} {shown} {'is' if noun == 'byte' else 'are'} not UTF-8{hint}; {_SAVE_AS}"


def _looks_like_utf16(data: bytes) -> bool:
    # UTF-16 without a byte-order mark: ASCII text with every other byte NUL.
    return len(data) >= 2 and data.count(0) * 3 >= len(data)
