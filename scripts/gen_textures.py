#!/usr/bin/env python3
"""Generate the textures of the seven target-reaching objects (assets/textures/reach_*.png).

Deterministic: only Pillow's drawing primitives and numpy's seeded PCG64 generator are used, so
running it again rewrites the same pixels. Usage (from anywhere):

    python3 scripts/gen_textures.py            # writes assets/textures/reach_*.png
    python3 scripts/gen_textures.py --out DIR  # somewhere else

Conventions (MuJoCo 3.17 texture mapping of a `type="2d"` texture on primitive geoms, checked by
rendering):
- Box: every face shows the whole image; on the top face (+z) the image's right is the geom's +x
  and the image's up is the geom's +y (a map seen from above). The images below are drawn in
  that map view, so a top texture's "up" is the object's +y.
- Cylinder cap: the whole image on the disc's bounding square, rotated by 180 degrees (image right
  = -x); `disc()` images are drawn in map view and rotated here before saving.
- Cylinder side: the image wraps around once (u = azimuth), v runs up the side.
- Ellipsoid / sphere: u = azimuth, v = latitude; the image's top row sits at the top pole.

Every texture is small (128 or 256 px wide); the whole set is well under 1 MB.
"""
import argparse
import math
import os

import numpy as np
from PIL import Image, ImageDraw

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def grain(img, seed, amount=8):
    """Adds a little seeded per-pixel noise (printing / material grain)."""
    a = np.asarray(img, dtype=np.int16)
    rng = np.random.default_rng(seed)
    n = rng.integers(-amount, amount + 1, size=a.shape[:2], dtype=np.int16)[..., None]
    return Image.fromarray(np.clip(a + n, 0, 255).astype(np.uint8), "RGB")


def disc_to_cap(img):
    """A map-view disc image turned into the orientation MuJoCo's cylinder cap uses."""
    return img.rotate(180)


def star(d, cx, cy, r_out, r_in, n, fill, rot=-90.0):
    pts = []
    for k in range(2 * n):
        r = r_out if k % 2 == 0 else r_in
        a = math.radians(rot + 180.0 * k / n)
        pts.append((cx + r * math.cos(a), cy + r * math.sin(a)))
    d.polygon(pts, fill=fill)


# ---------------------------------------------------------------------------------------------
# Mug: a coffee cup seen from above (white rim, dark coffee, cream swirl towards the handle) and
# a red side with a white band and a yellow star.

def mug_top():
    s = 128
    im = Image.new("RGB", (s, s), (240, 238, 232))
    d = ImageDraw.Draw(im)
    d.ellipse([9, 9, s - 10, s - 10], fill=(70, 38, 22))              # coffee
    # Latte art: a big cream heart on the handle side (+x = image right), pointing at it.
    d.ellipse([52, 30, 92, 66], fill=(236, 214, 176))
    d.ellipse([52, 62, 92, 98], fill=(236, 214, 176))
    d.polygon([(60, 38), (60, 90), (112, 64)], fill=(236, 214, 176))
    d.ellipse([30, 56, 44, 70], fill=(236, 214, 176))                 # a drop opposite
    return disc_to_cap(grain(im, 11, 4))


def mug_side():
    w, h = 256, 128
    im = Image.new("RGB", (w, h), (200, 30, 36))
    d = ImageDraw.Draw(im)
    d.rectangle([0, 40, w, 70], fill=(245, 245, 240))
    star(d, 64, 55, 26, 11, 5, (250, 200, 20))
    d.rectangle([150, 48, 230, 62], fill=(30, 40, 120))
    return grain(im, 12, 5)


# ---------------------------------------------------------------------------------------------
# Shoe: laces on a grey tongue (the tongue box's top face: +x = toe).

def shoe_laces():
    w, h = 128, 64
    im = Image.new("RGB", (w, h), (120, 124, 132))
    d = ImageDraw.Draw(im)
    for k in range(5):
        x = 12 + 24 * k
        d.line([(x, 6), (x + 16, h - 7)], fill=(250, 250, 250), width=5)
        d.line([(x, h - 7), (x + 16, 6)], fill=(250, 250, 250), width=5)
    for k in range(6):
        x = 10 + 24 * k
        d.ellipse([x - 3, 2, x + 3, 8], fill=(30, 30, 30))
        d.ellipse([x - 3, h - 9, x + 3, h - 3], fill=(30, 30, 30))
    return grain(im, 21, 4)


def shoe_upper():
    """Navy upper (ellipsoid: u = azimuth from +x, v = 0 at the top pole) with orange flashes on
    both flanks (u = 64: +y, u = 192: -y), above the sole."""
    w, h = 256, 128
    im = Image.new("RGB", (w, h), (28, 44, 110))
    d = ImageDraw.Draw(im)
    # A flash on the left and right flanks: two sectors of azimuth (a quarter turn apart from
    # the toe and heel), at mid latitude.
    for u0 in (64, 192):
        d.polygon([(u0 - 36, 58), (u0 + 40, 32), (u0 + 44, 42), (u0 - 30, 68)], fill=(250, 120, 20))
    d.rectangle([0, 112, w, h], fill=(235, 235, 235))
    return grain(im, 22, 5)


# ---------------------------------------------------------------------------------------------
# Truck: red cab roof with a white racing stripe and a black sun-roof towards the back; a yellow
# tipper bed with a hazard border and a sand load.

def truck_cab():
    s = 128
    im = Image.new("RGB", (s, s), (210, 28, 28))
    d = ImageDraw.Draw(im)
    d.rectangle([0, 52, s, 76], fill=(250, 250, 250))                 # stripe along x
    d.rectangle([8, 20, 44, 44], fill=(25, 25, 30))                   # hatch, back-left
    return grain(im, 31, 5)


def truck_bed():
    w, h = 192, 128
    im = Image.new("RGB", (w, h), (245, 190, 20))
    d = ImageDraw.Draw(im)
    for k in range(-h, w + h, 24):                                    # hazard stripes
        d.polygon([(k, 0), (k + 12, 0), (k + 12 - h, h), (k - h, h)], fill=(30, 30, 30))
    d.rectangle([14, 14, w - 15, h - 15], fill=(245, 190, 20))
    rng = np.random.default_rng(32)
    a = np.asarray(im).copy()
    sand = np.array([176, 136, 84], dtype=np.int16)
    noise = rng.integers(-18, 19, size=(h - 44, w - 60, 1), dtype=np.int16)
    a[22:h - 22, 22:w - 38] = np.clip(sand + noise, 0, 255).astype(np.uint8)
    im = Image.fromarray(a, "RGB")
    d = ImageDraw.Draw(im)
    d.ellipse([40, 40, 80, 72], fill=(150, 110, 64))                  # a heap, off-centre
    return grain(im, 33, 3)


# ---------------------------------------------------------------------------------------------
# Kettle: a black lid with a silver hinge bar on the handle side (-x), a red button, and a white
# arrow pointing to the spout (+x); a steel body with a blue water window.

def kettle_lid():
    s = 128
    im = Image.new("RGB", (s, s), (200, 204, 210))
    d = ImageDraw.Draw(im)
    d.ellipse([6, 6, s - 7, s - 7], fill=(30, 30, 34))
    d.rectangle([12, 44, 30, 84], fill=(190, 194, 200))               # hinge bar at -x
    d.ellipse([36, 54, 56, 74], fill=(220, 30, 30))                   # button
    d.polygon([(70, 56), (96, 56), (96, 46), (116, 64), (96, 82), (96, 72), (70, 72)],
              fill=(240, 240, 240))                                   # arrow to +x
    return disc_to_cap(grain(im, 41, 4))


def kettle_side():
    w, h = 256, 128
    im = Image.new("RGB", (w, h), (172, 178, 186))
    d = ImageDraw.Draw(im)
    for y in range(0, h, 6):                                          # brushed steel
        d.line([(0, y), (w, y)], fill=(182, 188, 196), width=2)
    d.rectangle([112, 20, 144, 108], fill=(40, 110, 200))             # water window
    for y in (40, 60, 80):
        d.line([(112, y), (124, y)], fill=(240, 240, 240), width=2)
    d.rectangle([0, 0, w, 10], fill=(30, 30, 34))
    return grain(im, 42, 4)


# ---------------------------------------------------------------------------------------------
# Cereal box, lying on its back: the front panel (a map view, +y up) and the narrow sides.

def cereal_front():
    w, h = 256, 192
    im = Image.new("RGB", (w, h), (250, 170, 20))
    a = np.asarray(im).copy()
    ramp = np.linspace(0, 1, w)[None, :, None]
    a = np.clip(a * (1 - 0.25 * ramp) + np.array([40, 0, 0]) * ramp, 0, 255).astype(np.uint8)
    im = Image.fromarray(a, "RGB")
    d = ImageDraw.Draw(im)
    d.rectangle([0, 0, w, 46], fill=(200, 20, 40))                    # red banner (+y edge)
    for k, x in enumerate(range(14, 170, 26)):                        # "letters"
        hgt = 28 if k % 2 == 0 else 22
        d.rectangle([x, 46 - 8 - hgt, x + 16, 46 - 8], fill=(255, 255, 255))
        d.rectangle([x + 5, 46 - 8 - hgt + 6, x + 11, 46 - 14], fill=(200, 20, 40))
    star(d, 222, 24, 20, 9, 8, (255, 230, 0))                         # badge, top-right
    # A white bowl bottom-right, with cereal rings.
    d.ellipse([118, 92, 246, 182], fill=(250, 250, 250))
    d.ellipse([128, 98, 236, 140], fill=(236, 236, 240))
    rng = np.random.default_rng(51)
    for _ in range(16):
        cx = 182 + rng.uniform(-44, 44)
        cy = 118 + rng.uniform(-14, 14)
        d.ellipse([cx - 7, cy - 5, cx + 7, cy + 5], fill=(170, 100, 30))
        d.ellipse([cx - 2, cy - 1.5, cx + 2, cy + 1.5], fill=(236, 236, 240))
    # A green leaf, bottom-left.
    d.ellipse([18, 112, 86, 150], fill=(40, 150, 50))
    d.line([(22, 131), (82, 131)], fill=(20, 90, 30), width=3)
    return grain(im, 52, 4)


def cereal_side():
    w, h = 128, 128
    im = Image.new("RGB", (w, h), (245, 245, 240))
    d = ImageDraw.Draw(im)
    d.rectangle([0, 0, w, 30], fill=(200, 20, 40))
    for y in range(44, 120, 10):
        d.rectangle([10, y, 10 + (37 * y) % 90 + 20, y + 4], fill=(90, 90, 90))
    return grain(im, 53, 3)


# ---------------------------------------------------------------------------------------------
# Stapler: the red top arm (map view, +x = nose) with a black grip at the nose, a white logo
# stripe and a silver cap at the back.

def stapler_top():
    w, h = 256, 64
    im = Image.new("RGB", (w, h), (205, 25, 30))
    d = ImageDraw.Draw(im)
    d.rounded_rectangle([168, 10, 246, 54], radius=18, fill=(28, 28, 30))   # grip at +x
    d.rectangle([60, 26, 140, 38], fill=(250, 250, 250))                   # logo stripe
    d.polygon([(144, 20), (160, 32), (144, 44)], fill=(250, 250, 250))
    d.rectangle([0, 0, 22, h], fill=(190, 192, 196))                       # end cap at -x
    return grain(im, 61, 4)


# ---------------------------------------------------------------------------------------------
# Teapot: white porcelain (ellipsoid: u = azimuth, v = latitude) with a blue band and a blue
# flower on one side only.

def teapot_body():
    w, h = 256, 128
    im = Image.new("RGB", (w, h), (245, 245, 248))
    d = ImageDraw.Draw(im)
    d.rectangle([0, 18, w, 26], fill=(30, 60, 170))                   # band near the lid
    for x in range(0, w, 16):                                         # scallops
        d.pieslice([x, 20, x + 16, 32], 0, 180, fill=(30, 60, 170))
    d.rectangle([0, 100, w, 108], fill=(30, 60, 170))                 # band near the foot
    # One big flower, a quarter of the azimuth wide (one flank only).
    # u = azimuth from +x counter-clockwise (u = 64: the +y flank), v = 0 at the top pole; the
    # lid hides rows above ~21, so the flower sits just below it, where the camera sees it.
    cx, cy = 64, 48
    for k in range(6):
        a = 2 * math.pi * k / 6
        px, py = cx + 18 * math.cos(a), cy + 10 * math.sin(a)
        d.ellipse([px - 12, py - 8, px + 12, py + 8], fill=(40, 80, 190))
    d.ellipse([cx - 9, cy - 6, cx + 9, cy + 6], fill=(250, 200, 30))
    for x in (160, 192, 224):
        d.ellipse([x - 3, 45, x + 3, 51], fill=(40, 80, 190))
    return grain(im, 71, 3)


TEXTURES = {
    "reach_mug_top": mug_top,
    "reach_mug_side": mug_side,
    "reach_shoe_laces": shoe_laces,
    "reach_shoe_upper": shoe_upper,
    "reach_truck_cab": truck_cab,
    "reach_truck_bed": truck_bed,
    "reach_kettle_lid": kettle_lid,
    "reach_kettle_side": kettle_side,
    "reach_cereal_front": cereal_front,
    "reach_cereal_side": cereal_side,
    "reach_stapler_top": stapler_top,
    "reach_teapot_body": teapot_body,
}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=os.path.join(ROOT, "assets", "textures"))
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    total = 0
    for name, fn in TEXTURES.items():
        path = os.path.join(args.out, name + ".png")
        fn().save(path, format="PNG", optimize=True)
        total += os.path.getsize(path)
    print(f"wrote {len(TEXTURES)} textures ({total / 1024:.0f} KiB) to {args.out}")


if __name__ == "__main__":
    main()
