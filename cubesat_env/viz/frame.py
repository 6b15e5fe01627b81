"""RGB frames of one spacecraft's attitude (the envs' ``render_mode="rgb_array"``).

A software rasteriser on Pillow (``pip install 'cubesat-env[viz]'``): about a millisecond per
frame, no display and no OpenGL. The picture, for a person at a glance:

* left, a 3D view in the **orbit frame** (CCSDS LVLH: z to nadir, y against the orbit normal,
  x = y x z, along-track for a circular orbit), seen from above the anti-normal side: nadir
  and the Earth are always **down**, along-track to the **right**. The spacecraft is a box of
  its real proportions (``size_m``: a 3U is 10 x 10 x 34 cm) turning with q_bi, with its body
  axes (x red, y green, z blue, solid); the target axes (pointing tasks: the same colours,
  pale and dashed); the Sun direction (yellow, a disc at its tip; hollow and grey in eclipse),
  nadir (light blue, towards the Earth) and the geomagnetic field (magenta, unit direction).
  Arrows that point away from the viewer are drawn behind the body.
* right, the numbers: time [s], body rate [deg/s], the true pointing error [deg] and the
  target kind (pointing tasks), the Sun's visible fraction and |B| [uT].

Conventions as everywhere (docs/conventions.md): q_bi scalar first maps ECI components to body
components, ``dcm_bi = quat_to_dcm(q_bi)``; body vectors ``v_b`` reach ECI as
``dcm_bi.T @ v_b`` and the orbit frame as ``dcm_li @ dcm_bi.T @ v_b``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, NamedTuple

import numpy as np

from ..rotations import quat_to_dcm
from .rerun_log import AXIS_COLORS, MAG_COLOR, SUN_COLOR, TARGET_COLORS

#: default frame size [px] (multiples of 16: video encoders want even sizes)
WIDTH, HEIGHT = 576, 384
BACKGROUND = (12, 16, 32)
PANEL = (24, 30, 52)
TEXT = (230, 232, 240)
DIM_TEXT = (150, 156, 175)
NADIR_COLOR = (110, 190, 255)
EARTH_COLOR, EARTH_LIMB = (28, 66, 128), (70, 130, 210)
BODY_COLOR = np.array((205, 208, 215), dtype=np.float64)
ECLIPSE_SUN = (120, 110, 80)
#: camera: azimuth about the screen's up axis and elevation above the orbit plane [deg]
VIEW_AZIMUTH_DEG, VIEW_ELEVATION_DEG = 32.0, 22.0


class Scene(NamedTuple):
    """What one frame shows (SI units, frames in the names; see the module docstring).

    q_bi (4,), r_i and v_i (3,) [m, m/s] (the orbit frame), sun_hat_b (3,) unit, mag_b_t (3,)
    [T]; att_err_deg, q_ri (4,) and target only for the pointing tasks (else None)."""

    t_s: float
    rate_deg_s: float
    q_bi: np.ndarray
    r_i: np.ndarray
    v_i: np.ndarray
    sun_hat_b: np.ndarray
    mag_b_t: np.ndarray
    sun_fraction: float
    att_err_deg: float | None = None
    q_ri: np.ndarray | None = None
    target: str | None = None


def scene_from_info(info: Mapping[str, Any], v_i: np.ndarray) -> Scene:
    """The Scene of an env's ``info`` dict (one lane) and the lane's ECI velocity [m/s]."""
    return Scene(float(info["t_s"]), float(info["rate_deg_s"]), np.asarray(info["q_bi"]),
                 np.asarray(info["r_i"]), np.asarray(v_i), np.asarray(info["sun_hat_b"]),
                 np.asarray(info["mag_b_t"]), float(info["sun_fraction"]),
                 None if "att_err_deg" not in info else float(info["att_err_deg"]),
                 None if "q_ri" not in info else np.asarray(info["q_ri"]), info.get("target"))


def box_size_m(facets) -> np.ndarray:
    """Edge lengths (3,) [m] of the box whose six facets (+x, -x, +y, -y, +z, -z, as
    :func:`cubesat_env.disturbances.box_facets` orders them) are given."""
    cop = np.asarray(facets.cop_b, dtype=np.float64)
    return np.array([cop[2 * i, i] - cop[2 * i + 1, i] for i in range(3)])


def dcm_lvlh_i(r_i: np.ndarray, v_i: np.ndarray) -> np.ndarray:
    """dcm_li (3, 3): ECI components -> orbit frame (CCSDS LVLH) components (rows x, y, z)."""
    r, v = np.asarray(r_i, dtype=np.float64), np.asarray(v_i, dtype=np.float64)
    z = -r / np.linalg.norm(r)
    h = np.cross(r, v)
    y = -h / np.linalg.norm(h)
    return np.array([np.cross(y, z), y, z])


def camera_basis(azimuth_deg: float = VIEW_AZIMUTH_DEG,
                 elevation_deg: float = VIEW_ELEVATION_DEG) -> np.ndarray:
    """(3, 3) rows right, up, out (towards the viewer) in orbit-frame components.

    At zero angles right = x (along-track), up = -z (zenith), out = y; the azimuth turns the
    viewer about up, the elevation lifts it above the orbit plane. Nadir stays straight down."""
    a, e = math.radians(azimuth_deg), math.radians(elevation_deg)
    right0, up0, out0 = np.eye(3)[0], -np.eye(3)[2], np.eye(3)[1]
    right = math.cos(a) * right0 - math.sin(a) * out0
    out_a = math.sin(a) * right0 + math.cos(a) * out0
    out = math.cos(e) * out_a + math.sin(e) * up0
    up = math.cos(e) * up0 - math.sin(e) * out_a
    return np.array([right, up, out])


def _pil():
    try:
        from PIL import Image, ImageDraw, ImageFont
    except ImportError as e:  # pragma: no cover - Pillow is a core dependency
        raise ImportError("render_mode='rgb_array' needs Pillow (a dependency of "
                          "cubesat-env): pip install pillow") from e
    return Image, ImageDraw, ImageFont


def _font(size: int):
    _, _, ImageFont = _pil()
    try:
        return ImageFont.load_default(size=size)  # FreeType build of Pillow >= 10.1
    except TypeError:  # pragma: no cover - older Pillow: the fixed bitmap font
        return ImageFont.load_default()


class _Glyphs:
    """Text masks of one font, rendered once: a cached string (labels) is one paste, any
    other (numbers) one paste a character, a few microseconds each; FreeType rendering costs
    ~0.1 ms a call."""

    def __init__(self, font, image_cls, draw_cls):
        self.font, self._Image, self._Draw = font, image_cls, draw_cls
        self.masks: dict[str, tuple[Any, float]] = {}
        self.height = int(math.ceil(getattr(font, "size", 11) * 1.3))

    def _mask(self, text: str):
        g = self.masks.get(text)
        if g is None:
            adv = float(self.font.getlength(text))
            m = self._Image.new("L", (max(1, int(math.ceil(adv)) + 2), self.height), 0)
            self._Draw.Draw(m).text((0, 0), text, fill=255, font=self.font)
            m.load()
            g = self.masks[text] = (m, adv)
        return g

    def width(self, text: str) -> float:
        return self._mask(text)[1] if text in self.masks else sum(
            self._mask(ch)[1] for ch in text)

    def draw(self, img, xy: tuple[float, float], text: str, color, whole: bool = False) -> None:
        """Paste text at xy (top left) in color; whole: cache the string as one mask."""
        x, y = float(xy[0]), int(xy[1])
        parts = (text,) if whole or text in self.masks else text
        core = img.im  # the core paste: Image.paste's checks cost more than the copy
        for part in parts:
            m, adv = self._mask(part)
            if part != " ":
                xi = int(round(x))
                core.paste(color + (255,), (xi, y, xi + m.width, y + m.height), m.im)
            x += adv


class FrameRenderer:
    """Draws Scenes of one spacecraft: ``FrameRenderer(size_m, title).render(scene)`` -> (H, W,
    3) uint8. The static parts (panel, legend, Earth) are drawn once; a frame costs about a
    millisecond (bench/bench_render.py)."""

    def __init__(self, size_m: np.ndarray, title: str = "", width: int = WIDTH,
                 height: int = HEIGHT):
        if width < 320 or height < 240:
            raise ValueError(f"frame size must be at least 320 x 240 px, got {width} x {height}")
        self._args = (np.asarray(size_m, dtype=np.float64).copy(), title, width, height)
        Image, ImageDraw, _ = _pil()
        self._Image, self._Draw = Image, ImageDraw
        self.width, self.height = int(width), int(height)
        self.view = min(self.height, self.width - 180)  # square 3D view on the left
        self.cx, self.cy = self.view / 2.0, self.view / 2.0 - 0.04 * self.view
        self.unit = 0.36 * self.view  # screen length of a unit arrow [px]
        self.cam = camera_basis()
        size = np.asarray(size_m, dtype=np.float64)
        half = 0.5 * size / size.max() * 0.75 * self.unit  # box half-edges [px]
        s = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        self.corners_b = s * half  # (8, 3), corner i has signs of bits (x: 4, y: 2, z: 1)
        # faces: (axis, sign, corner indices in order around the face)
        self.faces = ((0, 1, (4, 5, 7, 6)), (0, -1, (0, 2, 3, 1)), (1, 1, (2, 6, 7, 3)),
                      (1, -1, (0, 1, 5, 4)), (2, 1, (1, 3, 7, 5)), (2, -1, (0, 4, 6, 2)))
        self.light = np.array([0.45, 0.75, 0.5]) / np.linalg.norm([0.45, 0.75, 0.5])
        self.font = _Glyphs(_font(15), Image, ImageDraw)
        self.small = _Glyphs(_font(12), Image, ImageDraw)
        self.title = title
        self._background = self._draw_background()
        # one RGBA canvas, reset by an in-place paste: RGBA -> packed RGB bytes is the fast
        # export (a fresh RGB image and its tobytes cost ~10x more)
        self._canvas = self._background.copy()
        self._draw = self._Draw.Draw(self._canvas)

    def __getstate__(self) -> dict:
        """Copies and pickles carry the arguments; Pillow's objects are rebuilt."""
        return {"args": self._args}

    def __setstate__(self, state: dict) -> None:
        self.__init__(*state["args"])

    # ------------------------------------------------------------------ static parts
    def _draw_background(self):
        img = self._Image.new("RGBA", (self.width, self.height), BACKGROUND + (255,))
        d = self._Draw.Draw(img)
        v = self.view
        # the Earth below (nadir is straight down on the screen)
        r_earth = 2.2 * v
        cy = 0.9 * v + r_earth  # the limb 10 % above the bottom edge
        d.ellipse((self.cx - r_earth, cy - r_earth, self.cx + r_earth, cy + r_earth),
                  fill=EARTH_COLOR, outline=EARTH_LIMB, width=3)
        d.text((8, self.height - 22), "Earth", fill=NADIR_COLOR, font=self.small.font)
        d.text((8, 6), "orbit frame: nadir down, along-track right", fill=DIM_TEXT,
               font=self.small.font)
        # the panel
        x0 = v
        d.rectangle((x0, 0, self.width, self.height), fill=PANEL)
        d.text((x0 + 12, 10), self.title, fill=TEXT, font=self.font.font)
        y = self.height - 8 - 18 * 6
        legend = (("body x y z", AXIS_COLORS, False), ("target x y z", TARGET_COLORS, True),
                  ("Sun", (SUN_COLOR,), False), ("nadir", (NADIR_COLOR,), False),
                  ("field B", (MAG_COLOR,), False))
        d.text((x0 + 12, y - 20), "legend", fill=DIM_TEXT, font=self.small.font)
        for label, colors, dashed in legend:
            for i, c in enumerate(colors):
                xa = x0 + 12 + i * 14
                if dashed:
                    d.line((xa, y + 8, xa + 4, y + 8), fill=c, width=3)
                    d.line((xa + 7, y + 8, xa + 11, y + 8), fill=c, width=3)
                else:
                    d.line((xa, y + 8, xa + 11, y + 8), fill=c, width=3)
            d.text((x0 + 58, y), label, fill=TEXT, font=self.small.font)
            y += 18
        return img

    # ------------------------------------------------------------------ one frame
    def render(self, scene: Scene) -> np.ndarray:
        """The frame of one Scene: (height, width, 3) uint8 RGB, a new read-only array (copy
        it to draw on it)."""
        img, d = self._canvas, self._draw
        img.paste(self._background, (0, 0))
        dcm_li = dcm_lvlh_i(scene.r_i, scene.v_i)
        dcm_bi = quat_to_dcm(np.asarray(scene.q_bi, dtype=np.float64))
        cam = self.cam @ dcm_li  # rows right, up, out in ECI components
        cam_b = cam @ dcm_bi.T  # ... in body components
        items: list[tuple[float, Any]] = []  # (depth, draw) painted back to front
        for i in range(3):
            items.append(self._arrow(img, cam_b[:, i] * 0.85, AXIS_COLORS[i], "xyz"[i], width=4))
        if scene.q_ri is not None:
            cam_r = cam @ quat_to_dcm(np.asarray(scene.q_ri, dtype=np.float64)).T
            for i in range(3):
                items.append(self._arrow(img, cam_r[:, i], TARGET_COLORS[i], "xyz"[i] + "'",
                                         width=3, dashed=True))
        lit = scene.sun_fraction > 0.5
        sun = cam_b @ np.asarray(scene.sun_hat_b, dtype=np.float64)
        items.append(self._arrow(img, sun, SUN_COLOR if lit else ECLIPSE_SUN, "Sun", width=3,
                                 tip_disc=True, hollow=not lit))
        nadir = cam @ (-np.asarray(scene.r_i, dtype=np.float64) / np.linalg.norm(scene.r_i))
        items.append(self._arrow(img, nadir, NADIR_COLOR, "nadir", width=3))
        b = np.asarray(scene.mag_b_t, dtype=np.float64)
        nb = np.linalg.norm(b)
        if nb > 0:
            items.append(self._arrow(img, cam_b @ (b / nb), MAG_COLOR, "B", width=3))
        items.append((0.0, lambda d: self._box(d, cam_b)))
        for _, draw in sorted(items, key=lambda it: it[0]):
            draw(d)
        self._text(img, scene, nb)
        raw = img.tobytes("raw", "RGB")
        return np.frombuffer(raw, np.uint8).reshape(self.height, self.width, 3)

    def _screen(self, p: np.ndarray) -> tuple[float, float]:
        """Screen point of camera coordinates p (right, up, ...) [px]."""
        return self.cx + p[0], self.cy - p[1]

    def _arrow(self, img, v_cam: np.ndarray, color, label: str, width: int = 3,
               dashed: bool = False, tip_disc: bool = False, hollow: bool = False):
        """(depth, draw) of an arrow from the body's centre along v_cam (camera components,
        length in units of self.unit)."""
        tip = v_cam * self.unit
        depth = float(v_cam[2])
        c = tuple(color)

        def draw(d):
            x0, y0 = self._screen((0.0, 0.0))
            x1, y1 = self._screen(tip)
            if dashed:
                for k in range(0, 10, 2):
                    d.line((x0 + (x1 - x0) * k / 10, y0 + (y1 - y0) * k / 10,
                            x0 + (x1 - x0) * (k + 1) / 10, y0 + (y1 - y0) * (k + 1) / 10),
                           fill=c, width=width)
            else:
                d.line((x0, y0, x1, y1), fill=c, width=width)
            dx, dy = x1 - x0, y1 - y0
            n = math.hypot(dx, dy)
            if tip_disc:
                r = 9
                d.ellipse((x1 - r, y1 - r, x1 + r, y1 + r), fill=None if hollow else c,
                          outline=c, width=2)
            elif n > 8:
                ux, uy = dx / n, dy / n
                h = 11.0
                d.polygon(((x1, y1), (x1 - h * ux + 0.5 * h * uy, y1 - h * uy - 0.5 * h * ux),
                           (x1 - h * ux - 0.5 * h * uy, y1 - h * uy + 0.5 * h * ux)), fill=c)
            else:  # along the line of sight: a ring (towards) or a cross (away)
                if depth >= 0:
                    d.ellipse((x1 - 6, y1 - 6, x1 + 6, y1 + 6), outline=c, width=2)
                else:
                    d.line((x1 - 5, y1 - 5, x1 + 5, y1 + 5), fill=c, width=2)
                    d.line((x1 - 5, y1 + 5, x1 + 5, y1 - 5), fill=c, width=2)
            gap = 12 if tip_disc else 6
            lx = x1 + (gap if dx >= 0 else -gap - self.small.width(label))
            ly = y1 - 8
            if dashed and n > 8:  # target labels beside the line: clear of a solid arrow on it
                lx, ly = lx - 14 * dy / n, ly + 14 * dx / n
            self.small.draw(img, (lx, ly), label, c, whole=True)

        # ties (a target axis on nadir or the Sun): the dashed target axis on top
        return depth * 0.5 + (1e-3 if dashed else 0.0), draw

    def _box(self, d, cam_b: np.ndarray) -> None:
        """The body: visible faces of the box, shaded by a fixed light, +z face tinted."""
        pts = self.corners_b @ cam_b.T  # (8, 3) camera coordinates [px]
        for axis, sign, idx in self.faces:
            n_cam = sign * cam_b[:, axis]
            if n_cam[2] <= 0.0:
                continue
            shade = 0.45 + 0.55 * max(0.0, float(n_cam @ self.light))
            col = BODY_COLOR * shade
            if axis == 2 and sign > 0:  # +z face (the 3U's top, the pointing axis)
                col = col * 0.7 + np.array(AXIS_COLORS[2]) * 0.3
            poly = [self._screen(pts[i]) for i in idx]
            d.polygon(poly, fill=tuple(int(x) for x in col), outline=(40, 44, 60))

    def _text(self, img, scene: Scene, b_t: float) -> None:
        x = self.view + 12
        lines = [("t", f"{scene.t_s:,.1f} s"), ("rate", f"{scene.rate_deg_s:.3g} deg/s")]
        if scene.att_err_deg is not None:
            lines.append(("error", f"{scene.att_err_deg:.3g} deg"))
        if scene.target is not None:
            lines.append(("target", str(scene.target)))
        frac = scene.sun_fraction
        lines.append(("Sun", "lit" if frac >= 0.999 else
                      ("eclipse" if frac <= 0.001 else f"{100 * frac:.0f} % (penumbra)")))
        lines.append(("|B|", f"{b_t * 1e6:.1f} uT"))
        y = 40
        for name, value in lines:
            self.font.draw(img, (x, y), name, DIM_TEXT, whole=True)
            self.font.draw(img, (x + 58, y), value, TEXT)
            y += 24


def main(argv=None) -> int:
    """``python -m cubesat_env.viz.frame``: save the frame of an env after some steps."""
    import argparse

    ap = argparse.ArgumentParser(
        prog="python -m cubesat_env.viz.frame",
        description="Save the rgb_array frame of an env after --steps zero-action steps as PNG "
                    "(the pictures of docs/gymnasium.md).")
    from ..tasks import ENV_ID, ENV_IDS, env_id_arg

    ap.add_argument("--env", default=ENV_ID["pointing"], type=env_id_arg, choices=ENV_IDS,
                    help="gymnasium id or task name (default %(default)s)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--steps", type=int, default=0, help="zero-action steps before the frame")
    ap.add_argument("--target", help="reset option target (pointing tasks): inertial, nadir, sun")
    ap.add_argument("--out", required=True, help="PNG path")
    args = ap.parse_args(argv)
    if args.steps < 0:
        ap.error("--steps must be >= 0")
    import gymnasium as gym

    import cubesat_env  # noqa: F401  (registers the ids)

    Image, _, _ = _pil()
    env = gym.make(args.env, render_mode="rgb_array")
    env.reset(seed=args.seed, options={"target": args.target} if args.target else None)
    for _ in range(args.steps):
        _, _, te, tr, _ = env.step(np.zeros(env.action_space.shape, np.float32))
        if te or tr:
            break
    Image.fromarray(env.render()).save(args.out, optimize=True)
    print(f"{args.out}: {args.env} seed {args.seed} after {args.steps} steps")
    return 0


if __name__ == "__main__":
    import sys

    sys.exit(main())
