"""Occupancy maps in the ROS map_server format: reading, writing, generated
rooms, and the boxes that make a map's obstacles solid in MuJoCo.

The filter reads the same YAML + PGM through ``lbcbf.World.from_map``, so
both sides see one map: occupied and unknown cells are obstacles."""

from __future__ import annotations

import dataclasses
import os
import pathlib

import numpy as np
import yaml


@dataclasses.dataclass
class OccupancyMap:
    """Cells (row 0 is the top of the map, as in the image), ``True`` where
    the cell is an obstacle (occupied or unknown), the cell size [m] and the
    pose of the lower-left pixel's corner."""

    blocked: np.ndarray
    resolution: float
    origin: tuple[float, float]

    @property
    def shape(self) -> tuple[int, int]:
        return self.blocked.shape

    def cell_center(self, row: int, col: int) -> tuple[float, float]:
        h = self.blocked.shape[0]
        return (
            self.origin[0] + (col + 0.5) * self.resolution,
            self.origin[1] + (h - row - 0.5) * self.resolution,
        )

    def cell_of(self, x: float, y: float) -> tuple[int, int]:
        h = self.blocked.shape[0]
        col = int(np.floor((x - self.origin[0]) / self.resolution))
        row = h - 1 - int(np.floor((y - self.origin[1]) / self.resolution))
        return row, col


def read_pgm(path: pathlib.Path) -> np.ndarray:
    """A binary (P5, 8-bit) PGM as a ``(rows, cols)`` uint8 array."""
    data = path.read_bytes()
    tokens: list[bytes] = []
    i = 0
    while len(tokens) < 4:
        while data[i : i + 1].isspace():
            i += 1
        if data[i : i + 1] == b"#":
            while data[i : i + 1] not in (b"\n", b""):
                i += 1
            continue
        j = i
        while not data[j : j + 1].isspace():
            j += 1
        tokens.append(data[i:j])
        i = j
    if tokens[0] != b"P5" or int(tokens[3]) > 255:
        raise ValueError(f"{path}: only 8-bit binary PGM (P5) is read")
    w, h = int(tokens[1]), int(tokens[2])
    pixels = np.frombuffer(data[i + 1 : i + 1 + w * h], dtype=np.uint8)
    if pixels.size != w * h:
        raise ValueError(f"{path}: {pixels.size} pixels, expected {w * h}")
    return pixels.reshape(h, w)


def load(yaml_path: str | pathlib.Path) -> OccupancyMap:
    """A map_server map (trinary mode): occupied if p >= occupied_thresh,
    free if p <= free_thresh, else unknown, with p = (255 - v) / 255 (v / 255
    when ``negate``); unknown counts as an obstacle."""
    yaml_path = pathlib.Path(yaml_path)
    meta = yaml.safe_load(yaml_path.read_text())
    px = read_pgm(yaml_path.parent / meta["image"]).astype(float)
    p = px / 255.0 if meta.get("negate", 0) else (255.0 - px) / 255.0
    free = p <= float(meta["free_thresh"])
    origin = meta["origin"]
    if abs(float(origin[2])) > 0.0:
        raise ValueError(f"{yaml_path}: origin yaw {origin[2]} (only 0 is handled)")
    return OccupancyMap(~free, float(meta["resolution"]), (float(origin[0]), float(origin[1])))


def _write_atomically(path: pathlib.Path, data: bytes) -> None:
    """Writes ``data`` to ``path`` through a temporary file renamed over it,
    so that a reader (another campaign worker writing the same seed's room)
    never sees a file half written."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def save(m: OccupancyMap, yaml_path: pathlib.Path) -> pathlib.Path:
    """Writes ``m`` as YAML + PGM (obstacles black, free white)."""
    h, w = m.blocked.shape
    img = np.where(m.blocked, 0, 254).astype(np.uint8)
    pgm = yaml_path.with_suffix(".pgm")
    _write_atomically(pgm, f"P5\n{w} {h}\n255\n".encode() + img.tobytes())
    _write_atomically(yaml_path, (
        f"image: {pgm.name}\nresolution: {m.resolution}\n"
        f"origin: [{m.origin[0]}, {m.origin[1]}, 0.0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
    ).encode())
    return yaml_path


def generated_room(seed: int, size: float = 4.0, resolution: float = 0.05, posts: int = 6) -> OccupancyMap:
    """A walled square room of side ``size`` [m] with ``posts`` random
    rectangular posts (0.15-0.5 m), seeded."""
    rng = np.random.default_rng(seed)
    n = int(round(size / resolution))
    blocked = np.zeros((n, n), dtype=bool)
    blocked[:2, :] = blocked[-2:, :] = blocked[:, :2] = blocked[:, -2:] = True
    for _ in range(posts):
        hw = rng.integers(3, 10, size=2)
        r0 = rng.integers(8, n - 8 - hw[0])
        c0 = rng.integers(8, n - 8 - hw[1])
        blocked[r0 : r0 + hw[0], c0 : c0 + hw[1]] = True
    return OccupancyMap(blocked, resolution, (0.0, 0.0))


def boxes(m: OccupancyMap) -> np.ndarray:
    """The obstacle cells as axis-aligned boxes ``(cx, cy, half_x, half_y)``
    [m]: runs of blocked cells in each row, merged with identical runs of
    the rows below (exact cover, no overlap)."""
    h, w = m.blocked.shape
    open_runs: dict[tuple[int, int], int] = {}  # (c0, c1) -> first row
    out: list[tuple[int, int, int, int]] = []
    for r in range(h + 1):
        runs = set()
        if r < h:
            row = np.concatenate(([False], m.blocked[r], [False]))
            d = np.flatnonzero(np.diff(row.astype(np.int8)))
            runs = set(zip(d[0::2].tolist(), d[1::2].tolist()))
        for run in list(open_runs):
            if run not in runs:
                out.append((open_runs.pop(run), r, *run))
        for run in runs:
            open_runs.setdefault(run, r)
    res = m.resolution
    result = np.empty((len(out), 4))
    for k, (r0, r1, c0, c1) in enumerate(out):
        x0 = m.origin[0] + c0 * res
        x1 = m.origin[0] + c1 * res
        y1 = m.origin[1] + (h - r0) * res
        y0 = m.origin[1] + (h - r1) * res
        result[k] = (0.5 * (x0 + x1), 0.5 * (y0 + y1), 0.5 * (x1 - x0), 0.5 * (y1 - y0))
    return result


def interior_boxes(m: OccupancyMap) -> np.ndarray:
    """``boxes`` of the obstacle cells that touch free space (a cell with a
    free 8-neighbour) plus nothing else: what a robot inside the free space
    can touch or see. Large unknown regions become a thin shell."""
    b = m.blocked
    pad = np.pad(~b, 1, constant_values=False)
    near_free = np.zeros_like(b)
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            near_free |= pad[1 + dr : 1 + dr + b.shape[0], 1 + dc : 1 + dc + b.shape[1]]
    shell = OccupancyMap(b & near_free, m.resolution, m.origin)
    return boxes(shell)
