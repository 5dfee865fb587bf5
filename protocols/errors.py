"""The one exception type for everything wrong with a script."""

from __future__ import annotations

from protocols.model import Location


class ScriptError(ValueError):
    """A script could not be parsed or its protocol set is invalid.

    ``problems`` lists every finding as ``(location, message)``; ``str()`` gives one line per
    finding in the ``file:line:column: message`` form editors understand.
    """

    def __init__(self, problems: list[tuple[Location | None, str]]) -> None:
        if not problems:
            raise ValueError("ScriptError needs at least one problem")
        self.problems = list(problems)
        super().__init__("\n".join(_line(loc, msg) for loc, msg in self.problems))

    @classmethod
    def at(cls, location: Location | None, message: str) -> ScriptError:
        return cls([(location, message)])


def _line(location: Location | None, message: str) -> str:
    return f"{location}: {message}" if location else message
