"""A picture of what the node shows in RViz, without a plotting library:
the map, the safe set grid the node published (``nav_msgs/OccupancyGrid``)
and its markers (``visualization_msgs/MarkerArray``), as a PNG (zlib and
struct only)."""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

import numpy as np

SCALE = 160  # pixels a metre


def _png(path: Path, rgb: np.ndarray) -> None:
    h, w, _ = rgb.shape
    raw = b"".join(b"\x00" + rgb[h - 1 - j].astype(np.uint8).tobytes() for j in range(h))  # y up

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
    png += chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b"")
    path.write_bytes(png)


def _dot(img: np.ndarray, x: float, y: float, r: int, colour) -> None:
    h, w, _ = img.shape
    cx, cy = int(round(x * SCALE)), int(round(y * SCALE))
    for j in range(max(cy - r, 0), min(cy + r + 1, h)):
        for i in range(max(cx - r, 0), min(cx + r + 1, w)):
            if (i - cx) ** 2 + (j - cy) ** 2 <= r * r:
                img[j, i] = colour


def _line(img: np.ndarray, a, b, colour, width: int = 1) -> None:
    n = int(max(abs(b[0] - a[0]), abs(b[1] - a[1])) * SCALE) + 1
    for s in np.linspace(0.0, 1.0, n + 1):
        _dot(img, a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1]), width, colour)


def render(path: Path, occ: np.ndarray, res: float, grid, markers, robot, person) -> None:
    """``occ``: the map's cells (row-major from y = 0) at ``res``; ``grid``
    and ``markers``: the decoded messages; ``robot``: ``(x, y, theta)``;
    ``person``: ``(x, y, radius)``."""
    h, w = occ.shape
    img = np.full((int(h * res * SCALE), int(w * res * SCALE), 3), 255, dtype=np.uint8)
    # the safe set: inside C pale green, outside pale red
    g = np.asarray(grid.data, dtype=np.int16).reshape(grid.info.height, grid.info.width)
    gr, ox, oy = grid.info.resolution, grid.info.origin.position.x, grid.info.origin.position.y
    for j in range(g.shape[0]):
        for i in range(g.shape[1]):
            x0, y0 = ox + i * gr, oy + j * gr
            c = (200, 235, 200) if g[j, i] == 0 else (245, 205, 205)
            i0, j0 = int(max(x0, 0) * SCALE), int(max(y0, 0) * SCALE)
            i1, j1 = int(max(x0 + gr, 0) * SCALE), int(max(y0 + gr, 0) * SCALE)
            img[j0:j1, i0:i1] = c
    # the map's walls, the person the scanner sees
    for j, i in zip(*np.nonzero(occ)):
        img[int(j * res * SCALE):int((j + 1) * res * SCALE), int(i * res * SCALE):int((i + 1) * res * SCALE)] = (60, 60, 60)
    _dot(img, person[0], person[1], int(person[2] * SCALE), (200, 120, 60))
    # the robot (its disk, 0.2 m), then the markers over it
    _dot(img, robot[0], robot[1], int(0.2 * SCALE), (150, 160, 220))
    for m in markers.markers:
        c = tuple(int(255 * v) for v in (m.color.r, m.color.g, m.color.b))
        pts = [(p.x, p.y) for p in m.points]
        if m.type == 4:  # the level set
            for a, b in zip(pts, pts[1:]):
                _line(img, a, b, c, 2)
        elif m.type == 0 and len(pts) == 2:  # a command
            _line(img, pts[0], pts[1], c, 3 if m.id == 3 else 2)
        elif m.type == 2:  # the braking point
            _dot(img, m.pose.position.x, m.pose.position.y, 6, c)
    _png(path, img)
