"""Pictures of the grasper scene for ``GraspEnv.render()``: a side view (x
across, height up) and a plan view (x across, y up) side by side, drawn
from the state with numpy alone. The bodies are those of a trial's
snapshots (``lab::trial::snapshots``): the box, three pads with their arms,
the carriage plate and the rod, each a cuboid, filled as the convex hull of
its projected corners. The plan view draws the box and pads over the
carriage so a grasped box stays visible.
"""

from __future__ import annotations

from typing import Any, Dict, List, Sequence, Tuple

import numpy as np

#: Pixels per metre of both views (fewer where the travel is so large
#: that a view would be wider or taller than ``MAX_PX``).
SCALE = 400.0
MAX_PX = 300
#: Height (m) of the top of the side view (the rod's top is at 0.48 m).
TOP_M = 0.5
MARGIN_M = 0.03

BACKGROUND = (255, 255, 255)
FLOOR = (0xF2, 0xF2, 0xEE)
GANTRY = (0x9A, 0x9A, 0x9A)
BOX = (0x00, 0x72, 0xB2)
PAD = (0x33, 0x33, 0x33)
TARGET = (0xD5, 0x5E, 0x00)
SEPARATOR = (0xCC, 0xCC, 0xCC)

Cuboid = Tuple[np.ndarray, np.ndarray, Tuple[int, int, int]]  # centre, half-axes [3, 3], colour


def _rotate(q: Sequence[float], v: Sequence[float]) -> np.ndarray:
    """``v`` rotated by the unit quaternion ``q`` = (x, y, z, w)."""
    u, w = np.asarray(q[:3], dtype=float), float(q[3])
    v = np.asarray(v, dtype=float)
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def bodies(p: Dict[str, Any], gantry, jaws, box_centre, box_rotation) -> List[Cuboid]:
    """The cuboids of the scene with parameters ``p`` at one state."""
    home = 0.5 * p["object_size_m"][2] - p["grasp_z_m"]
    g = np.asarray(gantry, dtype=float)
    pad_z = home + g[2]
    w, h, t = p["pad_size_m"]
    half = 0.5 * np.asarray(p["object_size_m"], dtype=float)
    axes = np.array([_rotate(box_rotation, half[i] * np.eye(3)[i]) for i in range(3)])
    box = (np.asarray(box_centre, dtype=float), axes, BOX)
    top = pad_z + 0.5 * h + 0.012
    reach = p["jaw_open_radius_m"] + t
    pads, arms = [], []
    for i, a in enumerate(np.radians([0.0, 120.0, 240.0])):
        c, s = np.cos(a), np.sin(a)
        r = p["jaw_open_radius_m"] + 0.5 * t - jaws[i]
        pad_axes = np.array([[0.5 * t * c, 0.5 * t * s, 0], [-0.5 * w * s, 0.5 * w * c, 0], [0, 0, 0.5 * h]])
        pads.append((np.array([g[0] + r * c, g[1] + r * s, pad_z]), pad_axes, PAD))
        rb = r + 0.5 * t + 0.004
        arm_axes = np.array([[0.004 * c, 0.004 * s, 0], [-0.006 * s, 0.006 * c, 0], [0, 0, 0.5 * (top - pad_z)]])
        arms.append((np.array([g[0] + rb * c, g[1] + rb * s, 0.5 * (pad_z + top)]), arm_axes, GANTRY))
    plate = (np.array([g[0], g[1], top + 0.006]), np.diag([reach, reach, 0.006]), GANTRY)
    rod_half = max(0.5 * (0.48 - top - 0.012), 0.0)
    rod = (np.array([g[0], g[1], top + 0.012 + rod_half]), np.diag([0.008, 0.008, rod_half]), GANTRY)
    return [rod, plate, *arms, box, *pads]


def _turn(o, a, b) -> float:
    """The z of (a - o) x (b - o): > 0 for a counter-clockwise turn."""
    return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))


def _hull(pts: np.ndarray) -> np.ndarray:
    """The convex hull of 2-D points, counter-clockwise (monotone chain)."""
    pts = np.unique(pts, axis=0)
    if len(pts) < 3:
        return pts

    def half(points):
        out: List[np.ndarray] = []
        for q in points:
            while len(out) >= 2 and _turn(out[-2], out[-1], q) <= 0:
                out.pop()
            out.append(q)
        return out[:-1]

    return np.array(half(pts) + half(pts[::-1]))


def _fill(img: np.ndarray, poly: np.ndarray, colour) -> None:
    """Fills the convex polygon ``poly`` (pixel coordinates, either orientation) on ``img``."""
    if len(poly) < 3 or not np.all(np.isfinite(poly)):
        return
    hgt, wid = img.shape[:2]
    x0, y0 = np.floor(poly.min(axis=0)).astype(int)
    x1, y1 = np.ceil(poly.max(axis=0)).astype(int)
    x0, y0, x1, y1 = max(x0, 0), max(y0, 0), min(x1, wid - 1), min(y1, hgt - 1)
    if x0 > x1 or y0 > y1:
        return
    ys, xs = np.mgrid[y0 : y1 + 1, x0 : x1 + 1] + 0.5
    nxt = np.roll(poly, -1, axis=0)
    sign = 1.0 if np.sum(poly[:, 0] * nxt[:, 1] - nxt[:, 0] * poly[:, 1]) >= 0 else -1.0
    inside = np.ones(xs.shape, dtype=bool)
    for a, b in zip(poly, nxt):
        inside &= sign * ((b[0] - a[0]) * (ys - a[1]) - (b[1] - a[1]) * (xs - a[0])) >= 0
    img[y0 : y1 + 1, x0 : x1 + 1][inside] = colour


def _corners(body: Cuboid) -> np.ndarray:
    centre, axes, _ = body
    signs = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], dtype=float)
    return centre + signs @ axes


def draw(p: Dict[str, Any], state: Dict[str, Any], target_radius_m: float) -> np.ndarray:
    """The side and plan views of one state as an ``[H, W, 3]`` uint8 array.

    ``state``: ``gantry_m``, ``jaw_positions_m``, ``object_position_m``,
    ``object_rotation`` (the observation's fields).
    """
    (xl, xh), (yl, yh) = p["travel_x_m"], p["travel_y_m"]
    xl, xh, yl, yh = xl - MARGIN_M, xh + MARGIN_M, yl - MARGIN_M, yh + MARGIN_M
    span = max(xh - xl, yh - yl, TOP_M + MARGIN_M)
    scale = min(SCALE, MAX_PX / span)
    side_w = plan_w = int(np.ceil((xh - xl) * scale))
    hgt = int(np.ceil(max(TOP_M + MARGIN_M, yh - yl) * scale))
    gap = 4
    img = np.full((hgt, side_w + gap + plan_w, 3), BACKGROUND, dtype=np.uint8)
    img[:, side_w : side_w + gap] = SEPARATOR
    cuboids = bodies(p, state["gantry_m"], state["jaw_positions_m"], state["object_position_m"], state["object_rotation"])

    def side(pts):  # x -> column, height -> row (up), floor MARGIN_M above the bottom
        return np.stack([(pts[:, 0] - xl) * scale, hgt - (pts[:, 2] + MARGIN_M) * scale], axis=1)

    def plan(pts):  # x -> column, y -> row (up)
        mid = 0.5 * (hgt - (yh - yl) * scale)
        return np.stack([side_w + gap + (pts[:, 0] - xl) * scale, hgt - mid - (pts[:, 1] - yl) * scale], axis=1)

    floor_row = int(round(hgt - MARGIN_M * scale))
    img[floor_row:, :side_w] = FLOOR
    tx, ty = p["target_m"]
    ring = np.array([[tx + target_radius_m * np.cos(a), ty + target_radius_m * np.sin(a), 0.0] for a in np.linspace(0, 2 * np.pi, 24, endpoint=False)])
    _fill(img, _hull(plan(ring)), TARGET)
    marker = np.array([[tx - target_radius_m, 0, -0.006], [tx + target_radius_m, 0, -0.006], [tx, 0, 0.0]])
    _fill(img, _hull(side(marker)), TARGET)
    for body in cuboids:
        _fill(img, _hull(side(_corners(body))), body[2])
    for body in cuboids:  # rod and plate first: the box and pads stay visible
        _fill(img, _hull(plan(_corners(body))), body[2])
    return img
