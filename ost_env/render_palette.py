"""The renderer's palette and its legend: what each colour in a frame means.

Robots are filled by FSA state and messages drawn by kind from fixed tables; a state or kind not
listed gets a colour hashed from its name, so it keeps that colour from frame to frame and run to
run. The other colours (ink, borders, objects by the number of robots they need, delivered
objects, destinations) and the light subarea tints live here as well. :func:`draw_legend` paints
the strip that :class:`ost_env.render.Renderer` puts right of the area, naming these colours.
"""

from __future__ import annotations

import colorsys
import hashlib
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any, Protocol

if TYPE_CHECKING:
    import pygame

__all__ = [
    "BG",
    "BORDER",
    "DELIVERED_FILL",
    "DELIVERED_INK",
    "DEST",
    "FAINT_INK",
    "INK",
    "LEGEND_ROW",
    "LEGEND_W",
    "MESSAGE_COLOURS",
    "OBJECT_FILLS",
    "STATE_COLOURS",
    "Colour",
    "TextWriter",
    "draw_legend",
    "message_colour",
    "mix",
    "state_colour",
    "subarea_tints",
]

Colour = tuple[int, int, int]

STATE_COLOURS: dict[str, Colour] = {
    "SEARCHING": (31, 119, 180),  # blue
    "WAITING": (255, 127, 14),  # orange
    "BLOCKED": (214, 39, 40),  # red
    "HELPING": (44, 160, 44),  # green
    "CARRYING": (148, 103, 189),  # purple
    "RETURNING": (23, 190, 207),  # cyan
    "I-RETURNING": (188, 189, 34),  # olive
    "SUB-FIN": (227, 119, 194),  # pink
    "IDLE": (127, 127, 127),  # grey
    "S-REPLY": (140, 86, 75),  # brown
    "R-REPLY": (57, 59, 121),  # navy
    "I-REPLY": (0, 0, 0),  # black
}
"""Robot fill colour per FSA state; a state not listed gets a colour derived from its name."""

MESSAGE_COLOURS: dict[str, Colour] = {
    "help": (230, 85, 13),
    "reply": (49, 130, 189),
    "accept": (35, 139, 69),
    "reject": (165, 15, 21),
    "isblocked": (117, 107, 177),
    "notblocked": (99, 99, 99),
    "blocked": (206, 18, 86),
}
"""Line colour per message kind; a kind not listed gets a colour derived from its name."""

BG: Colour = (255, 255, 255)
INK: Colour = (30, 30, 30)
FAINT_INK: Colour = (110, 110, 110)
BORDER: Colour = (150, 150, 150)
DELIVERED_FILL: Colour = (205, 205, 205)
DELIVERED_INK: Colour = (150, 150, 150)
DEST: Colour = (60, 60, 60)
OBJECT_FILLS: tuple[Colour, ...] = (
    (240, 217, 170),
    (222, 180, 120),
    (196, 140, 82),
    (160, 105, 55),
    (120, 75, 40),
)
LEGEND_W = 190
"""Width in pixels of the legend strip."""
LEGEND_ROW = 19
"""Height in pixels of one legend row."""


class TextWriter(Protocol):
    """Draws ``text`` on ``surface`` at ``pos`` (by ``anchor``) and returns its rectangle."""

    def __call__(
        self,
        surface: pygame.Surface,
        text: str,
        pos: tuple[int, int],
        size: int = ...,
        colour: Colour = ...,
        bold: bool = ...,
        anchor: str = ...,
        halo: Colour | None = ...,
    ) -> pygame.Rect: ...


def _hashed(name: str, saturation: float, value: float) -> Colour:
    hue = int(hashlib.md5(name.encode()).hexdigest()[:6], 16) / 0xFFFFFF
    r, g, b = colorsys.hsv_to_rgb(hue, saturation, value)
    return round(r * 255), round(g * 255), round(b * 255)


def state_colour(name: str) -> Colour:
    """The fill colour of a robot in FSA state ``name``."""
    return STATE_COLOURS.get(name) or _hashed(name, 0.7, 0.8)


def message_colour(kind: str) -> Colour:
    """The line colour of a message of ``kind``."""
    return MESSAGE_COLOURS.get(kind) or _hashed(kind, 0.8, 0.7)


def mix(a: Colour, b: Colour, t: float) -> Colour:
    """``a`` moved a share ``t`` of the way to ``b``."""
    return (
        round(a[0] + (b[0] - a[0]) * t),
        round(a[1] + (b[1] - a[1]) * t),
        round(a[2] + (b[2] - a[2]) * t),
    )


def subarea_tints(n: int) -> list[Colour]:
    """``n`` light, distinct subarea tints (hues spread with the golden ratio)."""
    out = []
    for i in range(n):
        hue = (0.58 + i * 0.618034) % 1.0
        r, g, b = colorsys.hsv_to_rgb(hue, 0.13, 0.98)
        out.append((round(r * 255), round(g * 255), round(b * 255)))
    return out


def draw_legend(
    pg: Any,
    surface: pygame.Surface,
    text: TextWriter,
    x: int,
    y: int,
    states: Sequence[str],
    counts: Mapping[str, int],
    kinds: Sequence[str],
    sent_by_kind: Mapping[str, int],
) -> None:
    """Paint the legend with its top-left corner at (x, y).

    It lists ``states`` with how many robots are in each, ``kinds`` with how many messages of
    each were sent, then the object marks (destination, the grey line from an object to it,
    delivered, a robot's job) and the search marks (cells, covered and next cells, sensing).
    """
    text(surface, "robot state", (x, y), 17, INK, bold=True)
    y += LEGEND_ROW + 2
    for name in states:
        pg.draw.circle(surface, state_colour(name), (x + 7, y + 7), 6)
        pg.draw.circle(surface, INK, (x + 7, y + 7), 6, 1)
        count = counts.get(name, 0)
        ink = INK if count else FAINT_INK
        text(surface, name, (x + 20, y + 1), 16, ink)
        if count:
            text(
                surface,
                str(count),
                (x + LEGEND_W - 24, y + 1),
                16,
                INK,
                bold=True,
                anchor="topright",
            )
        y += LEGEND_ROW
    y += 8
    text(surface, "message", (x, y), 17, INK, bold=True)
    y += LEGEND_ROW + 2
    for kind in kinds:
        colour = message_colour(kind)
        pg.draw.line(surface, colour, (x, y + 7), (x + 12, y + 7), 2)
        pg.draw.polygon(surface, colour, [(x + 15, y + 7), (x + 9, y + 3), (x + 9, y + 11)])
        sent = sent_by_kind.get(kind, 0)
        text(surface, kind, (x + 20, y + 1), 16, INK)
        if sent:
            text(
                surface,
                str(sent),
                (x + LEGEND_W - 24, y + 1),
                16,
                FAINT_INK,
                anchor="topright",
            )
        y += LEGEND_ROW
    text(surface, "ring: broadcast", (x + 20, y + 1), 15, FAINT_INK)
    y += LEGEND_ROW + 8
    text(surface, "object", (x, y), 17, INK, bold=True)
    y += LEGEND_ROW + 2
    pg.draw.circle(surface, OBJECT_FILLS[1], (x + 7, y + 7), 7)
    pg.draw.circle(surface, INK, (x + 7, y + 7), 7, 1)
    text(surface, "2", (x + 7, y + 8), 14, INK, bold=True, anchor="center")
    text(surface, "needs n robots", (x + 20, y + 1), 16, INK)
    y += LEGEND_ROW
    c = (x + 7, y + 7)
    pg.draw.line(surface, DEST, (c[0] - 5, c[1] - 5), (c[0] + 5, c[1] + 5), 2)
    pg.draw.line(surface, DEST, (c[0] - 5, c[1] + 5), (c[0] + 5, c[1] - 5), 2)
    text(surface, "destination", (x + 20, y + 1), 16, INK)
    y += LEGEND_ROW
    pg.draw.aaline(surface, mix(DEST, BG, 0.45), (x, y + 12), (x + 14, y + 2))
    text(surface, "grey line: from object", (x + 20, y + 1), 16, INK)
    y += LEGEND_ROW
    pg.draw.circle(surface, DELIVERED_FILL, (x + 7, y + 7), 7)
    pg.draw.circle(surface, DELIVERED_INK, (x + 7, y + 7), 7, 1)
    text(surface, "delivered", (x + 20, y + 1), 16, INK)
    y += LEGEND_ROW
    pg.draw.line(surface, mix(state_colour("HELPING"), BG, 0.25), (x, y + 7), (x + 14, y + 7), 2)
    text(surface, "robot's job", (x + 20, y + 1), 16, INK)
    y += LEGEND_ROW + 8
    text(surface, "search", (x, y), 17, INK, bold=True)
    y += LEGEND_ROW + 2
    tint = subarea_tints(1)[0]
    pg.draw.rect(surface, mix(tint, INK, 0.12), pg.Rect(x, y + 1, 14, 13), 1)
    text(surface, "cell (thin grey grid)", (x + 20, y + 1), 16, INK)
    y += LEGEND_ROW
    pg.draw.rect(surface, mix(tint, INK, 0.07), pg.Rect(x, y + 1, 14, 13))
    text(surface, "covered cell", (x + 20, y + 1), 16, INK)
    y += LEGEND_ROW
    pg.draw.rect(surface, mix(tint, INK, 0.45), pg.Rect(x, y + 1, 14, 13), 1)
    text(surface, "next cell to sweep", (x + 20, y + 1), 16, INK)
    y += LEGEND_ROW
    pg.draw.circle(surface, mix(state_colour("SEARCHING"), BG, 0.6), (x + 7, y + 7), 7, 1)
    text(surface, "sensing range", (x + 20, y + 1), 16, INK)
