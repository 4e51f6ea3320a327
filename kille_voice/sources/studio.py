"""Studio scenes: a second RGB-D scene generator, written apart from ``sources.synthetic``.

Issue 14 asks for figures measured on frames that the recogniser was not tuned on. This module
shares no code and no textures with the project's first renderer (it was written without
reading it): it is a small numpy ray-caster over analytic shapes with its own room, light,
camera and depth-sensor model.

The studio
    A camera on a tripod 300 mm above a table top, tilted 12 degrees down (``StudioCamera``).
    The table is smoked black glass in an oak frame; its front edge stands 550 mm from the
    camera and the wall behind it at 1650 mm. The wall is procedural brick with a poster of
    random shapes. Objects stand on the glass, 700-1000 mm from the camera along the optical
    axis.
Why black glass
    Anything an object stands on touches it at the object's own depth, so a matte table would
    put a large region into the 700-1000 mm band in front of every object and merge with it.
    A Kinect v1 gets almost no structured-light return from dark specular glass (the pattern
    reflects away from the camera), so the table top is a hole in depth with a few isolated
    speckle returns, as such tables look in real recordings. In colour it is dark and shows a
    faint Fresnel reflection of the objects and the wall.
Light
    One directional key light (a window: warm, 3600-4800 K, from the upper left front) with
    Lambert shading, Blinn-Phong highlights on glossy materials and soft shadows (four shadow
    rays over a small cone), plus a cool ambient term. Shading is done in linear light and
    converted to sRGB; the colour camera adds defocus, vignetting and sensor noise.
Depth (a Kinect v1 model of our own)
    The IR projector sits 75 mm to the right of the camera: a second ray-cast from there gives
    the projector's view, and a surface point the projector cannot see has no reading (the
    shadow band beside every object). Depth is quantised in disparity (1/8 pixel at
    f = 580 px, b = 75 mm, so the step grows with the square of the distance: about 1.6 mm at
    700 mm and 3.3 mm at 1000 mm) after correlated disparity noise; pixels at depth jumps and
    at grazing angles drop out at random; a sparse sprinkle of holes is added.
Objects
    Ten kinds (``KINDS``), each built by a function from an RNG: boxes (cereal box, tea tin,
    book, juice carton, tissue box), cylinders (soup can, mug with a handle, jar, bottle) and
    a sphere (ball). Every face or wrap panel is painted separately (brand words drawn with
    the Hershey fonts, logos, stripes, text columns, barcodes, nutrition tables, blobs), so a
    turned object shows a back it never showed before. ``other`` instances of a kind come
    from the same builder with another seed: each dimension within +-10% of the kind's
    nominal size, the hue shifted by up to 6 steps within the kind's colour family.

Tried and dropped: a small opaque pedestal under each object (its front face is in the
band and joins the object's region, which corrupts the metric size issue 14's category
description measures); a matte table with the camera looking down steeply (the table top
in the band is the largest region of every frame). Rotation is exact: shapes are
intersected analytically in the object's own frame, and cylinder and sphere textures are
looked up per pixel from the hit point's angle.

``write_dataset(out, protocol, seed)`` writes the ``eval objects --dataset`` layout
(``kille_voice.eval.dataset``); ``python -m kille_voice.sources.studio --out DIR`` and
``add_parser(subparsers)`` (for ``kille-voice scene studio``) do the same from a shell.
"""

from __future__ import annotations

import argparse
import hashlib
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

import cv2
import numpy as np

from kille_voice.errors import KilleError
from kille_voice.frames import Frame, Intrinsics, write_frame

GENERATOR = "studio"
PROTOCOLS = ("baseline", "rotation", "category")
TEST_ANGLES = (0, 45, 90, 135, 180, 225, 270, 315)
ROUNDS = 4
BAND_MM = (700.0, 1000.0)
# Keep every surface point this far inside the band, so depth noise never pushes an
# object's near or far edge out of it.
BAND_MARGIN_MM = 18.0
FAR = np.float32(1e9)
EPS = 1e-3


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise dot product of two N x 3 arrays (einsum: far cheaper than (a * b).sum(1))."""
    return np.einsum("ij,ij->i", a, b)


def _rng(*parts) -> np.random.Generator:
    """A generator seeded from strings and numbers, stable across runs and Python versions."""
    digest = hashlib.sha256("\x1f".join(str(p) for p in parts).encode()).digest()
    return np.random.default_rng(int.from_bytes(digest[:8], "little"))


# --- colour -------------------------------------------------------------------------------

# Blackbody white points in linear RGB (normalised to the brightest channel), from Planck's
# law integrated against the sRGB primaries; interpolated in between.
_KELVIN = np.array([
    (2700, 1.000, 0.525, 0.215), (3200, 1.000, 0.620, 0.330), (3600, 1.000, 0.690, 0.420),
    (4200, 1.000, 0.775, 0.545), (4800, 1.000, 0.845, 0.660), (5500, 1.000, 0.910, 0.790),
    (6500, 0.960, 0.960, 1.000), (8000, 0.830, 0.880, 1.000), (10000, 0.740, 0.810, 1.000),
])


def kelvin_rgb(kelvin: float) -> np.ndarray:
    """Linear RGB of a blackbody light at ``kelvin`` (brightest channel 1)."""
    k = float(np.clip(kelvin, _KELVIN[0, 0], _KELVIN[-1, 0]))
    return np.array([np.interp(k, _KELVIN[:, 0], _KELVIN[:, c]) for c in (1, 2, 3)],
                    np.float32)


def srgb_to_linear(bgr_u8: np.ndarray) -> np.ndarray:
    c = bgr_u8.astype(np.float32) / 255.0
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4).astype(np.float32)


def linear_to_srgb(c: np.ndarray) -> np.ndarray:
    c = np.clip(c, 0.0, 1.0)
    out = np.where(c <= 0.0031308, c * 12.92, 1.055 * np.power(c, 1 / 2.4) - 0.055)
    return np.clip(out * 255.0 + 0.5, 0, 255).astype(np.uint8)


def hsv_bgr(h: float, s: float, v: float) -> tuple[int, int, int]:
    """OpenCV-style hue (0..180), saturation and value (0..1) -> a BGR tuple for drawing."""
    pixel = np.uint8([[[int(h) % 180, int(np.clip(s, 0, 1) * 255), int(np.clip(v, 0, 1) * 255)]]])
    b, g, r = cv2.cvtColor(pixel, cv2.COLOR_HSV2BGR)[0, 0]
    return int(b), int(g), int(r)


# --- painting textures --------------------------------------------------------------------

FONTS = (cv2.FONT_HERSHEY_SIMPLEX, cv2.FONT_HERSHEY_DUPLEX, cv2.FONT_HERSHEY_COMPLEX,
         cv2.FONT_HERSHEY_TRIPLEX, cv2.FONT_HERSHEY_SCRIPT_SIMPLEX,
         cv2.FONT_HERSHEY_SCRIPT_COMPLEX, cv2.FONT_HERSHEY_PLAIN, cv2.FONT_HERSHEY_COMPLEX_SMALL)
_ONSETS = ("b", "k", "m", "t", "r", "s", "l", "v", "z", "d", "p", "n", "f", "g", "br", "kr",
           "st", "tr", "pl", "sh")
_VOWELS = ("a", "e", "i", "o", "u", "y", "ai", "ou", "ee")
# Texture resolution: faces are drawn at PAINT_PPM pixels per mm so the Hershey strokes are
# clean, then area-averaged to SAMPLE_PPM, a little above what the camera resolves at 700 mm
# (525 px / 700 mm = 0.75 px per mm), so lookups are pre-filtered instead of aliasing.
PAINT_PPM = 2.0
SAMPLE_PPM = 0.9


def pseudo_word(rng: np.random.Generator, syllables: tuple[int, int] = (2, 4)) -> str:
    n = int(rng.integers(syllables[0], syllables[1] + 1))
    return "".join(rng.choice(_ONSETS) + rng.choice(_VOWELS) for _ in range(n))


def _fit_text(img, text, x, y, max_w, height_px, colour, rng, font=None):
    """Draw ``text`` (a random Hershey font unless given) as large as fits in ``max_w``
    pixels and ``height_px`` of cap height."""
    font = int(rng.choice(FONTS)) if font is None else font
    (w1, h1), _ = cv2.getTextSize(text, font, 1.0, 1)
    scale = min(height_px / max(h1, 1), max_w / max(w1, 1))
    thickness = max(1, int(round(scale * rng.uniform(1.0, 2.4))))
    cv2.putText(img, text, (int(x), int(y)), font, scale, colour, thickness, cv2.LINE_AA)


def _contrast(colour) -> tuple[int, int, int]:
    b, g, r = colour
    return (20, 20, 25) if 0.114 * b + 0.587 * g + 0.299 * r > 128 else (245, 245, 240)


@dataclass(frozen=True)
class Family:
    """The colour family of a kind: hue range (OpenCV 0..180), saturation and value ranges."""

    hue: tuple[float, float]
    sat: tuple[float, float] = (0.55, 0.95)
    val: tuple[float, float] = (0.55, 0.95)

    def pick(self, rng: np.random.Generator, hue_shift: float = 0.0) -> tuple[int, int, int]:
        return hsv_bgr(rng.uniform(*self.hue) + hue_shift, rng.uniform(*self.sat),
                       rng.uniform(*self.val))


def _background(rng, w, h, base) -> np.ndarray:
    img = np.empty((h, w, 3), np.uint8)
    img[:] = base
    style = rng.integers(0, 4)
    other = np.array(base, np.float32) * rng.uniform(0.55, 0.85)
    if style == 0:      # vertical gradient
        ramp = np.linspace(0, 1, h, dtype=np.float32)[:, None, None]
        img = (img * (1 - 0.5 * ramp) + other * 0.5 * ramp).astype(np.uint8)
    elif style == 1:    # diagonal stripes
        period = int(rng.integers(18, 60))
        yy, xx = np.mgrid[0:h, 0:w]
        band = ((xx + yy) // period) % 2 == 0
        img[band] = other.astype(np.uint8)
    elif style == 2:    # polka dots
        step = int(rng.integers(22, 50))
        for y in range(step // 2, h, step):
            for x in range(step // 2 + (y // step % 2) * step // 2, w, step):
                cv2.circle(img, (x, y), int(step * 0.22), other.tolist(), -1, cv2.LINE_AA)
    # style 3: flat print
    return img


def _logo(img, rng, cx, cy, size, colours) -> None:
    """A made-up logo: concentric shapes, a star or a polygon, maybe with initials."""
    kind = rng.integers(0, 4)
    c1, c2 = colours
    if kind == 0:
        cv2.circle(img, (cx, cy), size, c1, -1, cv2.LINE_AA)
        cv2.circle(img, (cx, cy), int(size * 0.68), c2, -1, cv2.LINE_AA)
        cv2.circle(img, (cx, cy), int(size * 0.35), c1, -1, cv2.LINE_AA)
    elif kind == 1:
        n = int(rng.integers(5, 9))
        ang = np.linspace(0, 2 * np.pi, 2 * n, endpoint=False) + rng.uniform(0, np.pi)
        rad = np.where(np.arange(2 * n) % 2 == 0, size, size * rng.uniform(0.35, 0.6))
        pts = np.stack([cx + rad * np.cos(ang), cy + rad * np.sin(ang)], 1).astype(np.int32)
        cv2.fillPoly(img, [pts], c1, cv2.LINE_AA)
        cv2.circle(img, (cx, cy), int(size * 0.3), c2, -1, cv2.LINE_AA)
    elif kind == 2:
        n = int(rng.integers(3, 7))
        ang = np.linspace(0, 2 * np.pi, n, endpoint=False) + rng.uniform(0, np.pi)
        pts = np.stack([cx + size * np.cos(ang), cy + size * np.sin(ang)], 1).astype(np.int32)
        cv2.fillPoly(img, [pts], c1, cv2.LINE_AA)
        cv2.polylines(img, [(pts * 0.6 + np.array([cx, cy]) * 0.4).astype(np.int32)], True,
                      c2, max(2, size // 10), cv2.LINE_AA)
    else:
        cv2.ellipse(img, (cx, cy), (size, int(size * 0.6)), float(rng.uniform(-30, 30)), 0, 360,
                    c1, -1, cv2.LINE_AA)
        for k in range(3):
            cv2.ellipse(img, (cx, cy), (int(size * (0.8 - 0.22 * k)), int(size * (0.45 - 0.12 * k))),
                        float(rng.uniform(0, 180)), 0, 300, c2, max(2, size // 12), cv2.LINE_AA)
    if rng.random() < 0.6:
        letters = "".join(chr(65 + int(i)) for i in rng.integers(0, 26, int(rng.integers(1, 3))))
        _fit_text(img, letters, cx - size * 0.45, cy + size * 0.2, size * 0.9, size * 0.45,
                  _contrast(c1) if kind != 0 else c1, rng)


def _illustration(img, rng, x0, y0, x1, y1, family: Family) -> None:
    """Something like a product photo: a pile of shaded round things on a swoosh."""
    cv2.ellipse(img, ((x0 + x1) // 2, y1), ((x1 - x0) // 2, max(4, (y1 - y0) // 3)), 0, 180,
                360, family.pick(rng, 60), -1, cv2.LINE_AA)
    for _ in range(int(rng.integers(5, 14))):
        r = int(rng.uniform(0.08, 0.2) * (x1 - x0))
        cx, cy = int(rng.uniform(x0 + r, max(x0 + r + 1, x1 - r))), int(rng.uniform(y0 + r, max(y0 + r + 1, y1 - r)))
        col = np.array(hsv_bgr(rng.uniform(0, 180), rng.uniform(0.5, 1), rng.uniform(0.5, 1)),
                       np.float32)
        for k in range(4):      # a highlight towards the upper left, drawn as nested discs
            shade = np.clip(col * (0.65 + 0.15 * k) + 12 * k, 0, 255).tolist()
            off = int(r * 0.12 * k)
            cv2.circle(img, (cx - off, cy - off), max(1, int(r * (1 - 0.22 * k))), shade, -1,
                       cv2.LINE_AA)


def _text_block(img, rng, x0, y0, x1, y1, colour, line_px) -> None:
    y = y0 + line_px
    font = int(rng.choice(FONTS))
    while y < y1:
        x = x0
        while x < x1 - line_px:
            word = pseudo_word(rng, (1, 3))
            (w1, h1), _ = cv2.getTextSize(word, font, 1.0, 1)
            scale = line_px * 0.8 / max(h1, 1)
            if x + w1 * scale > x1:
                break
            cv2.putText(img, word, (int(x), int(y)), font, scale, colour, 1, cv2.LINE_AA)
            x += w1 * scale + line_px * 0.6
        y += line_px * 1.6


def _barcode(img, rng, x0, y0, w, h) -> None:
    cv2.rectangle(img, (x0, y0), (x0 + w, y0 + h), (250, 250, 250), -1)
    x = x0 + 4
    while x < x0 + w - 4:
        bar = int(rng.integers(1, 5))
        if rng.random() < 0.55:
            cv2.rectangle(img, (x, y0 + 3), (min(x + bar, x0 + w - 4), y0 + h - 10), (10, 10, 10), -1)
        x += bar + int(rng.integers(1, 3))
    digits = "".join(str(int(d)) for d in rng.integers(0, 10, 12))
    _fit_text(img, digits, x0 + 3, y0 + h - 2, w - 6, 8, (10, 10, 10), rng,
              font=cv2.FONT_HERSHEY_PLAIN)


def _table(img, rng, x0, y0, x1, y1, colour) -> None:
    """A nutrition-facts style grid with numbers."""
    cv2.rectangle(img, (x0, y0), (x1, y1), colour, 2)
    rows = int(rng.integers(5, 10))
    step = (y1 - y0) / rows
    for i in range(1, rows):
        y = int(y0 + i * step)
        cv2.line(img, (x0, y), (x1, y), colour, 1 if i % 3 else 2)
    for i in range(rows):
        y = int(y0 + (i + 0.75) * step)
        _fit_text(img, pseudo_word(rng, (1, 2)), x0 + 4, y, (x1 - x0) * 0.55, step * 0.55,
                  colour, rng, font=cv2.FONT_HERSHEY_SIMPLEX)
        _fit_text(img, f"{rng.integers(1, 999)}{rng.choice(['g', 'mg', '%', 'kJ'])}",
                  x0 + (x1 - x0) * 0.65, y, (x1 - x0) * 0.3, step * 0.55, colour, rng,
                  font=cv2.FONT_HERSHEY_SIMPLEX)


def _blobs(img, rng, count, family: Family) -> None:
    h, w = img.shape[:2]
    layer = img.copy()
    for _ in range(count):
        cv2.ellipse(layer, (int(rng.uniform(0, w)), int(rng.uniform(0, h))),
                    (int(rng.uniform(3, 0.12 * w + 4)), int(rng.uniform(3, 0.12 * h + 4))),
                    float(rng.uniform(0, 180)), 0, 360, family.pick(rng, rng.uniform(-40, 40)),
                    -1, cv2.LINE_AA)
    cv2.addWeighted(layer, 0.55, img, 0.45, 0, img)


def paint_panel(rng: np.random.Generator, w_mm: float, h_mm: float, family: Family,
                role: str, brand: str) -> np.ndarray:
    """One printed face, ``w_mm`` x ``h_mm``, at PAINT_PPM. Roles: cover, back, side, top,
    pages (a book's page edges), lid, plain."""
    w, h = max(8, int(w_mm * PAINT_PPM)), max(8, int(h_mm * PAINT_PPM))
    base = family.pick(rng)
    ink = _contrast(base)
    accent = family.pick(rng, rng.choice([-70, 50, 90]))
    if role == "pages":
        img = np.full((h, w, 3), (222, 230, 236), np.uint8)
        for y in range(0, h, 3):     # sheet edges
            cv2.line(img, (0, y), (w, y), (200 + int(rng.integers(0, 30)),) * 3, 1)
        return img
    img = _background(rng, w, h, base)
    m = max(4, int(min(w, h) * 0.06))
    if role == "cover":
        band_h = int(h * rng.uniform(0.16, 0.26))
        cv2.rectangle(img, (0, m), (w, m + band_h), accent, -1)
        _fit_text(img, brand.upper() if rng.random() < 0.6 else brand.capitalize(),
                  m, m + band_h * 0.78, w - 2 * m, band_h * 0.6, _contrast(accent), rng)
        _illustration(img, rng, m, int(h * 0.4), w - m, int(h * 0.85), family)
        _logo(img, rng, int(w * rng.uniform(0.2, 0.8)), int(h * rng.uniform(0.3, 0.42)),
              int(min(w, h) * rng.uniform(0.08, 0.15)), (accent, base))
        _fit_text(img, pseudo_word(rng), m, h - m, w * 0.7, h * 0.05, ink, rng)
        _blobs(img, rng, int(rng.integers(2, 6)), family)
    elif role == "back":
        _text_block(img, rng, m, m, w - m, int(h * 0.55), ink, max(7.0, h * 0.028))
        _table(img, rng, m, int(h * 0.6), int(w * 0.6), h - m, ink)
        _barcode(img, rng, int(w * 0.64), int(h * 0.78), int(w * 0.3), int(h * 0.16))
        _logo(img, rng, int(w * 0.8), int(h * 0.66), int(min(w, h) * 0.07), (accent, base))
    elif role == "side":
        stripes = int(rng.integers(2, 6))
        for i in range(stripes):
            y = int(h * (0.1 + 0.8 * i / stripes))
            cv2.rectangle(img, (0, y), (w, y + int(h * 0.03)), accent, -1)
        _fit_text(img, brand.upper(), m, h * 0.35, w - 2 * m, min(w * 0.5, h * 0.1), ink, rng)
        _text_block(img, rng, m, int(h * 0.45), w - m, h - m, ink, max(7.0, w * 0.07))
        _logo(img, rng, w // 2, int(h * 0.2), int(w * 0.28), (accent, base))
    elif role == "top":
        _fit_text(img, pseudo_word(rng), m, h * 0.6, w - 2 * m, h * 0.3, ink, rng)
        _blobs(img, rng, int(rng.integers(3, 8)), family)
    elif role == "lid":
        cx, cy = w // 2, h // 2
        for k in range(int(rng.integers(3, 7))):
            cv2.circle(img, (cx, cy), int(min(w, h) * (0.48 - 0.07 * k)),
                       accent if k % 2 else ink, 2, cv2.LINE_AA)
        _logo(img, rng, cx, cy, int(min(w, h) * 0.18), (accent, base))
    else:   # plain: a glazed or painted surface with a little speckle
        noise = rng.normal(0, 6, (h, w, 1)).astype(np.float32)
        img = np.clip(img.astype(np.float32) + noise, 0, 255).astype(np.uint8)
    return img


def wrap_label(rng, circumference_mm, h_mm, family: Family, brand: str) -> np.ndarray:
    """A cylinder's label: four different panels around it (front in the middle)."""
    quarter = circumference_mm / 4
    roles = ["side", "cover", "side", "back"]
    panels = [paint_panel(rng, quarter, h_mm, family, r, brand) for r in roles]
    height = min(p.shape[0] for p in panels)
    img = np.concatenate([p[:height] for p in panels], axis=1)
    # shift right by an eighth: the cover (0.25-0.5) is then centred on u = 0.5, the front,
    # and the back panel on u = 0, the side facing away at yaw 0
    return np.roll(img, img.shape[1] // 8, axis=1)


def _downsample(img: np.ndarray, w_mm: float, h_mm: float) -> np.ndarray:
    size = (max(2, int(round(w_mm * SAMPLE_PPM))), max(2, int(round(h_mm * SAMPLE_PPM))))
    return cv2.resize(img, size, interpolation=cv2.INTER_AREA)


# --- geometry -----------------------------------------------------------------------------


@dataclass
class Material:
    """How a surface reflects: diffuse texture (linear RGB), highlights, infrared return.

    ``texture`` is a (H, W, 3) float32 image in linear BGR; ``wrap`` lets lookups wrap
    horizontally (cylinder labels). ``ir_return`` 0 means the depth sensor never sees it
    (black glass), 1 a normal surface.
    """

    texture: np.ndarray
    specular: float = 0.0
    shininess: float = 30.0
    ir_return: float = 1.0
    mirror: float = 0.0
    wrap: bool = False

    def sample(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        h, w = self.texture.shape[:2]
        n = len(u)
        if n == 0:
            return np.zeros((0, 3), np.float32)
        # cv2.remap wants maps under 32767 on a side: lay the lookups out in rows of 1024
        cols = min(n, 1024)
        rows = -(-n // cols)
        mx = np.zeros(rows * cols, np.float32)
        my = np.zeros(rows * cols, np.float32)
        mx[:n] = u * w - 0.5
        my[:n] = v * h - 0.5
        border = cv2.BORDER_WRAP if self.wrap else cv2.BORDER_REPLICATE
        out = cv2.remap(self.texture, mx.reshape(rows, cols), my.reshape(rows, cols),
                        cv2.INTER_LINEAR, borderMode=border)
        return out.reshape(-1, 3)[:n]


def solid(bgr, noise_rng=None, specular=0.0) -> Material:
    tex = np.full((8, 8, 3), bgr, np.uint8)
    if noise_rng is not None:
        tex = np.clip(tex + noise_rng.normal(0, 5, (8, 8, 1)), 0, 255).astype(np.uint8)
    return Material(srgb_to_linear(tex), specular=specular)


def textured(img_u8: np.ndarray, w_mm: float, h_mm: float, **kw) -> Material:
    return Material(srgb_to_linear(_downsample(img_u8, w_mm, h_mm)), **kw)


class Shape:
    """A solid in its object's local frame (y up, origin at the object's base centre)."""

    def intersect(self, o: np.ndarray, d: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def surface(self, p: np.ndarray, d: np.ndarray):
        """Local hit points -> (albedo Nx3, local normals Nx3, material per point index)."""
        raise NotImplementedError

    def extent(self) -> np.ndarray:
        """Corner points bounding the shape (local), for placing objects in the band."""
        raise NotImplementedError


class Box(Shape):
    """Axis-aligned box [lo, hi]; faces -x, +x, -y, +y, -z (front), +z (back)."""

    def __init__(self, lo, hi, materials: Sequence[Material]):
        self.lo = np.asarray(lo, np.float32)
        self.hi = np.asarray(hi, np.float32)
        self.materials = list(materials)

    def intersect(self, o, d):
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / np.where(np.abs(d) < 1e-9, 1e-9, d)
            t0 = (self.lo - o) * inv
            t1 = (self.hi - o) * inv
        tnear = np.minimum(t0, t1).max(axis=1)
        tfar = np.maximum(t0, t1).min(axis=1)
        hit = (tnear <= tfar) & (tnear > EPS)
        return np.where(hit, tnear, FAR).astype(np.float32)

    def _faces(self, p):
        """The face each hit point lies on: the nearest of the six planes."""
        dist = np.stack([np.abs(p - self.lo), np.abs(p - self.hi)], 1)
        flat = dist.transpose(0, 2, 1).reshape(len(p), 6)   # -x,+x,-y,+y,-z,+z
        return flat.argmin(axis=1)

    def surface(self, p, d):
        face = self._faces(p)
        n = np.zeros_like(p)
        n[np.arange(len(p)), face // 2] = np.where(face % 2 == 0, -1.0, 1.0)
        size = self.hi - self.lo
        x, y, z = [(p[:, i] - self.lo[i]) / size[i] for i in range(3)]
        # (u, v) per face as a viewer facing that face sees it (v down)
        u = np.select([face == 0, face == 1, face == 4, face == 5, face >= 2],
                      [1 - z, z, x, 1 - x, x])
        v = np.select([face == 2, face == 3], [z, 1 - z], 1 - y)
        albedo = np.zeros_like(p)
        for f in range(6):
            sel = face == f
            if sel.any():
                albedo[sel] = self.materials[f].sample(u[sel], v[sel])
        return albedo, n, face

    def extent(self):
        return np.array([[x, y, z] for x in (self.lo[0], self.hi[0])
                         for y in (self.lo[1], self.hi[1]) for z in (self.lo[2], self.hi[2])])


class Cylinder(Shape):
    """Vertical cylinder about (cx, cz), radius r, from y0 to y1; parts 0 side, 1 top, 2 bottom."""

    def __init__(self, r, y0, y1, side: Material, top: Material, bottom: Material | None = None,
                 cx: float = 0.0, cz: float = 0.0):
        self.r, self.y0, self.y1, self.cx, self.cz = float(r), float(y0), float(y1), cx, cz
        self.materials = [side, top, bottom or top]

    def intersect(self, o, d):
        ox, oz = o[:, 0] - self.cx, o[:, 2] - self.cz
        dx, dz = d[:, 0], d[:, 2]
        a = dx * dx + dz * dz
        b = 2 * (ox * dx + oz * dz)
        c = ox * ox + oz * oz - self.r ** 2
        disc = b * b - 4 * a * c
        ok = (disc >= 0) & (a > 1e-12)
        sq = np.sqrt(np.where(ok, disc, 0))
        with np.errstate(divide="ignore", invalid="ignore"):
            t_side = np.where(ok, (-b - sq) / (2 * np.where(a > 1e-12, a, 1)), FAR)
        y = o[:, 1] + t_side * d[:, 1]
        t_side = np.where((t_side > EPS) & (y >= self.y0) & (y <= self.y1), t_side, FAR)
        best = t_side
        for yc in (self.y1, self.y0):
            with np.errstate(divide="ignore", invalid="ignore"):
                t = (yc - o[:, 1]) / np.where(np.abs(d[:, 1]) < 1e-9, 1e-9, d[:, 1])
            px, pz = ox + t * dx, oz + t * dz
            t = np.where((t > EPS) & (px * px + pz * pz <= self.r ** 2), t, FAR)
            best = np.minimum(best, t)
        return best.astype(np.float32)

    def surface(self, p, d):
        x, z = p[:, 0] - self.cx, p[:, 2] - self.cz
        part = np.where(np.abs(p[:, 1] - self.y1) < 0.05, 1,
                        np.where(np.abs(p[:, 1] - self.y0) < 0.05, 2, 0))
        n = np.zeros_like(p)
        side = part == 0
        n[side, 0], n[side, 2] = x[side] / self.r, z[side] / self.r
        n[part == 1, 1] = 1
        n[part == 2, 1] = -1
        albedo = np.zeros_like(p)
        if side.any():
            theta = np.arctan2(x[side], -z[side])     # 0 facing the camera at yaw 0
            u = 0.5 + theta / (2 * np.pi)
            v = (self.y1 - p[side, 1]) / (self.y1 - self.y0)
            albedo[side] = self.materials[0].sample(u, v)
        for k in (1, 2):
            sel = part == k
            if sel.any():
                albedo[sel] = self.materials[k].sample((x[sel] / self.r + 1) / 2,
                                                       (1 - z[sel] / self.r) / 2)
        return albedo, n, part

    def extent(self):
        r = self.r
        return np.array([[self.cx + sx * r, y, self.cz + sz * r] for sx in (-1, 1)
                         for sz in (-1, 1) for y in (self.y0, self.y1)])


class Sphere(Shape):
    """A sphere of radius r resting on y = 0; equirectangular texture, u = 0.5 at the front."""

    def __init__(self, r, material: Material):
        self.r = float(r)
        self.materials = [material]

    def intersect(self, o, d):
        oc = o - np.array([0, self.r, 0], np.float32)
        b = _dot(oc, d)
        c = _dot(oc, oc) - self.r ** 2
        disc = b * b - c
        t = -b - np.sqrt(np.maximum(disc, 0))
        return np.where((disc >= 0) & (t > EPS), t, FAR).astype(np.float32)

    def surface(self, p, d):
        n = (p - np.array([0, self.r, 0], np.float32)) / self.r
        u = 0.5 + np.arctan2(n[:, 0], -n[:, 2]) / (2 * np.pi)
        v = np.arccos(np.clip(n[:, 1], -1, 1)) / np.pi
        return self.materials[0].sample(u, v), n, np.zeros(len(p), int)

    def extent(self):
        r = self.r
        return np.array([[sx * r, y, sz * r] for sx in (-1, 1) for sz in (-1, 1)
                         for y in (0, 2 * r)])


# --- the catalogue ------------------------------------------------------------------------


@dataclass
class StudioObject:
    """One physical object: its parts (local frame), kind, shape class and size."""

    name: str
    kind: str
    shape: str                      # "box", "cylinder" or "other" (issue 14's description)
    size_mm: tuple[float, float, float]   # width (x), height (y), depth (z)
    parts: list[Shape] = field(default_factory=list)
    colour: str = ""

    def to_dict(self) -> dict:
        return {"name": self.name, "kind": self.kind, "shape": self.shape,
                "size_mm": [round(s, 1) for s in self.size_mm], "colour": self.colour}


def _box_object(rng, w, h, d, family, roles, glossy=0.0, brand=None):
    brand = brand or pseudo_word(rng)
    # face order -x, +x, -y, +y, -z, +z; sizes (w_mm, h_mm) as each face is seen
    dims = [(d, h), (d, h), (w, d), (w, d), (w, h), (w, h)]
    mats = [textured(paint_panel(rng, fw, fh, family, role, brand), fw, fh, specular=glossy)
            for (fw, fh), role in zip(dims, roles)]
    box = Box((-w / 2, 0, -d / 2), (w / 2, h, d / 2), mats)
    return [box]


def make_cereal_box(rng, family):
    w, h, d = 170 * rng.uniform(0.9, 1.1), 240 * rng.uniform(0.9, 1.1), 60 * rng.uniform(0.9, 1.1)
    roles = ["side", "side", "plain", "top", "cover", "back"]
    return "box", (w, h, d), _box_object(rng, w, h, d, family, roles)


def make_tea_tin(rng, family):
    w = 85 * rng.uniform(0.9, 1.1)
    h = 140 * rng.uniform(0.9, 1.1)
    roles = ["side", "back", "plain", "lid", "cover", "side"]
    parts = _box_object(rng, w, h, w, family, roles, glossy=0.45)
    return "box", (w, h, w), parts


def make_book(rng, family):
    w, h, d = 150 * rng.uniform(0.9, 1.1), 220 * rng.uniform(0.9, 1.1), 32 * rng.uniform(0.8, 1.2)
    brand = pseudo_word(rng)
    roles = ["side", "pages", "pages", "pages", "cover", "back"]   # spine on -x
    return "box", (w, h, d), _box_object(rng, w, h, d, family, roles, brand=brand)


def make_juice_carton(rng, family):
    w, h, d = 75 * rng.uniform(0.9, 1.1), 200 * rng.uniform(0.9, 1.1), 75 * rng.uniform(0.9, 1.1)
    roles = ["side", "back", "plain", "top", "cover", "side"]
    parts = _box_object(rng, w, h, d, family, roles, glossy=0.15)
    cap = Family(hue=(0, 180), sat=(0.6, 0.9), val=(0.7, 0.9)).pick(rng)
    parts.append(Cylinder(13, h, h + 16, solid(cap, rng, 0.3), solid(cap, rng, 0.3),
                          cx=w * 0.2, cz=-d * 0.15))
    return "box", (w, h + 16, d), parts


def make_tissue_box(rng, family):
    # 190 x 90 x 100 mm (a cube-ish box would not be a tissue box; a full-size 230 mm one
    # turned by 45 degrees spans more camera depth than the 700-1000 mm band leaves)
    w, h, d = 190 * rng.uniform(0.92, 1.08), 90 * rng.uniform(0.92, 1.08), 100 * rng.uniform(0.92, 1.08)
    brand = pseudo_word(rng)
    top = paint_panel(rng, w, d, family, "top", brand)
    th, tw = top.shape[:2]
    cv2.ellipse(top, (tw // 2, th // 2), (int(tw * 0.32), int(th * 0.18)), 0, 0, 360,
                (40, 40, 40), -1, cv2.LINE_AA)
    cv2.ellipse(top, (tw // 2, th // 2), (int(tw * 0.18), int(th * 0.12)), 10, 0, 360,
                (245, 245, 248), -1, cv2.LINE_AA)     # the tissue poking out
    roles = ["side", "side", "plain", None, "cover", "back"]
    dims = [(d, h), (d, h), (w, d), (w, d), (w, h), (w, h)]
    mats = []
    for (fw, fh), role in zip(dims, roles):
        img = top if role is None else paint_panel(rng, fw, fh, family, role, brand)
        mats.append(textured(img, fw, fh))
    return "box", (w, h, d), [Box((-w / 2, 0, -d / 2), (w / 2, h, d / 2), mats)]


def _label_cylinder(rng, family, r, h, glossy, lid_role="lid"):
    brand = pseudo_word(rng)
    circ = 2 * np.pi * r
    side = textured(wrap_label(rng, circ, h, family, brand), circ, h, specular=glossy, wrap=True)
    top = textured(paint_panel(rng, 2 * r, 2 * r, family, lid_role, brand), 2 * r, 2 * r,
                   specular=glossy)
    return Cylinder(r, 0, h, side, top)


def make_soup_can(rng, family):
    r, h = 38 * rng.uniform(0.9, 1.1), 110 * rng.uniform(0.9, 1.1)
    can = _label_cylinder(rng, family, r, h, 0.35)
    metal = solid((175, 178, 182), rng, 0.8)
    rim = Cylinder(r * 0.97, h, h + 4, metal, metal)
    return "cylinder", (2 * r, h + 4, 2 * r), [can, rim]


def make_mug(rng, family):
    r, h = 42 * rng.uniform(0.9, 1.1), 95 * rng.uniform(0.9, 1.1)
    body = _label_cylinder(rng, family, r, h, 0.6)
    glaze = family.pick(rng)
    # the rim seen from above: a dark inside with a glazed ring
    inside = np.full((64, 64, 3), glaze, np.uint8)
    cv2.circle(inside, (32, 32), 28, (30, 25, 22), -1, cv2.LINE_AA)
    body.materials[1] = Material(srgb_to_linear(inside), specular=0.5)
    handle_mat = solid(glaze, rng, 0.6)
    # handle on the +x side: two arms and an upright bar (a torus costs more than it shows)
    t = 9.0
    reach = r + 26
    handle = [
        Box((r - 4, h * 0.72, -t / 2), (reach, h * 0.72 + t, t / 2), [handle_mat] * 6),
        Box((r - 4, h * 0.22, -t / 2), (reach, h * 0.22 + t, t / 2), [handle_mat] * 6),
        Box((reach - t, h * 0.22, -t / 2), (reach, h * 0.72 + t, t / 2), [handle_mat] * 6),
    ]
    return "cylinder", (r + reach, h, 2 * r), [body] + handle


def make_jar(rng, family):
    r, h = 46 * rng.uniform(0.9, 1.1), 105 * rng.uniform(0.9, 1.1)
    body = _label_cylinder(rng, family, r, h, 0.5)
    lid_colour = Family(hue=(0, 180), sat=(0.5, 0.9), val=(0.4, 0.8)).pick(rng)
    lid_img = np.full((24, int(2 * np.pi * (r + 2) * PAINT_PPM), 3), lid_colour, np.uint8)
    lid_img[:, ::6] = np.clip(np.array(lid_colour) * 0.6, 0, 255).astype(np.uint8)  # knurling
    lid_side = Material(srgb_to_linear(_downsample(lid_img, 2 * np.pi * (r + 2), 20)),
                        specular=0.6, wrap=True)
    lid_top = textured(paint_panel(rng, 2 * r, 2 * r, family, "lid", pseudo_word(rng)),
                       2 * r, 2 * r, specular=0.5)
    lid = Cylinder(r + 2, h, h + 20, lid_side, lid_top)
    return "cylinder", (2 * r + 4, h + 20, 2 * r + 4), [body, lid]


def make_bottle(rng, family):
    r, h = 36 * rng.uniform(0.9, 1.1), 150 * rng.uniform(0.9, 1.1)
    body = _label_cylinder(rng, family, r, h, 0.7)
    glass = solid(family.pick(rng), rng, 0.8)
    shoulder = Cylinder(r * 0.7, h, h + 18, glass, glass)
    neck = Cylinder(r * 0.38, h + 18, h + 55, glass, glass)
    cap_colour = Family(hue=(0, 180)).pick(rng)
    cap = Cylinder(r * 0.44, h + 55, h + 72, solid(cap_colour, rng, 0.4), solid(cap_colour, rng))
    return "cylinder", (2 * r, h + 72, 2 * r), [body, shoulder, neck, cap]


def make_ball(rng, family):
    r = 68 * rng.uniform(0.9, 1.1)
    circ = 2 * np.pi * r
    img = wrap_label(rng, circ, np.pi * r, family, pseudo_word(rng))
    # seams of a ball, drawn over the print
    hh, ww = img.shape[:2]
    for k in range(4):
        xs = np.arange(ww)
        ys = (hh / 2 + hh * 0.3 * np.sin(2 * np.pi * (xs / ww) * 2 + k * np.pi / 2)).astype(np.int32)
        cv2.polylines(img, [np.stack([xs, ys], 1)], False, (235, 235, 235), 3, cv2.LINE_AA)
    mat = textured(img, circ, np.pi * r, specular=0.3, wrap=True)
    return "other", (2 * r, 2 * r, 2 * r), [Sphere(r, mat)]


@dataclass(frozen=True)
class Kind:
    name: str
    builder: Callable
    family: Family


KINDS: dict[str, Kind] = {k.name: k for k in (
    Kind("cereal box", make_cereal_box, Family(hue=(10, 28), val=(0.7, 0.95))),
    Kind("tea tin", make_tea_tin, Family(hue=(55, 80), sat=(0.4, 0.8), val=(0.35, 0.7))),
    Kind("soup can", make_soup_can, Family(hue=(170, 182), val=(0.6, 0.9))),
    Kind("mug", make_mug, Family(hue=(100, 120), sat=(0.5, 0.9), val=(0.5, 0.9))),
    Kind("book", make_book, Family(hue=(125, 150), sat=(0.3, 0.7), val=(0.3, 0.7))),
    Kind("bottle", make_bottle, Family(hue=(35, 55), sat=(0.6, 1.0), val=(0.4, 0.8))),
    Kind("jar", make_jar, Family(hue=(20, 35), sat=(0.6, 1.0), val=(0.7, 1.0))),
    Kind("ball", make_ball, Family(hue=(85, 100), sat=(0.6, 1.0), val=(0.6, 0.95))),
    Kind("juice carton", make_juice_carton, Family(hue=(0, 10), sat=(0.2, 0.6), val=(0.8, 1.0))),
    Kind("tissue box", make_tissue_box, Family(hue=(150, 170), sat=(0.2, 0.5), val=(0.75, 1.0))),
)}
OBJECTS = tuple(KINDS)
COLOUR_NAMES = ((0, "red"), (10, "orange"), (25, "yellow"), (40, "green"), (80, "cyan"),
                (100, "blue"), (130, "purple"), (160, "pink"), (175, "red"))


def _colour_name(family: Family) -> str:
    hue = sum(family.hue) / 2 % 180
    return min(COLOUR_NAMES, key=lambda hc: min(abs(hc[0] - hue), 180 - abs(hc[0] - hue)))[1]


def make_object(kind: str, seed: int = 0, variant: int = 0) -> StudioObject:
    """The instance ``variant`` of ``kind`` (0: the object the tutor teaches; 1..: others of
    the same kind, for the category protocol)."""
    if kind not in KINDS:
        raise KilleError(f"the studio has no object {kind!r}; it has {', '.join(OBJECTS)}.")
    entry = KINDS[kind]
    rng = _rng("studio object", seed, kind, variant)
    family = entry.family
    if variant:
        # another member of the family: the hue moves a little; the builder draws the size
        shift = rng.uniform(-6, 6)
        family = Family((family.hue[0] + shift, family.hue[1] + shift), family.sat, family.val)
    shape, size, parts = entry.builder(rng, family)
    name = kind if variant == 0 else f"{kind} {variant + 1}"
    return StudioObject(name=name, kind=kind, shape=shape, size_mm=tuple(map(float, size)),
                        parts=parts, colour=_colour_name(family))


# --- the room and the camera --------------------------------------------------------------


@dataclass(frozen=True)
class StudioCamera:
    """Where the tripod stands and how the sensor is modelled.

    Height and tilt: the camera 300 mm above the table looking 12 degrees down puts an object
    of 100-300 mm standing 830-880 mm away entirely inside the 700-1000 mm band (checked by
    ``place``); the table's front edge (550 mm away) then falls below the band's near limit.
    """

    height_mm: float = 300.0
    tilt_deg: float = 12.0
    width: int = 640
    height: int = 480
    intrinsics: Intrinsics = Intrinsics()
    baseline_mm: float = 75.0          # Kinect v1 IR projector to IR camera
    ir_focal_px: float = 580.0         # Kinect v1 IR camera
    subpixel: int = 8                  # disparity steps per pixel
    disparity_noise_px: float = 0.07

    def __post_init__(self) -> None:
        if not 0 < self.height_mm < 2000 or not 0 <= self.tilt_deg < 60:
            raise ValueError("camera height must be 0..2000 mm and tilt 0..60 degrees")
        if self.width < 16 or self.height < 16:
            raise ValueError("the image must be at least 16x16 pixels")
        if self.baseline_mm <= 0 or self.ir_focal_px <= 0 or self.subpixel < 1:
            raise ValueError("baseline, IR focal length and subpixel steps must be positive")
        if self.disparity_noise_px < 0:
            raise ValueError("disparity noise must not be negative")

    def axes(self):
        t = math.radians(self.tilt_deg)
        right = np.array([1.0, 0.0, 0.0], np.float32)
        down = np.array([0.0, -math.cos(t), -math.sin(t)], np.float32)
        forward = np.array([0.0, -math.sin(t), math.cos(t)], np.float32)
        return right, down, forward

    def origin(self) -> np.ndarray:
        return np.array([0.0, self.height_mm, 0.0], np.float32)

    def rays(self) -> tuple[np.ndarray, np.ndarray]:
        """Unit world directions (N x 3) and the optical-axis component of each (N)."""
        k = self.intrinsics
        v, u = np.mgrid[0:self.height, 0:self.width].astype(np.float32)
        xc = ((u - k.cx) / k.fx).ravel()
        yc = ((v - k.cy) / k.fy).ravel()
        right, down, forward = self.axes()
        d = xc[:, None] * right + yc[:, None] * down + forward
        norm = np.linalg.norm(d, axis=1)
        return (d / norm[:, None]).astype(np.float32), (1.0 / norm).astype(np.float32)

    def camera_z(self, world: np.ndarray) -> np.ndarray:
        return (world - self.origin()) @ self.axes()[2]


@dataclass
class Placed:
    """An object on the table at (x, z) in world mm, turned by ``yaw_deg`` about vertical."""

    obj: StudioObject
    x_mm: float
    z_mm: float
    yaw_deg: float

    def to_local(self, p, d):
        a = math.radians(self.yaw_deg)
        c, s = math.cos(a), math.sin(a)
        q = p - np.array([self.x_mm, 0.0, self.z_mm], np.float32)
        # inverse of R_y(a): x' = c x - s z, z' = s x + c z
        lp = np.stack([c * q[:, 0] - s * q[:, 2], q[:, 1], s * q[:, 0] + c * q[:, 2]], 1)
        ld = np.stack([c * d[:, 0] - s * d[:, 2], d[:, 1], s * d[:, 0] + c * d[:, 2]], 1)
        return lp.astype(np.float32), ld.astype(np.float32)

    def normal_to_world(self, n):
        a = math.radians(self.yaw_deg)
        c, s = math.cos(a), math.sin(a)
        return np.stack([c * n[:, 0] + s * n[:, 2], n[:, 1], -s * n[:, 0] + c * n[:, 2]], 1)

    def world_corners(self) -> np.ndarray:
        return self.world_corners_of(*self.obj.parts)

    def world_corners_of(self, *parts: "Shape") -> np.ndarray:
        pts = np.concatenate([part.extent() for part in parts])
        a = math.radians(self.yaw_deg)
        c, s = math.cos(a), math.sin(a)
        x = c * pts[:, 0] + s * pts[:, 2] + self.x_mm
        z = -s * pts[:, 0] + c * pts[:, 2] + self.z_mm
        return np.stack([x, pts[:, 1], z], 1)


def _brick_wall(rng, w_mm, h_mm, ppm: float = 0.5) -> np.ndarray:
    """Brick in stretcher bond (215 x 65 mm bricks, 10 mm joints) with a poster of random
    shapes, drawn at ``ppm`` pixels per mm."""
    def px(mm):
        return int(round(mm * ppm))
    w, h = px(w_mm), px(h_mm)
    mortar = np.array(hsv_bgr(rng.uniform(15, 25), 0.12, 0.72), np.float32)
    img = np.empty((h, w, 3), np.float32)
    img[:] = mortar
    bw, bh, gap = 215, 65, 10
    hue = rng.uniform(4, 14)
    for row, y in enumerate(range(0, int(h_mm), bh + gap)):
        offset = (row % 2) * (bw + gap) // 2
        for x in range(-offset, int(w_mm), bw + gap):
            col = hsv_bgr(hue + rng.normal(0, 2.5), rng.uniform(0.45, 0.75), rng.uniform(0.35, 0.62))
            cv2.rectangle(img, (px(x), px(y)), (px(x + bw), px(y + bh)), col, -1)
    grain = cv2.GaussianBlur(rng.normal(0, 12, (h, w)).astype(np.float32), (0, 0), 1.2)
    img += grain[..., None]
    # a poster: gradient ground, random shapes, a title
    pw, ph = px(rng.uniform(420, 560)), px(rng.uniform(560, 720))
    x0, y0 = int(w * rng.uniform(0.58, 0.7)), int(h * 0.1)
    ramp = np.linspace(0, 1, ph, dtype=np.float32)[:, None, None]
    c0 = np.array(hsv_bgr(rng.uniform(0, 180), 0.5, 0.9), np.float32)
    c1 = np.array(hsv_bgr(rng.uniform(0, 180), 0.7, 0.5), np.float32)
    poster = ((c0 * (1 - ramp) + c1 * ramp) * np.ones((1, pw, 1), np.float32)).astype(np.uint8)
    for _ in range(14):
        col = hsv_bgr(rng.uniform(0, 180), rng.uniform(0.4, 1), rng.uniform(0.4, 1))
        cx, cy, r = int(rng.uniform(0, pw)), int(rng.uniform(0, ph)), px(rng.uniform(20, 120))
        if rng.random() < 0.5:
            cv2.circle(poster, (cx, cy), r, col, -1, cv2.LINE_AA)
        else:
            cv2.rectangle(poster, (cx - r, cy - r // 2), (cx + r, cy + r // 2), col, -1)
    _fit_text(poster, pseudo_word(rng).upper(), px(20), ph - px(40), pw - px(40), px(60),
              (250, 250, 250), rng)
    img[y0:y0 + ph, x0:x0 + pw] = poster[: h - y0, : w - x0].astype(np.float32)
    return np.clip(img, 0, 255).astype(np.uint8)


def _oak(rng, w, h) -> np.ndarray:
    base = np.array(hsv_bgr(rng.uniform(12, 18), 0.55, 0.6), np.float32)
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    rings = np.sin(xx * 0.05 + 3 * np.sin(yy * 0.02) + rng.uniform(0, 6)) * 0.12
    img = base * (1 + rings[..., None]) + rng.normal(0, 6, (h, w, 1))
    return np.clip(img, 0, 255).astype(np.uint8)


@dataclass
class Room:
    """The studio's fixed surfaces and light, built once per dataset seed."""

    surfaces: list            # (Shape, None) in world coordinates
    light_dir: np.ndarray     # unit vector towards the key light
    light_rgb: np.ndarray     # linear BGR
    ambient_rgb: np.ndarray
    light_kelvin: float
    views: dict = field(default_factory=dict, repr=False)

    def empty_view(self, camera: StudioCamera) -> _EmptyView:
        if camera not in self.views:
            self.views[camera] = _EmptyView(self, camera)
        return self.views[camera]

    @classmethod
    def build(cls, seed: int = 0, wall_mm: float = 1650.0, table_front_mm: float = 550.0) -> "Room":
        rng = _rng("studio room", seed)
        # 0.5 px per mm: the camera resolves about 0.32 px per mm at the wall
        wall = Material(srgb_to_linear(_brick_wall(rng, 3200, 1800, ppm=0.5)))
        # the wall as a thin box so it uses the same intersection code: its -z face is seen
        wall_box = Box((-1600, -900, wall_mm), (1600, 900 + 0, wall_mm + 20), [wall] * 6)
        glass = Material(np.full((4, 4, 3), 0.004, np.float32), specular=0.9, shininess=200,
                         ir_return=0.0, mirror=0.45)
        oak = Material(srgb_to_linear(_oak(rng, 512, 64)))
        table = Box((-1400, -35, table_front_mm), (1400, 0, wall_mm), [oak, oak, oak, glass, oak, oak])
        floor_img = _oak(rng, 256, 256)
        floor = Material(srgb_to_linear((floor_img * 0.5).astype(np.uint8)))
        floor_box = Box((-3000, -780, 0), (3000, -750, 4000), [floor] * 6)
        kelvin = float(rng.uniform(3600, 4800))
        light = np.array([-0.45, 0.62, -0.64]) + rng.normal(0, 0.05, 3)
        light /= np.linalg.norm(light)
        # linear RGB -> BGR order for our images
        light_rgb = kelvin_rgb(kelvin)[::-1] * 2.2
        ambient = kelvin_rgb(float(rng.uniform(7000, 9000)))[::-1] * 0.55
        return cls(surfaces=[wall_box, table, floor_box], light_dir=light.astype(np.float32),
                   light_rgb=light_rgb.astype(np.float32), ambient_rgb=ambient.astype(np.float32),
                   light_kelvin=kelvin)


# --- rendering ----------------------------------------------------------------------------


class _Scene:
    """Everything a ray can hit: room surfaces (world frame) and placed objects."""

    def __init__(self, room: Room, placed: Sequence[Placed]):
        self.room = room
        self.items: list[tuple[Shape, Placed | None]] = [(s, None) for s in room.surfaces]
        for p in placed:
            self.items += [(part, p) for part in p.obj.parts]
        self.object_items = [i for i, (_, p) in enumerate(self.items) if p is not None]
        # a bounding sphere per object part (world frame): rays that miss it skip the
        # exact test, which is most rays for shadows, reflections and the projector
        self.spheres = {}
        for i in self.object_items:
            shape, placed = self.items[i]
            corners = placed.world_corners_of(shape)
            centre = corners.mean(axis=0)
            self.spheres[i] = (centre.astype(np.float32),
                               float(np.linalg.norm(corners - centre, axis=1).max()) + 1.0)

    def trace(self, o, d, only: Sequence[int] | None = None):
        """Nearest hit distance and item index per ray (index -1 and FAR when none)."""
        best = np.full(len(d), FAR, np.float32)
        which = np.full(len(d), -1, np.int32)
        for i in (range(len(self.items)) if only is None else only):
            shape, placed = self.items[i]
            if placed is not None:
                centre, radius = self.spheres[i]
                oc = o - centre
                b = _dot(oc, d)
                c = _dot(oc, oc) - radius * radius
                cand = np.nonzero((b * b - c >= 0) & ((b < 0) | (c < 0)))[0]
                if cand.size == 0:
                    continue
                lo, ld = placed.to_local(o[cand], d[cand])
                t = shape.intersect(lo, ld)
                closer = t < best[cand]
                best[cand[closer]] = t[closer]
                which[cand[closer]] = i
            else:
                t = shape.intersect(o, d)
                closer = t < best
                best[closer] = t[closer]
                which[closer] = i
        return best, which

    def surface(self, i, p, d):
        """Albedo, world normal and material list lookups for hits on item i."""
        shape, placed = self.items[i]
        if placed is not None:
            lp, ld = placed.to_local(p, d)
            albedo, n, part = shape.surface(lp, ld)
            n = placed.normal_to_world(n)
        else:
            albedo, n, part = shape.surface(p, d)
        mats = shape.materials
        spec = np.array([m.specular for m in mats], np.float32)[part]
        shin = np.array([m.shininess for m in mats], np.float32)[part]
        ir = np.array([m.ir_return for m in mats], np.float32)[part]
        mirror = np.array([m.mirror for m in mats], np.float32)[part]
        return albedo, n.astype(np.float32), spec, shin, ir, mirror

    def soft_visibility(self, p, n, light_dir, samples=4, cone=0.06) -> np.ndarray:
        """Fraction of the key light's disc visible from points p (soft shadows)."""
        vis = np.zeros(len(p), np.float32)
        if not self.object_items:
            return vis + 1
        start = p + n * 0.5
        for k in range(samples):
            ang = 2 * np.pi * (k + 0.5) / samples
            jitter = np.array([math.cos(ang), 0.6 * math.sin(ang), math.sin(ang)]) * cone
            ldir = light_dir + jitter.astype(np.float32)
            ldir = ldir / np.linalg.norm(ldir)
            dirs = np.broadcast_to(ldir, start.shape)
            t, _ = self.trace(start, np.ascontiguousarray(dirs), only=self.object_items)
            vis += (t >= FAR).astype(np.float32)
        return vis / samples


def _shade(scene: _Scene, p, d, albedo, n, spec, shin, shadows=True):
    room = scene.room
    n = np.where((_dot(n, d) > 0)[:, None], -n, n)     # face the viewer
    lam = np.clip(n @ room.light_dir, 0, 1)
    vis = scene.soft_visibility(p, n, room.light_dir) if shadows else 1.0
    half = room.light_dir[None, :] - d
    half /= np.linalg.norm(half, axis=1, keepdims=True) + 1e-9
    highlight = spec * np.clip(_dot(n, half), 0, 1) ** shin * (lam > 0)
    # ambient from the upper hemisphere: surfaces facing down get less
    sky = 0.75 + 0.25 * n[:, 1]
    colour = albedo * (room.ambient_rgb * sky[:, None] + room.light_rgb * (lam * vis)[:, None])
    colour += (highlight * vis)[:, None] * room.light_rgb * 0.8
    return colour


class _EmptyView:
    """The studio without objects as one camera sees it, computed once per room and camera.

    Objects change only the pixels whose rays (primary, mirrored in the glass, or from the
    projector) pass through an object's bounding sphere; everything else is looked up here.
    Object shadows need no room term: the key light comes from in front and above, so a
    shadow falls backwards onto the black glass (albedo 0.004), never on the wall or the
    oak edge in front, and a mirror image is not shadowed by the mirror's own shadow.
    """

    def __init__(self, room: "Room", camera: StudioCamera):
        scene = _Scene(room, [])
        self.dirs, self.axial = camera.rays()
        self.origin = camera.origin()
        o = np.broadcast_to(self.origin, self.dirs.shape).astype(np.float32)
        self.t, self.which = scene.trace(o, self.dirs)
        self.points = o + self.dirs * self.t[:, None]
        n_px = len(self.dirs)
        self.base = np.zeros((n_px, 3), np.float32)
        self.ir = np.ones(n_px, np.float32)
        self.cos_view = np.ones(n_px, np.float32)
        mirror_w = np.zeros(n_px, np.float32)
        normals = np.zeros((n_px, 3), np.float32)
        for i in np.unique(self.which[self.which >= 0]):
            sel = self.which == i
            p, d = self.points[sel], self.dirs[sel]
            albedo, n, spec, shin, ir, mirror = scene.surface(i, p, d)
            n = np.where((_dot(n, d) > 0)[:, None], -n, n)
            self.base[sel] = _shade(scene, p, d, albedo, n, spec, shin, shadows=False)
            self.ir[sel] = ir
            self.cos_view[sel] = np.abs(_dot(n, d))
            cos_i = np.clip(-_dot(n, d), 0, 1)
            mirror_w[sel] = (0.04 + 0.96 * (1 - cos_i) ** 5) * mirror   # Fresnel (Schlick)
            normals[sel] = n
        # the glass's mirror image of the room
        self.mirror_idx = np.nonzero(mirror_w > 0)[0]
        n = normals[self.mirror_idx]
        d = self.dirs[self.mirror_idx]
        self.mirror_w = mirror_w[self.mirror_idx]
        self.mirror_dir = (d - 2 * _dot(d, n)[:, None] * n).astype(np.float32)
        self.mirror_start = (self.points[self.mirror_idx] + n * 0.5).astype(np.float32)
        self.mirror_t, self.mirror_colour = _trace_and_shade(scene, self.mirror_start,
                                                             self.mirror_dir)
        self.colour = self.base.copy()
        self.colour[self.mirror_idx] += self.mirror_colour * self.mirror_w[:, None]
        # what the IR projector, baseline_mm to the right, sees of the room
        right = camera.axes()[0]
        self.projector = (self.origin + right * camera.baseline_mm).astype(np.float32)
        self.projector_t, _ = scene.trace(
            np.broadcast_to(self.projector, self.dirs.shape).astype(np.float32), self.dirs)


def _trace_and_shade(scene: "_Scene", o, d, only=None, shadows=False):
    """Nearest hit distance and its shaded colour (black where nothing is hit)."""
    t, which = scene.trace(o, d, only=only)
    colour = np.zeros((len(d), 3), np.float32)
    for i in np.unique(which[which >= 0]):
        sel = which == i
        q = o[sel] + d[sel] * t[sel, None]
        albedo, n, spec, shin, _, _ = scene.surface(i, q, d[sel])
        colour[sel] = _shade(scene, q, d[sel], albedo, n, spec, shin, shadows=shadows)
    return t, colour


def _through_spheres(o, d, spheres) -> np.ndarray:
    """Indices of rays that pass through any of the (centre, radius) spheres ahead of o."""
    keep = np.zeros(len(d), bool)
    for centre, radius in spheres:
        oc = o - centre
        b = _dot(oc, d)
        c = _dot(oc, oc) - radius * radius
        keep |= (b * b - c >= 0) & ((b < 0) | (c < 0))
    return np.nonzero(keep)[0]


def render_scene(placed: Sequence[Placed], room: Room, camera: StudioCamera = StudioCamera(),
                 seed: int = 0, noise: bool = True, exposure: float = 1.0) -> Frame:
    """Ray-cast the studio with ``placed`` objects: colour and Kinect-like depth."""
    rng = np.random.default_rng(seed)
    empty = room.empty_view(camera)
    scene = _Scene(room, placed)
    objects = scene.object_items
    spheres = []
    for p in placed:
        corners = p.world_corners()
        centre = corners.mean(axis=0).astype(np.float32)
        spheres.append((centre, float(np.linalg.norm(corners - centre, axis=1).max()) + 1.0))
    dirs = empty.dirs
    t, which = empty.t.copy(), empty.which.copy()
    colour = empty.colour.copy()
    ir_ok, cos_view = empty.ir.copy(), empty.cos_view.copy()
    origin = np.broadcast_to(empty.origin, dirs.shape)
    # primary rays through the objects
    cand = _through_spheres(origin, dirs, spheres)
    if cand.size:
        ot, ow = scene.trace(np.ascontiguousarray(origin[cand]), dirs[cand], only=objects)
        closer = ot < t[cand]
        hit_idx = cand[closer]
        t[hit_idx], which[hit_idx] = ot[closer], ow[closer]
        for i in np.unique(ow[closer]):
            sel = hit_idx[ow[closer] == i]
            p = empty.origin + dirs[sel] * t[sel, None]
            albedo, n, spec, shin, ir, _ = scene.surface(i, p, dirs[sel])
            colour[sel] = _shade(scene, p, dirs[sel], albedo, n, spec, shin)
            ir_ok[sel] = ir
            cos_view[sel] = np.abs(_dot(n, dirs[sel]))
    # the objects' mirror images in the glass (where the glass itself is still in view)
    still = which[empty.mirror_idx] == empty.which[empty.mirror_idx]
    mcand = _through_spheres(empty.mirror_start, empty.mirror_dir, spheres)
    mcand = mcand[still[mcand]]
    if mcand.size:
        mt, mcol = _trace_and_shade(scene, empty.mirror_start[mcand], empty.mirror_dir[mcand],
                                    only=objects)
        closer = mt < empty.mirror_t[mcand]
        px = empty.mirror_idx[mcand[closer]]
        colour[px] = empty.base[px] + mcol[closer] * empty.mirror_w[mcand[closer], None]
    points = empty.origin + dirs * t[:, None]
    # what the projector sees, objects included
    projector_t = empty.projector_t.copy()
    porigin = np.broadcast_to(empty.projector, dirs.shape)
    pcand = _through_spheres(porigin, dirs, spheres)
    if pcand.size:
        pt, _ = scene.trace(np.ascontiguousarray(porigin[pcand]), dirs[pcand], only=objects)
        projector_t[pcand] = np.minimum(projector_t[pcand], pt)
    h, w = camera.height, camera.width
    rgb = _colour_camera(colour.reshape(h, w, 3) * exposure, rng, noise)
    z = (t * empty.axial).reshape(h, w)
    depth = _kinect_depth(camera, empty.projector, projector_t.reshape(h, w), points, z,
                          (which >= 0).reshape(h, w), ir_ok.reshape(h, w),
                          cos_view.reshape(h, w), rng, noise)
    if not depth.any():
        depth[0, 0] = 1   # a frame needs a reading; an empty studio still has the wall
    return Frame(rgb=rgb, depth=depth, intrinsics=camera.intrinsics)


def _colour_camera(linear: np.ndarray, rng, noise: bool) -> np.ndarray:
    """A webcam-grade colour sensor: vignetting, slight defocus, shot and read noise, sRGB."""
    h, w = linear.shape[:2]
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    r2 = ((xx - w / 2) ** 2 + (yy - h / 2) ** 2) / ((w / 2) ** 2 + (h / 2) ** 2)
    img = linear * (1 - 0.28 * r2)[..., None]
    img = cv2.GaussianBlur(img, (0, 0), 0.65)
    if noise:
        shot = rng.normal(0, 1, img.shape).astype(np.float32) * np.sqrt(np.maximum(img, 0) * 0.0004)
        img = img + shot + rng.normal(0, 0.0025, img.shape).astype(np.float32)
    return linear_to_srgb(img)


def _kinect_depth(camera: StudioCamera, proj, pt, points, z, hit, ir_ok, cos_view, rng, noise):
    """Depth in mm (0 = no reading) from true optical-axis distances ``z``.

    ``proj`` is the IR projector's position and ``pt`` the distance to the first surface
    along each of its rays (its rays are the camera's, shifted by the baseline).
    """
    h, w = z.shape
    valid = hit & (z > 400) & (z < 4000)
    # projector shadow: points the projector (baseline to the right) cannot see
    right, down, forward = camera.axes()
    q = points - proj
    qz = q @ forward
    k = camera.intrinsics
    with np.errstate(divide="ignore", invalid="ignore"):
        pu = np.round(k.fx * (q @ right) / qz + k.cx)
        pv = np.round(k.fy * (q @ down) / qz + k.cy)
    inside = (qz > 0) & (pu >= 0) & (pu < w) & (pv >= 0) & (pv < h)
    dist = np.linalg.norm(q, axis=1)
    seen = np.ones(h * w, bool)
    idx = np.where(inside)[0]
    seen[idx] = dist[idx] <= pt.ravel()[pv[idx].astype(int) * w + pu[idx].astype(int)] + 12.0
    valid &= seen.reshape(h, w)
    # no infrared return (black glass): only isolated speckle pixels survive
    speckle = rng.random((h, w)) < 0.015
    valid &= (ir_ok > 0.5) | speckle
    if noise:
        # grazing surfaces scatter the pattern away: drop out more as the angle grows
        graze = np.clip((0.28 - cos_view) / 0.2, 0, 1)
        valid &= rng.random((h, w)) >= graze
        # depth jumps: the correlation window straddles two surfaces and fails
        zf = np.where(valid, z, 0).astype(np.float32)
        jump = np.zeros((h, w), bool)
        for axis in (0, 1):
            diff = np.abs(np.diff(zf, axis=axis)) > 40
            if axis == 0:
                jump[1:] |= diff
                jump[:-1] |= diff
            else:
                jump[:, 1:] |= diff
                jump[:, :-1] |= diff
        jump = cv2.dilate(jump.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0
        valid &= ~(jump & (rng.random((h, w)) < 0.45))
        valid &= rng.random((h, w)) >= 0.003
    bf = camera.ir_focal_px * camera.baseline_mm
    with np.errstate(divide="ignore", invalid="ignore"):
        disparity = bf / np.where(valid, z, 1e9)
    if noise:
        white = rng.normal(0, 1, (h, w)).astype(np.float32)
        blotch = cv2.GaussianBlur(rng.normal(0, 1, (h, w)).astype(np.float32), (0, 0), 2.5) * 2.5
        disparity = disparity + camera.disparity_noise_px * (0.6 * white + 0.8 * blotch)
    steps = np.round(disparity * camera.subpixel) / camera.subpixel
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.where(valid & (steps > 0), bf / steps, 0)
    return np.clip(np.round(out), 0, 65535).astype(np.uint16)


# --- placing objects and writing datasets -------------------------------------------------


def place(obj: StudioObject, yaw_deg: float, camera: StudioCamera = StudioCamera(),
          dx_mm: float = 0.0, dz_mm: float = 0.0) -> Placed:
    """Put ``obj`` centred in view with every point 700-1000 mm from the camera at this yaw.

    The object's home distance centres its band of camera depths in 700-1000 mm; ``dz_mm``
    (a tutor's placement) is clipped to what the band leaves free at this yaw.
    """
    lo, hi = BAND_MM[0] + BAND_MARGIN_MM, BAND_MM[1] - BAND_MARGIN_MM
    probe = Placed(obj, dx_mm, 0.0, yaw_deg)
    z = camera.camera_z(probe.world_corners())
    # camera z grows with world z by cos(tilt); find the world-z range that keeps all in band
    c = math.cos(math.radians(camera.tilt_deg))
    z_min, z_max = (lo - z.min()) / c, (hi - z.max()) / c
    if z_min > z_max:
        raise KilleError(f"the {obj.name} is too large to fit in the 70-100 cm band.")
    centre = (z_min + z_max) / 2
    return Placed(obj, dx_mm, float(np.clip(centre + dz_mm, z_min, z_max)), yaw_deg)


@dataclass(frozen=True)
class StudioSettings:
    """What ``write_dataset`` renders. Defaults: thesis protocol sizes (4 rounds, 8 test
    angles, 3 other instances) and a 13-frame presentation from -60 to +60 degrees."""

    objects: tuple[str, ...] = OBJECTS
    turn_frames: int = 13
    turn_range_deg: float = 60.0
    frame_interval_s: float = 0.1
    others: int = 3
    jitter_mm: float = 18.0
    jitter_deg: float = 5.0
    seed: int = 0
    noise: bool = True
    camera: StudioCamera = StudioCamera()

    def __post_init__(self) -> None:
        if len(self.objects) < 2 or len(set(self.objects)) != len(self.objects):
            raise ValueError("a dataset needs at least two distinct objects")
        for name in self.objects:
            if name not in KINDS:
                raise ValueError(f"the studio has no object {name!r}")
        if self.turn_frames < 2 or self.others < 1:
            raise ValueError("turn_frames must be at least 2 and others at least 1")
        if not 0 < self.turn_range_deg <= 180 or self.frame_interval_s <= 0:
            raise ValueError("turn_range_deg must be in (0, 180] and frame_interval_s positive")
        if self.jitter_mm < 0 or self.jitter_deg < 0:
            raise ValueError("jitter must not be negative")


def dataset_views(protocol: str, settings: StudioSettings) -> list[tuple[str, str, int, float, float]]:
    """(object, view, variant, yaw, timestamp) for every view ``protocol`` needs."""
    if protocol not in PROTOCOLS + ("all",):
        raise KilleError(f"unknown protocol {protocol!r}; choose one of "
                         f"{', '.join(PROTOCOLS + ('all',))}.")
    wanted = PROTOCOLS if protocol == "all" else (protocol,)
    out = []
    for name in settings.objects:
        if "baseline" in wanted or "category" in wanted:
            for r in range(1, ROUNDS + 1):
                out.append((name, f"round{r}", 0, 0.0, 0.0))
                if "baseline" in wanted or r == ROUNDS:
                    out.append((name, f"test{r}", 0, 0.0, 0.0))
        if "rotation" in wanted:
            n = settings.turn_frames
            for i in range(n):
                yaw = -settings.turn_range_deg + 2 * settings.turn_range_deg * i / (n - 1)
                out.append((name, f"turn{i:02d}", 0, yaw, i * settings.frame_interval_s))
            out += [(name, f"yaw{a:03d}", 0, float(a), 0.0) for a in TEST_ANGLES]
        if "category" in wanted:
            out += [(name, f"other{k}", k, 0.0, 0.0) for k in range(1, settings.others + 1)]
    return out


def write_dataset(out_dir: str | Path, protocol: str = "all", seed: int = 0,
                  settings: StudioSettings | None = None, progress=None) -> Path:
    """Render the studio dataset for ``protocol`` (or "all") under ``out_dir``; return it.

    Every view gets ``VIEW.json`` with the intrinsics and a ``scene`` record (generator,
    object, kind, shape, size, yaw, position), which ``kille_voice.frames`` keeps for people.
    """
    settings = settings or StudioSettings(seed=seed)
    if settings.seed != seed and seed:
        raise KilleError("give the seed either as seed= or in the settings, not both.")
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise KilleError(f"the dataset folder {out} is a file.")
    views = dataset_views(protocol, settings)   # checks the protocol before writing anything
    room = Room.build(settings.seed)
    objects: dict[tuple[str, int], StudioObject] = {}
    for name, view, variant, yaw, stamp in views:
        key = (name, variant)
        if key not in objects:
            objects[key] = make_object(name, settings.seed, variant)
        obj = objects[key]
        jr = _rng("studio view", settings.seed, name, view)
        if view.startswith("turn"):
            # a hand-held turn: the object follows the yaw and sways a little sideways
            frac = int(view[4:]) / (settings.turn_frames - 1)
            dx, dz, dyaw = 10.0 * math.sin(math.pi * frac), 0.0, 0.0
        else:
            dx, dz = jr.uniform(-1, 1, 2) * settings.jitter_mm
            dyaw = jr.uniform(-1, 1) * settings.jitter_deg
        placed = place(obj, yaw + dyaw, settings.camera, dx, dz)
        exposure = float(jr.uniform(0.92, 1.08))    # clouds over the window
        frame = render_scene([placed], room, settings.camera,
                             seed=int(jr.integers(0, 2 ** 31)), noise=settings.noise,
                             exposure=exposure)
        frame = Frame(frame.rgb, frame.depth, frame.intrinsics, timestamp=stamp)
        meta = {"scene": {"generator": GENERATOR, "seed": settings.seed, **obj.to_dict(),
                          "yaw_deg": round(placed.yaw_deg, 2),
                          "position_mm": [round(placed.x_mm, 1), 0.0, round(placed.z_mm, 1)],
                          "camera": {"height_mm": settings.camera.height_mm,
                                     "tilt_deg": settings.camera.tilt_deg},
                          "light_kelvin": round(room.light_kelvin)}}
        write_frame(frame, out / name.replace(" ", "_") / view, metadata=meta)
        if progress:
            progress(1)
    return out


# --- command line -------------------------------------------------------------------------


def _parse_objects(text: str | None) -> tuple[str, ...]:
    if not text:
        return OBJECTS
    names = tuple(n.strip().replace("_", " ") for n in text.split(",") if n.strip())
    for n in names:
        if n not in KINDS:
            raise KilleError(f"the studio has no object {n!r}; it has {', '.join(OBJECTS)}.")
    if len(names) < 2 or len(set(names)) != len(names):
        raise KilleError("--objects needs at least two different objects.")
    return names


def run_command(args: argparse.Namespace) -> int:
    """Handler of ``scene studio`` and ``python -m kille_voice.sources.studio``."""
    if args.turn_frames < 2:
        raise KilleError("--turn-frames must be at least 2.")
    if args.others < 1:
        raise KilleError("--others must be at least 1.")
    settings = StudioSettings(objects=_parse_objects(args.objects), seed=args.seed,
                              turn_frames=args.turn_frames, others=args.others)
    count = len(dataset_views(args.protocol, settings))
    done = [0]

    def tick(n):
        done[0] += n
        if not args.quiet and (done[0] % 20 == 0 or done[0] == count):
            print(f"studio: {done[0]}/{count} views", file=sys.stderr)

    out = write_dataset(args.out, args.protocol, settings.seed, settings, progress=tick)
    print(out)
    return 0


def _add_arguments(p: argparse.ArgumentParser) -> argparse.ArgumentParser:
    p.add_argument("--out", required=True, help="dataset folder to write")
    p.add_argument("--protocol", choices=PROTOCOLS + ("all",), default="all",
                   help="which protocol's views to write (default all)")
    p.add_argument("--seed", type=int, default=0, help="room, textures and placements")
    p.add_argument("--objects", help="comma-separated subset of: " + ", ".join(OBJECTS))
    p.add_argument("--turn-frames", type=int, default=13,
                   help="frames of the -60..+60 degree presentation (default 13)")
    p.add_argument("--others", type=int, default=3,
                   help="other instances of each kind for the category protocol (default 3)")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.set_defaults(func=run_command)
    return p


DESCRIPTION = ("Render the studio scenes (a renderer independent of `scene render`) into the "
               "`eval objects --dataset` layout.")


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add ``studio`` to a sub-command group (e.g. ``kille-voice scene``'s) and return it."""
    return _add_arguments(subparsers.add_parser(
        "studio", help="write an eval-objects dataset from the second (studio) renderer",
        description=DESCRIPTION))


def main(argv: list[str] | None = None) -> int:
    parser = _add_arguments(argparse.ArgumentParser(
        prog="python -m kille_voice.sources.studio", description=DESCRIPTION))
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    try:
        return run_command(args)
    except KilleError as exc:
        print(f"studio: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
