"""Image environments end to end: scene files naming six cube faces or a 2:1 equirect, relative to
the scene file, rendered by GL and the oracle alike, and seen where GL's cube-map convention puts
each face (OpenGL 4.6, table 8.19; a face image's top row is t = 0)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from phongpack import load_scene
from phongpack.cli import main
from phongpack.reference.environment import cube_map
from phongpack.verify.check import CheckGates, run_check

from conftest import MODELS

SPHERE = MODELS / "sphere_high.obj"
NAMES = ("px", "nx", "py", "ny", "pz", "nz")
#: One sRGB colour per face, in GL order; +z's has red 128 (linear 0.2158605, below).
FACE_COLOURS = {"px": (200, 40, 40), "nx": (40, 200, 40), "py": (40, 40, 200), "ny": (200, 200, 40),
                "pz": (128, 64, 200), "nz": (40, 200, 200)}
#: The +z face's quadrants, as the image file shows them (top-left, top-right, bottom-left, bottom-right).
QUADRANTS = {"top-left": (250, 0, 0), "top-right": (0, 250, 0), "bottom-left": (0, 0, 250), "bottom-right": (250, 250, 0)}
#: sRGB 128 decoded: ((128/255 + 0.055) / 1.055) ** 2.4, worked by hand (IEC 61966-2-1).
SRGB_128 = 0.2158605

#: A mirror sphere of radius 1 at the origin, seen from z = 3 along -z on 33 x 33 pixels; the
#: sphere spans pixels 2..30 (its centre is pixel 16). A reflection turns twice the normal's
#: angle, so the +z face fills the middle, the side faces a ring around it, -z the rim.
VIEW = """
[camera]
eye = [0.0, 0.0, 3.0]
target = [0.0, 0.0, 0.0]
up = [0.0, 1.0, 0.0]
fov_y = 45.0

[render]
width = 33
height = 33
"""


def linear(srgb) -> np.ndarray:
    """An 8-bit sRGB colour decoded (the standard's formula, independent of the harness's)."""
    c = np.asarray(srgb, dtype=np.float64) / 255.0
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def write_cube(folder: Path, pz: tuple = FACE_COLOURS["pz"]) -> None:
    """Six 16 x 16 faces of one colour each; +z is split into QUADRANTS round a 4 x 4 centre of
    ``pz``, so that a face turned or flipped shows its quadrants elsewhere."""
    for name in NAMES:
        pixels = np.empty((16, 16, 3), np.uint8)
        pixels[:] = FACE_COLOURS[name]
        if name == "pz":
            pixels[:8, :8], pixels[:8, 8:] = QUADRANTS["top-left"], QUADRANTS["top-right"]
            pixels[8:, :8], pixels[8:, 8:] = QUADRANTS["bottom-left"], QUADRANTS["bottom-right"]
            pixels[6:10, 6:10] = pz
        Image.fromarray(pixels).save(folder / f"{name}.png")


def cube_scene(folder: Path) -> Path:
    """A scene in ``folder`` whose [environment] names faces/<face>.png by relative paths."""
    faces = folder / "faces"
    faces.mkdir()
    write_cube(faces)
    path = folder / "cube.toml"
    listing = ", ".join(f'"faces/{name}.png"' for name in NAMES)
    path.write_text(VIEW + f"\n[environment]\ncube = [{listing}]\n")
    return path


#: A 32 x 16 equirect: the top quarter (up) and bottom quarter (down) one colour each, the band
#: between four colours by longitude: u = 1/2 + atan2(x, -z) / 2 pi puts -z at the centre column,
#: +x three quarters across, -x a quarter across and +z at both side edges.
EQUIRECT = {"+z": (128, 30, 30), "-x": (30, 128, 30), "-z": (30, 30, 128), "+x": (128, 128, 30),
            "up": (30, 128, 128), "down": (128, 30, 128)}


def equirect_scene(folder: Path) -> Path:
    pixels = np.empty((16, 32, 3), np.uint8)
    for name, columns in (("+z", np.r_[0:4, 28:32]), ("-x", np.r_[4:12]), ("-z", np.r_[12:20]), ("+x", np.r_[20:28])):
        pixels[4:12, columns] = EQUIRECT[name]
    pixels[:4], pixels[12:] = EQUIRECT["up"], EQUIRECT["down"]
    (folder / "maps").mkdir()
    Image.fromarray(pixels).save(folder / "maps" / "hall.png")
    path = folder / "equirect.toml"
    path.write_text(VIEW + '\n[environment]\nequirect = "maps/hall.png"\n')
    return path


# Pixels (row, column) of the 33 x 33 mirror sphere and the direction each one reflects.
CENTRE = (16, 16)  # straight back along +z
SIDES = {"px": (16, 27), "nx": (16, 5), "py": (5, 16), "ny": (27, 16)}  # 0.75 of the radius out
# Inside the +z face, up and to the right on screen is up (+y, the image's top rows) and +x
# (sc = +rx: the image's right columns).
QUADRANT_PIXELS = {"top-left": (12, 11), "top-right": (12, 21), "bottom-left": (20, 11), "bottom-right": (20, 21)}


def test_a_mirror_shows_each_cube_face_where_gl_puts_it(tmp_path, renderer):
    image = renderer.render(SPHERE, cube_scene(tmp_path), shading="mirror")
    assert image.dtype == np.float32
    centre = image[CENTRE]
    assert centre[3] == 1.0
    # sRGB decoding: the texel's 128 is linear 0.2158605, to float32's rounding.
    assert abs(float(centre[0]) - SRGB_128) < 1e-7
    np.testing.assert_allclose(centre[:3], linear(FACE_COLOURS["pz"]), rtol=0, atol=1e-7)
    for name, pixel in SIDES.items():
        np.testing.assert_allclose(image[pixel][:3], linear(FACE_COLOURS[name]), rtol=0, atol=1e-7, err_msg=name)
    for quadrant, pixel in QUADRANT_PIXELS.items():
        np.testing.assert_allclose(image[pixel][:3], linear(QUADRANTS[quadrant]), rtol=0, atol=1e-7, err_msg=quadrant)


def test_a_mirror_reads_an_equirect_by_longitude_and_latitude(tmp_path, renderer):
    image = renderer.render(SPHERE, equirect_scene(tmp_path), shading="mirror")
    # The face +z is resampled from the map's side edges (longitude wraps there): still exact in
    # the middle of a band of one colour.
    want = {CENTRE: "+z", SIDES["px"]: "+x", SIDES["nx"]: "-x", SIDES["py"]: "up", SIDES["ny"]: "down"}
    for pixel, name in want.items():
        np.testing.assert_allclose(image[pixel][:3], linear(EQUIRECT[name]), rtol=0, atol=1e-7, err_msg=name)
    # The default size: a quarter of the image's width.
    assert cube_map(load_scene(tmp_path / "equirect.toml").environment).size == 8


@pytest.mark.parametrize("visibility", ["gpu", "raycast"])
@pytest.mark.parametrize("kind", ["cube", "equirect"])
def test_check_passes_on_image_environments(tmp_path, capsys, monkeypatch, kind, visibility):
    scene = cube_scene(tmp_path) if kind == "cube" else equirect_scene(tmp_path)
    # Run from elsewhere: the image paths are the scene file's, not the working folder's.
    monkeypatch.chdir(MODELS)
    code = main(["check", str(SPHERE), "--scene", str(scene), "--shading", "mirror,glass,dispersion",
                 "--visibility", visibility])
    out = capsys.readouterr().out
    assert code == 0, out
    assert [line.split()[0] for line in out.splitlines() if line.split()[-1:] == ["pass"]] == ["mirror", "glass", "dispersion"]


def test_the_oracle_decodes_and_orients_faces_as_gl_does(tmp_path, renderer):
    scene = load_scene(cube_scene(tmp_path))
    loaded, frame = renderer.resolve(SPHERE, scene)
    (result,) = run_check(renderer, loaded, frame, ["mirror"], None, "gpu", CheckGates(1e-3, 1e-3, 1e-3), images=True)
    assert result.passed
    assert abs(result.oracle[CENTRE][0] - SRGB_128) < 1e-7
    for quadrant, pixel in QUADRANT_PIXELS.items():
        np.testing.assert_allclose(result.oracle[pixel][:3], linear(QUADRANTS[quadrant]), rtol=0, atol=1e-12)


def test_an_edited_face_is_read_again(tmp_path, renderer):
    """cube_map keeps a built environment while its files' stamps hold: an edit, in place or by
    renaming a new file over the old one, is seen by the next render."""
    scene = cube_scene(tmp_path)
    first = renderer.render(SPHERE, scene, shading="mirror")
    np.testing.assert_allclose(first[CENTRE][:3], linear(FACE_COLOURS["pz"]), rtol=0, atol=1e-7)
    write_cube(tmp_path / "faces", pz=(10, 220, 90))  # in place, the same size of file
    second = renderer.render(SPHERE, scene, shading="mirror")
    np.testing.assert_allclose(second[CENTRE][:3], linear((10, 220, 90)), rtol=0, atol=1e-7)
    # A new file renamed over the old keeping the old time (as cp -p, rsync or unzip do): a new inode.
    staged = tmp_path / "staged"
    staged.mkdir()
    write_cube(staged, pz=(90, 10, 220))
    before = (tmp_path / "faces" / "pz.png").stat()
    os.utime(staged / "pz.png", ns=(before.st_atime_ns, before.st_mtime_ns))
    os.replace(staged / "pz.png", tmp_path / "faces" / "pz.png")
    third = renderer.render(SPHERE, scene, shading="mirror")
    np.testing.assert_allclose(third[CENTRE][:3], linear((90, 10, 220)), rtol=0, atol=1e-7)
