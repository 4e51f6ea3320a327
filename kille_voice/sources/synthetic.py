"""A deterministic RGB-D scene renderer: textured boxes and cylinders before a textured wall.

It stands in for the Kinect in tests, demos and benchmarks, so it imitates what matters to
perception: perspective projection with the Kinect intrinsics, a z-buffer, depth in mm along
the optical axis, the sensor's depth noise (grows with z squared), disparity quantisation,
and the shadow holes the IR projector's baseline leaves beside every object. Every named
object gets its own texture, seeded by its name, and every box face (and every side of a
cylinder) looks different, so turning an object changes what SIFT sees, as with real things.

Rendering is ray casting per object inside its screen bounding box, in numpy, with one
``cv2.remap`` from a texture atlas per object; a frame takes a few tens of milliseconds.
"""

from __future__ import annotations

import hashlib
import math
import string
import threading
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Sequence

import cv2
import numpy as np

from kille_voice.errors import KilleError
from kille_voice.frames import Frame, Intrinsics
from kille_voice.language.names import plain_name as normalise_name

WALL_MM = 1500.0            # behind the default 700-1000 mm band, as a room wall would be
TEXTURE_PX_PER_MM = 1.2     # texture resolution; ~2x the image's at 850 mm, so no aliasing
KINECT_BASELINE_MM = 75.0   # IR projector to IR camera
DISPARITY_STEP_PX = 1 / 8   # the Kinect reports disparity in 1/8 pixel
MIN_RANGE_MM, MAX_RANGE_MM = 500.0, 4000.0
SHAPES = ("box", "cylinder")


@dataclass(frozen=True)
class CatalogEntry:
    """Shape and size (width, height, depth in mm; a cylinder's width is its diameter)."""

    shape: str
    size_mm: tuple[float, float, float]

    def __post_init__(self) -> None:
        if self.shape not in SHAPES:
            raise ValueError(f"shape must be one of {SHAPES}")
        if len(self.size_mm) != 3 or min(self.size_mm) <= 0:
            raise ValueError("size_mm must be three positive lengths")


# The thesis's objects (section 5.1) at plausible sizes.
CATALOG: dict[str, CatalogEntry] = {
    "apple": CatalogEntry("cylinder", (80, 80, 80)),
    "banana": CatalogEntry("box", (190, 45, 45)),
    "bear": CatalogEntry("cylinder", (130, 210, 130)),
    "book": CatalogEntry("box", (160, 230, 35)),
    "bottle": CatalogEntry("cylinder", (75, 250, 75)),
    "box": CatalogEntry("box", (200, 150, 150)),
    "cap": CatalogEntry("cylinder", (190, 90, 190)),
    "car": CatalogEntry("box", (190, 75, 85)),
    "cup": CatalogEntry("cylinder", (85, 100, 85)),
    "gnome": CatalogEntry("cylinder", (100, 230, 100)),
    "paint can": CatalogEntry("cylinder", (165, 185, 165)),
    "shoe": CatalogEntry("box", (270, 110, 100)),
    "shoebox": CatalogEntry("box", (320, 120, 200)),
}


def _seed(*parts: object) -> int:
    digest = hashlib.sha256("\x1f".join(str(p) for p in parts).encode()).digest()
    return int.from_bytes(digest[:8], "little")


def make_catalog_object(name: str) -> CatalogEntry:
    """A deterministic shape and size for any name (the catalog's entry when it has one)."""
    name = normalise_name(name)
    if name in CATALOG:
        return CATALOG[name]
    rng = np.random.default_rng(_seed("shape", name))
    if rng.random() < 0.5:
        w, h, d = rng.uniform(90, 260), rng.uniform(90, 240), rng.uniform(40, 180)
        return CatalogEntry("box", (round(w), round(h), round(d)))
    diameter, h = rng.uniform(70, 180), rng.uniform(80, 240)
    return CatalogEntry("cylinder", (round(diameter), round(h), round(diameter)))


@dataclass(frozen=True)
class SceneObject:
    """One object in a rendered scene: centre position in camera mm and yaw about the y axis.

    Yaw turns the object about the vertical axis; at 0 the object's front faces the camera,
    at 90 its right side does. Shape and size come from the catalog unless given.
    """

    name: str
    position_mm: tuple[float, float, float] = (0.0, 0.0, 850.0)
    yaw_deg: float = 0.0
    shape: str | None = None
    size_mm: tuple[float, float, float] | None = None

    def __post_init__(self) -> None:
        if not normalise_name(self.name):
            raise ValueError("a scene object needs a name")
        if len(self.position_mm) != 3 or not all(math.isfinite(float(c)) for c in self.position_mm):
            raise ValueError("position_mm must be three finite numbers")
        if self.position_mm[2] <= 0:
            raise ValueError("an object must be in front of the camera (z > 0)")
        if not math.isfinite(float(self.yaw_deg)):
            raise ValueError("yaw_deg must be finite")
        entry = make_catalog_object(self.name)
        object.__setattr__(self, "position_mm", tuple(float(c) for c in self.position_mm))
        object.__setattr__(self, "shape", self.shape or entry.shape)
        object.__setattr__(self, "size_mm", tuple(float(s) for s in (self.size_mm or entry.size_mm)))
        CatalogEntry(self.shape, self.size_mm)   # validates both

    def to_dict(self) -> dict:
        return {"name": self.name, "position_mm": list(self.position_mm), "yaw_deg": self.yaw_deg,
                "shape": self.shape, "size_mm": list(self.size_mm)}


# ---------------------------------------------------------------- textures

_FONTS = (cv2.FONT_HERSHEY_SIMPLEX, cv2.FONT_HERSHEY_DUPLEX, cv2.FONT_HERSHEY_COMPLEX,
          cv2.FONT_HERSHEY_TRIPLEX, cv2.FONT_HERSHEY_SCRIPT_SIMPLEX)


def _colour(rng: np.random.Generator, base_hue: float) -> tuple[int, int, int]:
    hue = (base_hue + rng.normal(0, 40)) % 180
    hsv = np.uint8([[[hue, rng.integers(60, 256), rng.integers(40, 256)]]])
    return tuple(int(c) for c in cv2.cvtColor(hsv, cv2.COLOR_HSV2BGR)[0, 0])


@lru_cache(maxsize=256)
def texture(key: str, width: int, height: int, density: float = 1.0) -> np.ndarray:
    """A rich, distinctive texture seeded by ``key``: shapes, strokes and lettering.

    Cached because a presentation renders the same faces many times; callers never write to
    the returned array (it is marked read-only).
    """
    rng = np.random.default_rng(_seed("texture", key))
    base_hue = float(_seed("hue", key.split("/")[0]) % 180)
    image = np.empty((height, width, 3), np.uint8)
    image[:] = _colour(rng, base_hue)
    # A soft gradient so flat areas are not perfectly flat.
    ramp = np.linspace(-25, 25, width, dtype=np.float32)[None, :, None]
    image = np.clip(image.astype(np.float32) + ramp * rng.uniform(-1, 1), 0, 255).astype(np.uint8)
    scale = TEXTURE_PX_PER_MM
    # Marks sized to the face (small objects get small marks, or they would carry only two
    # or three of them) and dense enough that SIFT finds detail everywhere.
    small_mm = min(width, height) / scale
    largest_mm = float(np.clip(0.3 * small_mm, 8, 28))
    count = max(12, int(density * width * height / (350 * scale * scale)))
    for _ in range(count):
        kind = rng.integers(0, 6)
        colour = _colour(rng, base_hue + rng.choice([0, 60, 120]))
        x, y = int(rng.integers(0, width)), int(rng.integers(0, height))
        size = max(3, int(rng.uniform(4, largest_mm) * scale))
        thick = max(1, int(rng.integers(1, 4) * min(1.0, largest_mm / 20)))
        if kind == 0:
            cv2.rectangle(image, (x, y), (x + size, y + int(size * rng.uniform(0.4, 1.6))),
                          colour, -1 if rng.random() < 0.6 else thick)
        elif kind == 1:
            cv2.circle(image, (x, y), max(2, size // 2), colour,
                       -1 if rng.random() < 0.6 else thick, lineType=cv2.LINE_AA)
        elif kind == 2:
            pts = np.array([[x + rng.integers(-size, size + 1), y + rng.integers(-size, size + 1)]
                            for _ in range(rng.integers(3, 6))], np.int32)
            cv2.fillPoly(image, [pts], colour, lineType=cv2.LINE_AA)
        elif kind == 3:
            cv2.line(image, (x, y), (x + int(rng.integers(-2, 3) * size),
                                     y + int(rng.integers(-2, 3) * size)),
                     colour, thick + 1, lineType=cv2.LINE_AA)
        else:
            letters = "".join(rng.choice(list(string.ascii_uppercase + string.digits),
                                         size=int(rng.integers(1, 4))))
            # Hershey capitals are about 22 px high at scale 1.
            font_scale = size / 22 * rng.uniform(0.8, 1.3)
            cv2.putText(image, letters, (x - size, y), _FONTS[int(rng.integers(0, len(_FONTS)))],
                        font_scale, colour, max(1, int(font_scale * 2)), cv2.LINE_AA)
    image.setflags(write=False)
    return image


def _wall(width: int, height: int) -> np.ndarray:
    # The wall is seen from a fixed place, so its texture is simply the image behind.
    # Sparser than an object's texture: a wall with a few posters, not a collage.
    return texture("wall", width, height, 0.2)


# ---------------------------------------------------------------- geometry

def _rotation(yaw_deg: float) -> np.ndarray:
    a = math.radians(yaw_deg)
    c, s = math.cos(a), math.sin(a)
    # Rotation about the camera's y axis (pointing down); positive yaw turns the front
    # face towards the camera's left, so the object's right side comes into view.
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _screen_box(obj: SceneObject, intr: Intrinsics, width: int, height: int):
    hx, hy, hz = (s / 2 for s in obj.size_mm)
    r = math.hypot(hx, hz)
    cx, cy, cz = obj.position_mm
    corners = np.array([[cx + sx * r, cy + sy * hy, cz + sz * r]
                        for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    if (corners[:, 2] <= 10).any():
        return None
    u = intr.fx * corners[:, 0] / corners[:, 2] + intr.cx
    v = intr.fy * corners[:, 1] / corners[:, 2] + intr.cy
    x0, x1 = max(0, int(math.floor(u.min()))), min(width, int(math.ceil(u.max())) + 1)
    y0, y1 = max(0, int(math.floor(v.min()))), min(height, int(math.ceil(v.max())) + 1)
    if x0 >= x1 or y0 >= y1:
        return None
    return x0, y0, x1, y1


def _atlas(keys_sizes: list[tuple[str, int, int]]):
    """Stack face textures vertically; return the atlas and each face's (x0, y0, w, h)."""
    width = max(w for _, w, _ in keys_sizes)
    offsets, y = [], 0
    for _, w, h in keys_sizes:
        offsets.append((0, y, w, h))
        y += h + 2
    atlas = np.zeros((y, width, 3), np.uint8)
    for (key, w, h), (ox, oy, _, _) in zip(keys_sizes, offsets):
        atlas[oy:oy + h, ox:ox + w] = texture(key, w, h)
    return atlas, offsets


@lru_cache(maxsize=128)
def _object_atlas(name: str, shape: str, size_mm: tuple[float, float, float]):
    w, h, d = size_mm
    px = TEXTURE_PX_PER_MM
    if shape == "box":
        faces = [("front", w, h), ("back", w, h), ("left", d, h), ("right", d, h),
                 ("top", w, d), ("bottom", w, d)]
    else:
        faces = [("side", math.pi * w, h), ("top", w, w), ("bottom", w, w)]
    atlas, offsets = _atlas([(f"{name}/{face}", max(8, int(a * px)), max(8, int(b * px)))
                             for face, a, b in faces])
    atlas.setflags(write=False)
    return atlas, tuple(offsets)


_LIGHT = np.array([-0.35, -0.5, -1.0]) / np.linalg.norm([-0.35, -0.5, -1.0])


def _cast(obj: SceneObject, rays: np.ndarray):
    """Ray-cast one object. rays: (..., 3) directions with z = 1 (so t is depth in mm).

    Returns depth (inf = miss), face index, texture coordinates (s, t) in 0..1 and the
    world-space normal for shading.
    """
    rot = _rotation(obj.yaw_deg)
    centre = np.asarray(obj.position_mm)
    o = -rot.T @ centre                       # camera origin in object coordinates
    d = rays @ rot                            # = (rot.T @ ray) for every ray
    hx, hy, hz = (s / 2 for s in obj.size_mm)
    shape = rays.shape[:-1]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        if obj.shape == "box":
            half = np.array([hx, hy, hz])
            t1 = (-half - o) / d
            t2 = (half - o) / d
            tmin, tmax = np.minimum(t1, t2), np.maximum(t1, t2)
            tmin = np.where(np.isnan(tmin), -np.inf, tmin)
            tmax = np.where(np.isnan(tmax), np.inf, tmax)
            near, far = tmin.max(axis=-1), tmax.min(axis=-1)
            axis = tmin.argmax(axis=-1)
            hit = (near <= far) & (near > 0)
            t = np.where(hit, near, np.inf)
            p = o + d * np.where(hit, near, 0)[..., None]
            sign_positive = np.take_along_axis(d, axis[..., None], -1)[..., 0] < 0
            # face order: front(-z) back(+z) left(-x) right(+x) top(-y) bottom(+y)
            face = np.select([(axis == 2) & ~sign_positive, axis == 2,
                              (axis == 0) & ~sign_positive, axis == 0,
                              (axis == 1) & ~sign_positive], [0, 1, 2, 3, 4], 5)
            px, py, pz = p[..., 0], p[..., 1], p[..., 2]
            s = np.select([face == 0, face == 1, face == 2, face == 3],
                          [(px + hx) / (2 * hx), (hx - px) / (2 * hx),
                           (hz - pz) / (2 * hz), (pz + hz) / (2 * hz)], (px + hx) / (2 * hx))
            tt = np.where(face >= 4, (pz + hz) / (2 * hz), (py + hy) / (2 * hy))
            normals_local = np.array([[0, 0, -1], [0, 0, 1], [-1, 0, 0], [1, 0, 0],
                                      [0, -1, 0], [0, 1, 0]], float)
            normal = normals_local[face] @ rot.T
        else:
            r = hx
            a = d[..., 0] ** 2 + d[..., 2] ** 2
            b = 2 * (o[0] * d[..., 0] + o[2] * d[..., 2])
            c = o[0] ** 2 + o[2] ** 2 - r * r
            disc = b * b - 4 * a * c
            t_side = (-b - np.sqrt(np.where(disc >= 0, disc, np.nan))) / (2 * a)
            y_side = o[1] + t_side * d[..., 1]
            side_ok = (disc >= 0) & (t_side > 0) & (np.abs(y_side) <= hy)
            t_side = np.where(side_ok, t_side, np.inf)
            t_caps = []
            for plane in (-hy, hy):               # top (-y), bottom (+y)
                tc = (plane - o[1]) / d[..., 1]
                xc, zc = o[0] + tc * d[..., 0], o[2] + tc * d[..., 2]
                ok = (tc > 0) & (xc * xc + zc * zc <= r * r)
                t_caps.append(np.where(ok, tc, np.inf))
            stack = np.stack([t_side, *t_caps], axis=-1)
            face = np.nan_to_num(stack, nan=np.inf).argmin(axis=-1)
            t = np.nan_to_num(stack, nan=np.inf).min(axis=-1)
            hit = np.isfinite(t)
            p = o + d * np.where(hit, t, 0)[..., None]
            px, py, pz = p[..., 0], p[..., 1], p[..., 2]
            angle = np.arctan2(px, -pz)           # 0 at the front, increasing to the right
            s = np.where(face == 0, (angle + np.pi) / (2 * np.pi), (px + r) / (2 * r))
            tt = np.where(face == 0, (py + hy) / (2 * hy), (pz + r) / (2 * r))
            n_side = np.stack([px / r, np.zeros_like(px), pz / r], axis=-1)
            n_cap = np.zeros(shape + (3,))
            n_cap[..., 1] = np.where(face == 1, -1.0, 1.0)
            normal = np.where((face == 0)[..., None], n_side, n_cap) @ rot.T
    return t, face, np.clip(np.nan_to_num(s), 0, 1), np.clip(np.nan_to_num(tt), 0, 1), normal


def _shadow_holes(depth: np.ndarray, fb: float) -> np.ndarray:
    """Pixels the IR projector cannot light: left of every foreground edge.

    With the projector to the camera's right, a background pixel u is hidden when a nearer
    pixel u + s has a disparity at least s larger (its ray to the projector is blocked).
    """
    valid = depth > 0
    disparity = np.where(valid, fb / np.maximum(depth, 1.0), 0.0).astype(np.float32)
    shadow = np.zeros(depth.shape, bool)
    if not valid.any():
        return shadow
    low = disparity[valid].min()
    span = int(math.ceil(disparity[valid].max() - low))
    near = np.argwhere(disparity > low + 1)
    if span < 1 or not len(near):
        return shadow
    # Only the rows and columns around nearer things can be shadowed.
    (r0, c0), (r1, c1) = near.min(axis=0), near.max(axis=0) + 1
    c0 = max(0, c0 - span)
    crop = disparity[r0:r1, c0:c1]
    hidden = shadow[r0:r1, c0:c1]
    for s in range(1, min(span, 80) + 1):
        if s >= crop.shape[1]:
            break
        hidden[:, :-s] |= crop[:, s:] - crop[:, :-s] >= s
    return shadow


def render_scene(objects: Sequence[SceneObject], seed: int = 0, noise: bool = True,
                 width: int = 640, height: int = 480,
                 intrinsics: Intrinsics | None = None) -> Frame:
    """Render the objects in front of the wall as the Kinect would see them."""
    if width < 16 or height < 16 or width > 4096 or height > 4096:
        raise ValueError("width and height must be between 16 and 4096 pixels")
    intr = intrinsics or Intrinsics(cx=(width - 1) / 2, cy=(height - 1) / 2)
    rgb = _wall(width, height).astype(np.float32)
    depth = np.full((height, width), WALL_MM, np.float32)
    for obj in objects:
        box = _screen_box(obj, intr, width, height)
        if box is None:
            continue
        x0, y0, x1, y1 = box
        us, vs = np.meshgrid(np.arange(x0, x1), np.arange(y0, y1))
        rays = np.stack([(us - intr.cx) / intr.fx, (vs - intr.cy) / intr.fy,
                         np.ones(us.shape)], axis=-1)
        t, face, s, tt, normal = _cast(obj, rays)
        visible = t < depth[y0:y1, x0:x1]
        if not visible.any():
            continue
        atlas, offsets = _object_atlas(normalise_name(obj.name), obj.shape, obj.size_mm)
        off = np.array(offsets, np.float64)
        map_x = (off[face, 0] + s * (off[face, 2] - 1)).astype(np.float32)
        map_y = (off[face, 1] + tt * (off[face, 3] - 1)).astype(np.float32)
        colour = cv2.remap(atlas, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        shade = 0.5 + 0.6 * np.clip(normal @ _LIGHT, 0, 1)
        patch = colour.astype(np.float32) * shade[..., None]
        rgb[y0:y1, x0:x1][visible] = patch[visible]
        depth[y0:y1, x0:x1][visible] = t[visible]
    fb = intr.fx * KINECT_BASELINE_MM
    if noise:
        rng = np.random.default_rng(seed)
        clean = depth.astype(np.float32)
        rgb += rng.standard_normal(rgb.shape, dtype=np.float32) * 2.0
        # Axial noise sigma ~ 1.425e-6 z^2 mm (Khoshelham & Elberink 2012), then the
        # disparity quantisation that gives the Kinect its depth steps.
        noisy = clean + rng.standard_normal(clean.shape, dtype=np.float32) * (1.425e-6 * clean * clean)
        step = np.float32(DISPARITY_STEP_PX)
        depth = np.float32(fb) / (np.round(np.float32(fb) / noisy / step) * step)
        holes = _shadow_holes(clean, fb)
        edges = cv2.dilate((np.abs(cv2.Laplacian(clean, cv2.CV_32F)) > 40).astype(np.uint8),
                           np.ones((3, 3), np.uint8)) > 0
        # Mixed pixels at depth edges often read nothing; a few random dropouts elsewhere.
        chance = rng.random(depth.shape, dtype=np.float32)
        holes |= edges & (chance < 0.3)
        holes |= chance > 0.998
        depth[holes] = 0
    depth[(depth < MIN_RANGE_MM) | (depth > MAX_RANGE_MM)] = 0
    return Frame(rgb=np.clip(rgb, 0, 255).astype(np.uint8),
                 depth=np.round(depth).astype(np.uint16), intrinsics=intr)


# ---------------------------------------------------------------- a scene you can drive

# Where a new object goes when no side is given: the middle first, then outwards, so two or
# three objects stand apart (the segmenter needs a gap) and inside the default 700-1000 mm
# band. 180 mm apart clears the widest catalogue object but the shoebox (320 mm).
SLOTS_X_MM = (0.0, -180.0, 180.0, -360.0, 360.0)
TABLE_Y_MM = 115.0          # objects stand on one table: bottom at y = 115 mm (camera y down)
STEP_X_MM = 60.0            # one "move left/right"
STEP_Z_MM = 60.0            # one "move nearer/farther"
LIMIT_X_MM = 380.0          # |x| beyond this the widest objects leave the 640 px picture
NEAR_Z_MM, FAR_Z_MM = 790.0, 910.0   # centre range that keeps every catalogue object in the band
SIDES = {"left": -1, "middle": 0, "centre": 0, "center": 0, "right": 1}
MOVES = {"left": (-STEP_X_MM, 0.0), "right": (STEP_X_MM, 0.0),
         "nearer": (0.0, -STEP_Z_MM), "closer": (0.0, -STEP_Z_MM),
         "farther": (0.0, STEP_Z_MM), "further": (0.0, STEP_Z_MM), "away": (0.0, STEP_Z_MM)}

SCENE_HELP = (
    ":put NAME [left|right]   put a catalogue object in view (e.g. :put cup, :put book left)",
    ":take NAME               take it away",
    ":move NAME left|right|nearer|farther [N]   move it (N steps of 60 mm)",
    ":turn NAME DEGREES       turn it about its vertical axis (e.g. :turn book 30)",
    ":clear                   take everything away",
    ":list                    what is in view, and the catalogue",
    ":help                    this list",
)


class SceneControl:
    """The rendered camera's scene, changed by camera commands (``:put cup``) from any thread.

    ``apply(command)`` returns one sentence saying what changed, or raises KilleError with
    one sentence and changes nothing. Every change bumps ``version`` and wakes whoever waits
    in ``wait_for_change`` (the camera worker sleeps there while nothing moves, instead of
    re-rendering an unchanged scene three times a second).

    Only catalogue objects can be put, one of each, so every command can name its object.
    Tried and dropped: free-form names (any name renders), because a typo then silently put
    a new random-looking object in view instead of saying what exists.
    """

    def __init__(self, objects: Sequence[SceneObject] = ()):
        self._changed = threading.Condition()
        self._objects: list[SceneObject] = list(objects)
        self.version = 0

    @property
    def objects(self) -> list[SceneObject]:
        with self._changed:
            return list(self._objects)

    def replace(self, objects: Sequence[SceneObject]) -> None:
        with self._changed:
            self._objects = list(objects)
            self._bump()

    def _bump(self) -> None:
        self.version += 1
        self._changed.notify_all()

    def wait_for_change(self, seen_version: int, timeout: float) -> bool:
        """Block until ``version`` differs from ``seen_version`` (True) or timeout (False)."""
        with self._changed:
            return self._changed.wait_for(lambda: self.version != seen_version, timeout)

    def wake(self) -> None:
        """Wake waiters without a change (shutting down)."""
        with self._changed:
            self._changed.notify_all()

    # -- commands ------------------------------------------------------------------------

    def apply(self, command: str) -> str:

        words = str(command).strip().lstrip(":").lower().split()
        if not words:
            raise KilleError("say a camera command after the colon, e.g. :put cup (:help lists them).")
        verb, rest = words[0], words[1:]
        handler = getattr(self, f"_cmd_{verb}", None)
        if handler is None:
            raise KilleError(f"unknown camera command {verb!r}; use put, take, move, turn, "
                             "clear, list or help (:help).")
        with self._changed:
            return handler(rest)

    def _find(self, rest: list[str], verb: str) -> tuple[int, SceneObject, list[str]]:

        if not rest:
            raise KilleError(f"say which object: :{verb} NAME.")
        for size in (2, 1):                 # "paint can" is two words
            name = normalise_name(" ".join(rest[:size]))
            for i, obj in enumerate(self._objects):
                if normalise_name(obj.name) == name and len(rest) >= size:
                    return i, obj, rest[size:]
        shown = ", ".join(o.name for o in self._objects) or "nothing"
        raise KilleError(f"there is no {' '.join(rest[:1])} in view (in view: {shown}).")

    def _cmd_put(self, rest: list[str]) -> str:

        side = None
        if rest and rest[-1] in SIDES:
            side = rest.pop()
        name = normalise_name(" ".join(rest))
        if name not in CATALOG:
            raise KilleError(f"{' '.join(rest) or 'that'!r} is not in the catalogue; put one of: "
                             f"{', '.join(CATALOG)}." if rest else
                             f"say what to put: :put NAME (one of {', '.join(CATALOG)}).")
        if any(normalise_name(o.name) == name for o in self._objects):
            raise KilleError(f"the {name} is already in view; :move {name} or :turn {name} it.")
        used = [o.position_mm[0] for o in self._objects]
        h = CATALOG[name].size_mm[1]
        new = SceneObject(name, (0.0, TABLE_Y_MM - h / 2, 850.0))
        free = [x for x in SLOTS_X_MM if abs(x) <= LIMIT_X_MM
                and not any(_overlap(new, x, 850.0, o) for o in self._objects)]
        if side is not None and SIDES[side]:
            free = [x for x in free if x * SIDES[side] > 0] or free
            # "left" of what is already there: beyond the outermost object on that side.
            edge = max([u * SIDES[side] for u in used] + [0.0])
            beyond = [x for x in free if x * SIDES[side] > edge]
            free = beyond or free
            free.sort(key=abs)
        elif side is not None:
            free = [x for x in free if x == 0.0] or free
        if not free:
            raise KilleError("there is no room for another object; :take or :move one first.")
        self._objects.append(SceneObject(name, (free[0], TABLE_Y_MM - h / 2, 850.0)))
        self._bump()
        return f"Put the {name} in view{_where(free[0])}."

    def _cmd_take(self, rest: list[str]) -> str:
        i, obj, _ = self._find(rest, "take")
        del self._objects[i]
        self._bump()
        return f"Took the {obj.name} away."

    def _cmd_move(self, rest: list[str]) -> str:

        i, obj, rest = self._find(rest, "move")
        if not rest or rest[0] not in MOVES:
            raise KilleError(f"say where to: :move {obj.name} left|right|nearer|farther.")
        steps = 1
        if len(rest) > 1:
            if not rest[1].isdigit() or not 1 <= int(rest[1]) <= 10:
                raise KilleError("the number of steps must be a whole number from 1 to 10.")
            steps = int(rest[1])
        dx, dz = MOVES[rest[0]]
        x, y, z = obj.position_mm
        x, z = x + dx * steps, z + dz * steps
        if abs(x) > LIMIT_X_MM:
            raise KilleError(f"the {obj.name} would leave the picture; it stays where it is.")
        if not NEAR_Z_MM <= z <= FAR_Z_MM:
            raise KilleError(f"the {obj.name} would leave the depth range I see "
                             f"({NEAR_Z_MM:.0f}-{FAR_Z_MM:.0f} mm); it stays where it is.")
        for other in self._objects:
            if other is not obj and _overlap(obj, x, z, other):
                raise KilleError(f"the {obj.name} would bump into the {other.name}; it stays "
                                 "where it is (two touching objects look like one).")
        self._objects[i] = SceneObject(obj.name, (x, y, z), obj.yaw_deg)
        self._bump()
        return f"Moved the {obj.name} {rest[0]}: now{_where(x) or ' in the middle'}, {z:.0f} mm away."

    def _cmd_turn(self, rest: list[str]) -> str:

        i, obj, rest = self._find(rest, "turn")
        try:
            degrees = float(rest[0]) if rest else 30.0
        except ValueError:
            raise KilleError(f"say how far to turn it in degrees, e.g. :turn {obj.name} 30.") from None
        if not math.isfinite(degrees) or abs(degrees) > 360:
            raise KilleError("turn by at most 360 degrees either way.")
        yaw = (obj.yaw_deg + degrees + 180.0) % 360.0 - 180.0
        self._objects[i] = SceneObject(obj.name, obj.position_mm, yaw)
        self._bump()
        return f"Turned the {obj.name} by {degrees:g} degrees (now {yaw:g})."

    def _cmd_clear(self, rest: list[str]) -> str:
        self._objects.clear()
        self._bump()
        return "Took everything away: the view is empty."

    def _cmd_list(self, rest: list[str]) -> str:
        shown = "; ".join(f"{o.name}{_where(o.position_mm[0]) or ' in the middle'}, "
                          f"{o.position_mm[2]:.0f} mm away, turned {o.yaw_deg:g}"
                          for o in sorted(self._objects, key=lambda o: o.position_mm[0]))
        return (f"In view: {shown or 'nothing'}. Catalogue: {', '.join(CATALOG)}.")

    def _cmd_help(self, rest: list[str]) -> str:
        return "Camera commands (kept apart from what you say to the agent):\n  " + \
            "\n  ".join(SCENE_HELP)


def _overlap(obj: SceneObject, x: float, z: float, other: SceneObject, gap_mm: float = 25.0) -> bool:
    """True when ``obj`` at (x, z) would touch ``other`` as the camera sees it: sideways
    closer than half their widths plus a gap the segmenter can split at."""
    reach = (math.hypot(obj.size_mm[0], obj.size_mm[2]) + math.hypot(other.size_mm[0],
             other.size_mm[2])) / 2 if (obj.yaw_deg or other.yaw_deg) else \
        (obj.size_mm[0] + other.size_mm[0]) / 2
    return abs(x - other.position_mm[0]) < reach + gap_mm


def _where(x_mm: float) -> str:
    if abs(x_mm) < 1:
        return ""
    return f" {abs(x_mm):.0f} mm to the {'left' if x_mm < 0 else 'right'}"


@dataclass
class SyntheticSource:
    """A camera source that renders a scene; each read uses the next noise seed.

    ``objects`` may be replaced between reads (a demo or test moving things around), or the
    scene driven through ``scene`` (a ``SceneControl``: ``scene.apply(":put cup")``).
    """

    objects: list[SceneObject] = field(default_factory=lambda: [SceneObject("book")])
    seed: int = 0
    name: str = "synthetic"
    scene: SceneControl | None = None

    def __post_init__(self) -> None:
        if self.scene is None:
            self.scene = SceneControl(self.objects)
        self._given = self.objects

    def __enter__(self) -> "SyntheticSource":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        pass

    def read(self) -> Frame:
        if self.objects is not self._given:
            self.scene.replace(self.objects)        # replaced from outside, the old way
            self._given = self.objects
        frame = render_scene(self.scene.objects, seed=self.seed)
        self.seed += 1
        return frame
