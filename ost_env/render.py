"""Drawing an Object-Sorting Task episode with pygame-ce.

:class:`Renderer` paints the whole scene onto an off-screen ``pygame.Surface``: the area and its
subareas (light tints, thin borders, the owner's index in a corner) with each robot's coverage
cells (faint grid; covered cells darker, the target cell outlined),
the objects (discs of their physical radius labelled with n_i, a thin line to the destination,
drawn as a small cross; delivered objects grey), the robots (discs coloured by FSA state, with a
line to the object a committed robot works for), the messages (an arrow from sender to receiver,
a ring around the sender for a broadcast, coloured by kind) and a header line with the tick, the
deliveries and the deadlock flag. A legend strip on the right names the colours.

``"rgb_array"`` returns the frame as an ``(H, W, 3)`` uint8 array; ``"human"`` opens a window on
the first draw and shows the frame there. pygame is imported, and its display and font modules
initialised, only when something is drawn; nothing here chooses a video driver (set
``SDL_VIDEODRIVER=dummy`` yourself to draw "human" frames without a screen).

Messages live one latency in the channel (one tick by default), so a frame would rarely catch one.
The renderer remembers each message it has seen for :data:`MESSAGE_LINGER` ticks after it was sent
and fades it out; call :meth:`Renderer.observe` every tick when drawing only some ticks.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ost_env.modules.behaviour import COMMITTED, Behaviour, behaviours_of
from ost_env.render_palette import (
    BG,
    BORDER,
    DELIVERED_FILL,
    DELIVERED_INK,
    DEST,
    FAINT_INK,
    INK,
    LEGEND_ROW,
    LEGEND_W,
    MESSAGE_COLOURS,
    OBJECT_FILLS,
    STATE_COLOURS,
    Colour,
    draw_legend,
    message_colour,
    mix,
    state_colour,
    subarea_tints,
)
from ost_env.world.physics import CARRIED, DELIVERED

if TYPE_CHECKING:
    import pygame

    from ost_env.config import OSTConfig
    from ost_env.env import OSTParallelEnv
    from protocols.messages import Message

__all__ = [
    "MESSAGE_COLOURS",
    "MESSAGE_LINGER",
    "PIXELS_PER_METRE",
    "STATE_COLOURS",
    "Renderer",
    "message_colour",
    "state_colour",
]

PIXELS_PER_METRE = 30.0
"""Drawing scale; areas whose longer side would exceed :data:`MAX_AREA_PIXELS` are shrunk."""
MAX_AREA_PIXELS = 900
MESSAGE_LINGER = 12
"""Ticks after sending during which a message is still drawn, fading."""

_HEADER_H = 30
_MARGIN = 10
_MIN_ROBOT_PX = 7


def _pygame() -> Any:
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")  # no banner on stdout
    import pygame

    return pygame


class Renderer:
    """Draws an :class:`~ost_env.env.OSTParallelEnv` for ``render_mode`` "rgb_array" or "human".

    The geometry depends on the configuration only: :meth:`world_to_pixel` maps metres to the
    pixel of a frame (y grows upwards in the world, downwards on screen).
    """

    def __init__(self, render_mode: str, config: OSTConfig) -> None:
        if render_mode not in ("human", "rgb_array"):
            raise ValueError(f"render_mode must be 'human' or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self.config = config
        w, h = float(config.area_width), float(config.area_height)
        self.scale = min(PIXELS_PER_METRE, MAX_AREA_PIXELS / max(w, h))
        self.area_px = (max(1, round(w * self.scale)), max(1, round(h * self.scale)))
        self.origin = (_MARGIN, _HEADER_H + _MARGIN)
        self.robot_px = max(_MIN_ROBOT_PX, round(config.robot_radius * self.scale))
        self.size: tuple[int, int] | None = None  # fixed on the first draw (the legend decides)
        self._pg: Any = None
        self._surface: pygame.Surface | None = None
        self._window: pygame.Surface | None = None
        self._clock: Any = None
        self._fonts: dict[tuple[int, bool], pygame.font.Font] = {}
        self._background: pygame.Surface | None = None
        self._background_of: tuple[int, int] | None = None
        self._recent: dict[int, Message] = {}
        self._channel_id: int | None = None
        self._kinds: list[str] = []

    # -- geometry ----------------------------------------------------------------------------
    def world_to_pixel(self, x: float, y: float) -> tuple[int, int]:
        """The frame pixel (column, row) of the world point (x, y) in metres."""
        ox, oy = self.origin
        return (
            round(ox + x * self.scale),
            round(oy + (self.config.area_height - y) * self.scale),
        )

    def _px(self, p: Sequence[float] | NDArray[np.float64]) -> tuple[int, int]:
        return self.world_to_pixel(float(p[0]), float(p[1]))

    def _len(self, metres: float) -> int:
        return max(1, round(metres * self.scale))

    # -- public API --------------------------------------------------------------------------
    def observe(self, env: OSTParallelEnv) -> None:
        """Remember the messages now in flight, so that later frames can still show them."""
        if id(env.channel) != self._channel_id:  # a new episode
            self._channel_id = id(env.channel)
            self._recent.clear()
        for message in env.channel.in_flight:
            self._recent.setdefault(message.id, message)
            if message.kind not in self._kinds:
                self._kinds.append(message.kind)
        stale = [i for i, m in self._recent.items() if env.tick - m.sent_tick > MESSAGE_LINGER]
        for i in stale:
            del self._recent[i]

    def draw(self, env: OSTParallelEnv) -> NDArray[np.uint8] | None:
        """Draw the current tick; the frame for "rgb_array", None (and a window) for "human"."""
        pg = self._init(env)
        self.observe(env)
        surface = self._surface
        assert surface is not None
        surface.blit(self._static(env), (0, 0))
        surface.set_clip(pg.Rect(self.origin, self.area_px))  # nothing spills out of the area
        self._draw_progress(surface, env)
        self._draw_commitments(surface, env)
        self._draw_objects(surface, env)
        self._draw_messages(surface, env)
        self._draw_robots(surface, env)
        surface.set_clip(None)
        self._draw_header(surface, env)
        self._draw_legend(surface, env)
        if self.render_mode == "human":
            if self._window is None:
                pg.display.init()
                self._window = pg.display.set_mode(surface.get_size())
                pg.display.set_caption("Object-Sorting Task")
                self._clock = pg.time.Clock()
            pg.event.pump()
            self._window.blit(surface, (0, 0))
            pg.display.flip()
            self._clock.tick(env.metadata.get("render_fps", 10))
            return None
        frame = np.transpose(pg.surfarray.array3d(surface), (1, 0, 2))
        return np.ascontiguousarray(frame, dtype=np.uint8)

    def close(self) -> None:
        """Close the window, if one was opened; the renderer may draw again afterwards."""
        if self._window is not None:
            self._pg.display.quit()
            self._window = None
            self._clock = None

    # -- set-up ------------------------------------------------------------------------------
    def _init(self, env: OSTParallelEnv) -> Any:
        if self._pg is None:
            pg = _pygame()
            if not pg.font.get_init():
                pg.font.init()
            self._pg = pg
        if self._surface is None:
            for kind in (*MESSAGE_COLOURS, *env.script.default.sends):
                if kind not in self._kinds:
                    self._kinds.append(kind)
            rows = len(env.states) + len(self._kinds) + 4 + 3 + 1 + 6  # see draw_legend
            legend_h = _MARGIN * 2 + rows * LEGEND_ROW + 5 * 8
            width = _MARGIN * 2 + self.area_px[0] + LEGEND_W
            height = max(_HEADER_H + _MARGIN * 2 + self.area_px[1], _HEADER_H + legend_h)
            self.size = (width, height)
            self._surface = self._pg.Surface(self.size)
        return self._pg

    def _font(self, size: int, bold: bool = False) -> pygame.font.Font:
        key = (size, bold)
        font = self._fonts.get(key)
        if font is None:
            font = self._pg.font.Font(None, size)
            font.bold = bold
            self._fonts[key] = font
        return font

    def _text(
        self,
        surface: pygame.Surface,
        text: str,
        pos: tuple[int, int],
        size: int = 17,
        colour: Colour = INK,
        bold: bool = False,
        anchor: str = "topleft",
        halo: Colour | None = None,
    ) -> pygame.Rect:
        font = self._font(size, bold)
        image = font.render(text, True, colour)
        rect = image.get_rect(**{anchor: pos})
        if halo is not None:
            back = font.render(text, True, halo)
            for dx, dy in ((-1, 0), (1, 0), (0, -1), (0, 1)):
                surface.blit(back, rect.move(dx, dy))
        surface.blit(image, rect)
        return rect

    # -- the static layer: area, subareas, cells ----------------------------------------------
    def _static(self, env: OSTParallelEnv) -> pygame.Surface:
        key = (id(env.search), self._surface.get_height() if self._surface else 0)
        if self._background is not None and self._background_of == key:
            return self._background
        pg = self._pg
        assert self.size is not None
        bg = pg.Surface(self.size)
        bg.fill(BG)
        tints = subarea_tints(len(env.rects))
        for i, (x0, y0, x1, y1) in enumerate(np.asarray(env.rects, dtype=float)):
            left, top = self.world_to_pixel(x0, y1)
            right, bottom = self.world_to_pixel(x1, y0)
            rect = pg.Rect(left, top, right - left, bottom - top)
            pg.draw.rect(bg, tints[i], rect)
            grid = env.search.grids[i]
            line = mix(tints[i], INK, 0.12)
            for x in grid.xs[1:-1]:
                pg.draw.line(bg, line, self._px((x, grid.ys[0])), self._px((x, grid.ys[-1])), 1)
            for y in grid.ys[1:-1]:
                pg.draw.line(bg, line, self._px((grid.xs[0], y)), self._px((grid.xs[-1], y)), 1)
            home = self._px(env.search.home[i])
            pg.draw.circle(bg, mix(tints[i], INK, 0.35), home, 3)
        for x0, y0, x1, y1 in np.asarray(env.rects, dtype=float):
            left, top = self.world_to_pixel(x0, y1)
            right, bottom = self.world_to_pixel(x1, y0)
            pg.draw.rect(bg, BORDER, pg.Rect(left, top, right - left + 1, bottom - top + 1), 1)
        font = self._font(15)
        for i, (x0, _, x1, y1) in enumerate(np.asarray(env.rects, dtype=float)):
            left, top = self.world_to_pixel(x0, y1)
            label = f"robot {i}'s subarea"
            if font.size(label)[0] + 8 > (x1 - x0) * self.scale:
                label = str(i)
            self._text(bg, label, (left + 4, top + 3), 15, FAINT_INK)
        ox, oy = self.origin
        pg.draw.rect(bg, INK, pg.Rect(ox - 1, oy - 1, self.area_px[0] + 2, self.area_px[1] + 2), 1)
        self._background, self._background_of = bg, key
        return bg

    def _draw_progress(self, surface: pygame.Surface, env: OSTParallelEnv) -> None:
        """The cells each robot has covered so far, and the one it is heading for."""
        pg = self._pg
        tints = subarea_tints(len(env.rects))
        search = env.search
        for i, grid in enumerate(search.grids):
            done = mix(tints[i], INK, 0.07)
            for k in np.flatnonzero(search.covered_of(i)).tolist():
                pg.draw.rect(surface, done, self._cell_rect(grid.bounds(k)))
            target = search.target(i)
            if target >= 0:
                pg.draw.rect(
                    surface, mix(tints[i], INK, 0.45), self._cell_rect(grid.bounds(target)), 1
                )

    def _cell_rect(self, bounds: tuple[float, float, float, float]) -> pygame.Rect:
        x0, y0, x1, y1 = bounds
        left, top = self.world_to_pixel(x0, y1)
        right, bottom = self.world_to_pixel(x1, y0)
        return self._pg.Rect(left, top, right - left, bottom - top)

    # -- the dynamic layer -------------------------------------------------------------------
    def _draw_objects(self, surface: pygame.Surface, env: OSTParallelEnv) -> None:
        pg, world = self._pg, env.world
        status = world.object_status
        for j in range(world.n_objects):
            if status[j] == DELIVERED:
                continue
            a, b = self._px(world.object_positions[j]), self._px(world.object_destinations[j])
            pg.draw.aaline(surface, mix(DEST, BG, 0.45), a, b)
            s = 5
            pg.draw.line(surface, DEST, (b[0] - s, b[1] - s), (b[0] + s, b[1] + s), 2)
            pg.draw.line(surface, DEST, (b[0] - s, b[1] + s), (b[0] + s, b[1] - s), 2)
        order = sorted(range(world.n_objects), key=lambda j: status[j] != DELIVERED)
        for j in order:  # delivered ones first, under everything else
            n = int(world.object_n[j])
            centre = self._px(world.object_positions[j])
            radius = self._len(float(world.object_radii[j]))
            if status[j] == DELIVERED:
                fill, ink, edge = DELIVERED_FILL, DELIVERED_INK, DELIVERED_INK
            else:
                fill = OBJECT_FILLS[min(n, len(OBJECT_FILLS)) - 1]
                ink = INK if n <= 2 else (255, 255, 255)
                edge = state_colour("CARRYING") if status[j] == CARRIED else INK
            pg.draw.circle(surface, fill, centre, radius)
            pg.draw.circle(surface, edge, centre, radius, 2 if status[j] == CARRIED else 1)
            self._text(surface, str(n), centre, 16, ink, bold=True, anchor="center")

    def _draw_commitments(self, surface: pygame.Surface, env: OSTParallelEnv) -> None:
        pg, world = self._pg, env.world
        for i, agent in enumerate(env.robots):
            job = agent.memory.job
            behaviour = behaviours_of(env.script).get(agent.state)
            if job is None or behaviour not in COMMITTED:
                continue
            if not 0 <= job.object_id < world.n_objects:
                continue
            a = self._px(world.robot_positions[i])
            b = self._px(world.object_positions[job.object_id])
            pg.draw.line(surface, mix(state_colour(agent.state.name), BG, 0.25), a, b, 2)

    def _draw_messages(self, surface: pygame.Surface, env: OSTParallelEnv) -> None:
        pg, pos = self._pg, env.world.robot_positions
        n = len(pos)
        for message in sorted(self._recent.values(), key=lambda m: m.id):
            age = max(0, env.tick - message.sent_tick)
            colour = mix(message_colour(message.kind), BG, 0.7 * age / MESSAGE_LINGER)
            if not 0 <= message.sender < n:
                continue
            a = self._px(pos[message.sender])
            if message.receiver < 0:  # a broadcast: a ring growing around the sender
                radius = self.robot_px + 6 + 2 * age
                pg.draw.circle(surface, colour, a, radius, 2)
                self._text(
                    surface,
                    message.kind,
                    (a[0], a[1] - radius - 1),
                    14,
                    colour,
                    anchor="midbottom",
                    halo=BG,
                )
                continue
            if not 0 <= message.receiver < n:
                continue
            b = self._px(pos[message.receiver])
            dx, dy = b[0] - a[0], b[1] - a[1]
            dist = math.hypot(dx, dy)
            if dist < 2 * self.robot_px + 2:
                continue
            ux, uy = dx / dist, dy / dist
            # Shift sideways, so that a reply and its answer do not hide each other.
            sx, sy = -uy * 3, ux * 3
            start = (a[0] + ux * (self.robot_px + 2) + sx, a[1] + uy * (self.robot_px + 2) + sy)
            tip = (b[0] - ux * (self.robot_px + 2) + sx, b[1] - uy * (self.robot_px + 2) + sy)
            pg.draw.line(surface, colour, start, tip, 2)
            head = 8
            left = (tip[0] - head * ux + head * 0.5 * uy, tip[1] - head * uy - head * 0.5 * ux)
            right = (tip[0] - head * ux - head * 0.5 * uy, tip[1] - head * uy + head * 0.5 * ux)
            pg.draw.polygon(surface, colour, [tip, left, right])
            mid = (round((start[0] + tip[0]) / 2), round((start[1] + tip[1]) / 2))
            self._text(surface, message.kind, mid, 14, colour, anchor="midbottom", halo=BG)

    def _draw_robots(self, surface: pygame.Surface, env: OSTParallelEnv) -> None:
        pg, pos = self._pg, env.world.robot_positions
        sensing = self._len(self.config.sensing_radius)
        centres = [self._px(p) for p in pos]
        for agent, c in zip(env.robots, centres, strict=True):
            if behaviours_of(env.script).get(agent.state) is Behaviour.SWEEP:
                pg.draw.circle(surface, mix(state_colour("SEARCHING"), BG, 0.6), c, sensing, 1)
        for agent, c in zip(env.robots, centres, strict=True):
            pg.draw.circle(surface, state_colour(agent.state.name), c, self.robot_px)
            pg.draw.circle(surface, INK, c, self.robot_px, 1)
        for i, c in enumerate(centres):
            self._text(
                surface,
                str(i),
                (c[0] + self.robot_px - 2, c[1] - self.robot_px + 2),
                15,
                INK,
                bold=True,
                anchor="bottomleft",
                halo=BG,
            )

    def _draw_header(self, surface: pygame.Surface, env: OSTParallelEnv) -> None:
        pg = self._pg
        assert self.size is not None
        pg.draw.rect(surface, (240, 240, 240), pg.Rect(0, 0, self.size[0], _HEADER_H))
        pg.draw.line(surface, BORDER, (0, _HEADER_H - 1), (self.size[0], _HEADER_H - 1))
        seconds = env.tick * self.config.dt
        text = (
            f"tick {env.tick}  ({seconds:.1f} s)    delivered {env.delivered}/"
            f"{env.world.n_objects}    messages {sum(env.channel.sent_by_kind.values())}"
        )
        rect = self._text(surface, text, (_MARGIN, _HEADER_H // 2), 20, INK, anchor="midleft")
        x = rect.right + 16
        if env.oracle.deadlocked:
            label = self._font(20, True).render(" DEADLOCK ", True, (255, 255, 255))
            box = label.get_rect(midleft=(x, _HEADER_H // 2))
            pg.draw.rect(surface, state_colour("BLOCKED"), box.inflate(0, 4))
            surface.blit(label, box)
        else:
            self._text(
                surface, "no deadlock", (x, _HEADER_H // 2), 20, (60, 130, 60), anchor="midleft"
            )
        self._text(
            surface,
            f"script {env.script.name}",
            (self.size[0] - _MARGIN, _HEADER_H // 2),
            18,
            FAINT_INK,
            anchor="midright",
        )

    def _draw_legend(self, surface: pygame.Surface, env: OSTParallelEnv) -> None:
        counts: dict[str, int] = {}
        for agent in env.robots:
            counts[agent.state.name] = counts.get(agent.state.name, 0) + 1
        x = _MARGIN * 2 + self.area_px[0] + 4
        states = [state.name for state in env.states]
        sent = env.channel.sent_by_kind
        draw_legend(self._pg, surface, self._text, x, _HEADER_H + _MARGIN, states, counts,
                    self._kinds, sent)  # fmt: skip
