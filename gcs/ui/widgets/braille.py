"""A braille-dot canvas: each terminal cell holds 2 x 4 dots (pure, no Textual).

``Viewport`` maps world coordinates onto dot coordinates (optionally with equal scale on
both axes: a braille dot is about square in a 1:2 terminal cell). ``BrailleCanvas``
collects dots in named layers; ``lines()`` renders Rich Text rows where a later layer's
style wins in a cell.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from rich.text import Text

_BITS = ((0x01, 0x08), (0x02, 0x10), (0x04, 0x20), (0x40, 0x80))  # [row][col]
BRAILLE_BASE = 0x2800


@dataclass(frozen=True)
class Viewport:
    """World box (x0..x1, y0..y1) on a ``width`` x ``height`` dot grid, y up."""

    x0: float
    x1: float
    y0: float
    y1: float
    width: int
    height: int

    @classmethod
    def fit(cls, xs: Sequence[float], ys: Sequence[float], width: int, height: int,
            margin: float = 0.08, equal: bool = False, min_span: float = 1.0) -> Viewport:
        """A viewport holding all points with a margin; ``equal`` keeps 1 m = 1 m."""
        if not xs:
            xs, ys = [0.0], [0.0]
        x0, x1, y0, y1 = min(xs), max(xs), min(ys), max(ys)
        sx, sy = max(x1 - x0, min_span), max(y1 - y0, min_span)
        cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
        sx, sy = sx * (1 + 2 * margin), sy * (1 + 2 * margin)
        if equal and width > 1 and height > 1:
            scale = max(sx / (width - 1), sy / (height - 1))
            sx, sy = scale * (width - 1), scale * (height - 1)
        return cls(cx - sx / 2, cx + sx / 2, cy - sy / 2, cy + sy / 2, width, height)

    def contains(self, x: float, y: float) -> bool:
        return self.x0 <= x <= self.x1 and self.y0 <= y <= self.y1

    def to_dot(self, x: float, y: float) -> tuple[int, int]:
        """Dot column and row (row 0 at the top) of a world point."""
        fx = (x - self.x0) / (self.x1 - self.x0) if self.x1 > self.x0 else 0.5
        fy = (y - self.y0) / (self.y1 - self.y0) if self.y1 > self.y0 else 0.5
        return (int(round(fx * (self.width - 1))),
                int(round((1.0 - fy) * (self.height - 1))))


class BrailleCanvas:
    """``cols`` x ``rows`` cells (dots: 2*cols x 4*rows), dots kept per layer."""

    def __init__(self, cols: int, rows: int) -> None:
        self.cols, self.rows = max(1, cols), max(1, rows)
        self.width, self.height = 2 * self.cols, 4 * self.rows
        self._layers: dict[str, bytearray] = {}
        self._order: list[str] = []

    def layer(self, style: str) -> bytearray:
        """The cell bit array of a layer (created on first use; later layers on top)."""
        if style not in self._layers:
            self._layers[style] = bytearray(self.cols * self.rows)
            self._order.append(style)
        return self._layers[style]

    def dot(self, x: int, y: int, style: str) -> None:
        """Set dot (x, y), y down; outside the canvas is ignored."""
        if 0 <= x < self.width and 0 <= y < self.height:
            self.layer(style)[(y >> 2) * self.cols + (x >> 1)] |= _BITS[y & 3][x & 1]

    def line(self, x0: int, y0: int, x1: int, y1: int, style: str) -> None:
        """Dots from (x0, y0) to (x1, y1) (Bresenham)."""
        dx, dy = abs(x1 - x0), -abs(y1 - y0)
        sx, sy = (1 if x0 < x1 else -1), (1 if y0 < y1 else -1)
        err = dx + dy
        for _ in range(dx - dy + 1):
            self.dot(x0, y0, style)
            if x0 == x1 and y0 == y1:
                return
            e2 = 2 * err
            if e2 >= dy:
                err += dy
                x0 += sx
            if e2 <= dx:
                err += dx
                y0 += sy

    def polyline(self, view: Viewport, points: Iterable[tuple[float, float]], style: str,
                 max_jump: int | None = None) -> None:
        """World points joined by lines (a jump longer than ``max_jump`` dots is a gap)."""
        last: tuple[int, int] | None = None
        for x, y in points:
            if not (math.isfinite(x) and math.isfinite(y)):
                last = None
                continue
            p = view.to_dot(x, y)
            if last is None:
                self.dot(*p, style)
            elif max_jump is not None and max(abs(p[0] - last[0]), abs(p[1] - last[1])) > max_jump:
                self.dot(*p, style)
            else:
                self.line(*last, *p, style)
            last = p

    def char_at(self, col: int, row: int) -> str:
        """The braille character of a cell (all layers together)."""
        bits = 0
        for arr in self._layers.values():
            bits |= arr[row * self.cols + col]
        return chr(BRAILLE_BASE + bits) if bits else " "

    def clear(self, style: str) -> None:
        """Remove every dot of one layer."""
        arr = self._layers.get(style)
        if arr is not None:
            arr[:] = bytes(len(arr))

    def lines(self) -> list[Text]:
        """Rich Text rows; a cell takes the style of the topmost layer with a dot in it."""
        out = []
        layers = [(style, self._layers[style]) for style in self._order]
        for row in range(self.rows):
            text = Text(no_wrap=True, overflow="crop")
            base = row * self.cols
            run: list[str] = []
            run_style = ""
            for col in range(self.cols):
                bits, style = 0, ""
                for name, arr in layers:
                    b = arr[base + col]
                    if b:
                        bits |= b
                        style = name
                if style != run_style and run:
                    text.append("".join(run), run_style or None)
                    run = []
                run_style = style
                run.append(chr(BRAILLE_BASE + bits) if bits else " ")
            if run:
                text.append("".join(run), run_style or None)
            out.append(text)
        return out
