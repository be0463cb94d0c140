"""The scene JSON the WebGL2 and three.js pages draw: one mesh, its camera, material and lights.

    python examples/webgl2/export_scene.py models/torus.obj -o examples/webgl2/scene.json --size 96x96
    python examples/webgl2/export_scene.py models/checker.obj --scene examples/webgl2/rich.toml -o rich.json
    python examples/webgl2/export_scene.py --program mine/blinn-phong.toml -o mine/program.json

The JSON holds the plain inputs the pages need and nothing derived from the camera, so the pages
compute look-at and perspective themselves (docs/shaders.md: right-handed, -z forward, vertical
fov in degrees, aspect = width / height)::

    {"width": W, "height": H, "background": [r, g, b],
     "positions": [x, y, z, ...], "normals": [x, y, z, ...], "indices": [i, j, k, ...],
     "model": [16 numbers, column-major],
     "camera": {"eye": [3], "target": [3], "up": [3], "fov_y": deg, "near": n, "far": f},
     "material": {"ambient": [3], "diffuse": [3], "specular": [3], "shininess": s, "emission": [3]},
     "lights": [{"position": [3], "ambient": [3], "diffuse": [3], "specular": [3],
                 "attenuation": [c, l, q], "type": 0, "direction": [3], "spot": [3]}, ...],
     "output": {"exposure": e, "tone_map": "none", "encoding": "linear"}}

and, for a primitive with texture coordinates and a diffuse map (what an export with
``--option diffuse-map`` reads), ``"texcoords": [u, v, ...]`` and ``"diffuse_map": {"width": W,
"height": H, "rgba": base64}`` (8-bit sRGB texels, RGBA, the top row first; the pages upload them
bottom row first, as the harness does). A light's ``type`` is u_light_type (0 point, 1
directional, 2 spot), ``direction`` its unit axis, ``spot`` its cone (cos outer, cos inner,
exponent); ``output`` the scene's [output] (the pages set u_exposure; the tone map and the
encoding are compiled into the export). One primitive, no vertex colours, no specular or
emission map.
"""

from __future__ import annotations

import argparse
import base64
import json
import os
import sys
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np

from phongpack import Light, PhongpackError, Scene, load_mesh, load_scene
from phongpack.model.frame import Frame, resolve_frame
from phongpack.model.meshes import LoadedMesh
from phongpack.model.scene import LIGHT_TYPE_CODES
from phongpack.model.variants import DEFAULT_MAX_LIGHTS


def _list(values: np.ndarray) -> list[float]:
    """A flat list of Python floats (float64: JSON keeps every bit, the page rounds to float32)."""
    return [float(v) for v in np.asarray(values, dtype=np.float64).reshape(-1)]


def scene_json(loaded: LoadedMesh, frame: Frame) -> dict:
    """The page's scene for ``loaded`` drawn as ``frame`` (one primitive, plain material).

    positions, normals: (V, 3) flattened; indices: (F, 3) flattened; model: the (4, 4)
    row-major matrix written column by column, as WebGL's uniformMatrix4fv takes it.
    """
    if len(loaded.primitives) != 1:
        raise PhongpackError(f"mesh: expected one primitive for the WebGL2 page; got {len(loaded.primitives)}")
    prim = loaded.primitives[0]
    if prim.colors or frame.material.specular_map or frame.material.emission_map:
        raise PhongpackError("mesh: expected no vertex colours, specular or emission maps for the WebGL2 page")
    if not np.array_equal(prim.transform, np.eye(4)):
        raise PhongpackError("mesh: expected no node transform for the WebGL2 page")
    cam, m = frame.camera, frame.material
    out = frame.output
    extra: dict = {"output": {"exposure": float(out.exposure), "tone_map": out.tone_map, "encoding": out.encoding}}
    texture = m.diffuse_map if prim.texcoords else None
    if texture is not None:
        if (texture.wrap_s, texture.wrap_t) != ("repeat", "repeat"):
            raise PhongpackError(f"mesh: the pages upload a diffuse map with GL_REPEAT; {texture.source} wraps "
                                 f"{texture.wrap_s}, {texture.wrap_t}")
        width, height = texture.size
        extra["texcoords"] = _list(loaded.texcoords)
        extra["diffuse_map"] = {"width": width, "height": height,
                                "rgba": base64.b64encode(np.ascontiguousarray(texture.pixels).tobytes()).decode()}
    return {**extra,
        "width": frame.width, "height": frame.height, "background": _list(frame.background),
        "positions": _list(loaded.positions), "normals": _list(loaded.normals),
        "indices": [int(i) for i in np.asarray(loaded.faces).reshape(-1)],
        "model": _list(frame.model.T),  # column-major
        "camera": {"eye": _list(cam.eye), "target": _list(cam.target), "up": _list(cam.up),
                   "fov_y": float(cam.fov_y), "near": float(cam.near), "far": float(cam.far)},
        "material": {"ambient": _list(m.ambient), "diffuse": _list(m.diffuse), "specular": _list(m.specular),
                     "shininess": float(m.shininess), "emission": _list(m.emission)},
        "lights": [{"position": _list(s.position), "ambient": _list(s.ambient), "diffuse": _list(s.diffuse),
                    "specular": _list(s.specular), "attenuation": _list(s.attenuation),
                    "type": LIGHT_TYPE_CODES[s.kind], "direction": _list(s.axis), "spot": _list(s.cone)}
                   for s in frame.lights],
    }


def program_json(table: Path, base_url: str) -> dict:
    """An export's program table (``phongpack export`` writes ``SHADING.toml``) as the pages
    read it (``?program=URL``): the two files' URLs (``base_url``: where the table's folder is
    served) and our names -> the app's."""
    from phongpack.model.program import read_toml

    data = read_toml(table, "program table")
    return {"vertex": f"{base_url}/{data['vertex']}", "fragment": f"{base_url}/{data['fragment']}",
            "uniforms": dict(data.get("uniforms", {})), "attributes": dict(data.get("attributes", {}))}


def with_lights(frame: Frame, count: int) -> Frame:
    """``frame`` with ``count`` lights: the first ``count`` of its rig, and past the rig's end
    more lights on a ring above the model (each 1 / count as bright), for light-count scaling."""
    rig = list(frame.lights)
    if count <= len(rig):
        return replace(frame, lights=tuple(rig[:count]))
    centre = np.asarray(frame.camera.target, dtype=np.float64)
    reach = float(np.linalg.norm(np.asarray(frame.camera.eye) - centre))
    extra = []
    for k in range(count - len(rig)):
        angle = 2.0 * np.pi * k / (count - len(rig))
        offset = reach * np.array([np.cos(angle), 0.6, np.sin(angle)])
        extra.append(Light(position=centre + offset, ambient=np.zeros(3), diffuse=np.full(3, 1.0 / count),
                           specular=np.full(3, 1.0 / count), attenuation=rig[0].attenuation.copy()))
    return replace(frame, lights=tuple(rig + extra))


def turned() -> np.ndarray:
    """(4, 4) row-major model matrix: a 30 degree turn about (1, 1, 0), a non-uniform scale and a
    shift, so that u_model and u_normal_matrix (not the model's 3x3) both matter (the tests)."""
    axis = np.array([1.0, 1.0, 0.0]) / np.sqrt(2.0)
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    angle = np.radians(30.0)
    rotation = np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * k @ k  # Rodrigues
    m = np.eye(4)
    m[:3, :3] = rotation @ np.diag([1.3, 0.8, 1.0])
    m[:3, 3] = [0.2, -0.1, 0.3]
    return m


def write_json(path: Path, data: dict) -> None:
    """Write ``data`` to ``path`` atomically (a temporary file beside it, then a rename), with the
    mode a plain ``open(path, "w")`` would give it (0o666 less the umask) or the replaced file's."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as f:
            json.dump(data, f)
        # mkstemp makes the file 0600, which a web server run as another user could not read.
        try:
            mode = path.stat().st_mode & 0o777
        except OSError:
            umask = os.umask(0)
            os.umask(umask)
            mode = 0o666 & ~umask
        os.chmod(tmp, mode)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _size(text: str) -> tuple[int, int]:
    """``WxH`` -> (W, H), each 1..4096."""
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise PhongpackError(f"--size: expected WxH, e.g. 96x96; got {text!r}") from None
    if not (0 < w <= 4096 and 0 < h <= 4096):
        raise PhongpackError(f"--size: expected sides from 1 to 4096; got {text!r}")
    return w, h


def main(argv: list[str] | None = None) -> int:
    """Export MODEL's scene (automatic camera and three-light rig, or a scene file's) to the JSON
    the pages read; or, with ``--program TABLE``, an export's program table as the JSON the
    pages' ``program=`` takes."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("model", type=Path, nargs="?")
    parser.add_argument("-o", "--output", type=Path, required=True)
    parser.add_argument("--size", default="96x96")
    parser.add_argument("--scene", type=Path, help="a phongpack scene file (lights, output, material, camera)")
    parser.add_argument("--lights", type=int, default=None, help="light count, 0 to 16 (default: the 3-light rig "
                                                                 "or the scene's lights)")
    parser.add_argument("--program", type=Path, metavar="TABLE",
                        help="write this export's program table as JSON instead (the files' URLs relative to the "
                             "output's folder)")
    parser.add_argument("--overwrite", action="store_true", help="replace an existing output file")
    args = parser.parse_args(argv)
    try:
        width, height = _size(args.size)
        if args.output.exists() and not args.overwrite:
            raise PhongpackError(f"--output {args.output}: file exists; pass --overwrite to replace it")
        if not args.output.parent.is_dir():
            raise PhongpackError(f"--output {args.output}: expected an existing folder {args.output.parent}")
        if args.program is not None:
            if args.model is not None:
                raise PhongpackError("--program: takes no MODEL (it writes the table's JSON only)")
            base = os.path.relpath(args.program.parent.resolve(), args.output.parent.resolve())
            write_json(args.output, program_json(args.program, base))
            return 0
        if args.model is None:
            raise PhongpackError("MODEL: expected a model file (or --program TABLE)")
        if args.lights is not None and not 0 <= args.lights <= DEFAULT_MAX_LIGHTS:
            raise PhongpackError(f"--lights: expected 0 to {DEFAULT_MAX_LIGHTS}; got {args.lights}")
        scene = load_scene(args.scene) if args.scene is not None else Scene()
        loaded = load_mesh(args.model)
        frame = resolve_frame(loaded, scene.with_size(width, height), DEFAULT_MAX_LIGHTS)
        count = args.lights if args.lights is not None else (len(frame.lights) if args.scene is not None else 3)
        write_json(args.output, scene_json(loaded, with_lights(frame, count)))
    except (PhongpackError, OSError) as exc:
        print(f"export_scene: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
