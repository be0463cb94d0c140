"""Closed-form images of a flat quad, worked independently of the harness's own code.

For a plane every pixel's surface point is known exactly: the camera ray through the pixel
centre meets the plane at one point, and the perspective-correct barycentrics of that point
are its 3D barycentrics in the triangle. The lighting equation (docs/equation.md) is written
out here again, per pixel, in float64.
"""

from __future__ import annotations

import numpy as np

QUAD = np.array([[-0.5, -0.5, 0.0], [0.5, -0.5, 0.0], [0.5, 0.5, 0.0], [-0.5, 0.5, 0.0]])
QUAD_FACES = ((0, 1, 2), (0, 2, 3))


def rays(eye, target, up, fov_y, width, height):
    """(H, W, 3) unit directions through the pixel centres, row 0 at the top."""
    f = np.asarray(target, float) - eye
    f /= np.linalg.norm(f)
    s = np.cross(f, up)
    s /= np.linalg.norm(s)
    u = np.cross(s, f)
    t = np.tan(np.radians(fov_y) / 2)
    x = ((np.arange(width) + 0.5) / width * 2 - 1) * t * width / height
    y = (1 - (np.arange(height) + 0.5) / height * 2) * t
    d = f + x[None, :, None] * s + y[:, None, None] * u
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


def shade(p, n, eye, material, lights, blinn):
    """The lighting equation at points p (..., 3) with unit normals n (..., 3)."""
    v = eye - p
    v /= np.linalg.norm(v, axis=-1, keepdims=True)
    out = np.broadcast_to(np.asarray(material["emission"], float), p.shape).copy()
    for light in lights:
        d = np.asarray(light["position"], float) - p
        r = np.linalg.norm(d, axis=-1, keepdims=True)
        with np.errstate(invalid="ignore", divide="ignore"):
            l = np.where(r < 1e-6, n, d / r)
        ndotl = np.sum(n * l, axis=-1, keepdims=True)
        lit = ndotl > 0
        shi = material["shininess"]
        if blinn:
            h = l + v
            hl = np.linalg.norm(h, axis=-1, keepdims=True)
            with np.errstate(invalid="ignore", divide="ignore"):
                base = np.where(hl < 1e-6, 0.0, np.sum(n * h, axis=-1, keepdims=True) / hl)
            base = np.maximum(base, 0.0)
            spec = np.where(hl < 1e-6, 0.0, 1.0 if shi == 0 else base**shi)
        else:
            refl = 2 * ndotl * n - l
            base = np.maximum(np.sum(refl * v, axis=-1, keepdims=True), 0.0)
            spec = np.ones_like(base) if shi == 0 else base**shi
        spec = np.where(lit, spec, 0.0)
        sc, sl, sq = light["attenuation"]
        att = 1.0 / np.maximum(sc + sl * r + sq * r * r, 1e-6)
        direct = np.maximum(ndotl, 0) * np.multiply(material["diffuse"], light["diffuse"]) \
            + spec * np.multiply(material["specular"], light["specular"])
        out += np.multiply(material["ambient"], light["ambient"]) + direct * att
    return out


def quad_image(camera, material, lights, width, height, shading, model=np.eye(4), background=(0, 0, 0)):
    """(H, W, 4) expected image of the unit quad (normal +z) under ``model``; also the covered mask.

    ``shading``: 'gouraud' (Blinn highlight), 'gouraud-phong', 'phong' or 'blinn-phong'.
    """
    eye = np.asarray(camera["eye"], float)
    corners = QUAD @ model[:3, :3].T + model[:3, 3]
    n = np.linalg.inv(model[:3, :3]).T @ np.array([0.0, 0.0, 1.0])
    n /= np.linalg.norm(n)
    d = rays(eye, camera["target"], camera["up"], camera["fov_y"], width, height)
    t = np.dot(corners[0] - eye, n) / (d @ n)
    p = eye + t[..., None] * d
    image = np.zeros((height, width, 4))
    image[..., :3] = background
    covered = np.zeros((height, width), bool)
    blinn = shading in ("gouraud", "blinn-phong")
    vertex_colour = shade(corners, np.tile(n, (4, 1)), eye, material, lights, blinn)
    for face in QUAD_FACES:
        a, b, c = corners[list(face)]
        # 3D barycentrics of p in triangle abc.
        v0, v1, v2 = b - a, c - a, p - a
        d00, d01, d11 = v0 @ v0, v0 @ v1, v1 @ v1
        d20, d21 = v2 @ v0, v2 @ v1
        den = d00 * d11 - d01 * d01
        wb = (d11 * d20 - d01 * d21) / den
        wc = (d00 * d21 - d01 * d20) / den
        wa = 1 - wb - wc
        inside = (wa >= 0) & (wb >= 0) & (wc >= 0) & (t > 0) & ~covered
        if shading.startswith("gouraud"):
            col = wa[..., None] * vertex_colour[face[0]] + wb[..., None] * vertex_colour[face[1]] \
                + wc[..., None] * vertex_colour[face[2]]
        else:
            col = shade(p, np.broadcast_to(n, p.shape), eye, material, lights, blinn)
        image[inside, :3] = col[inside]
        image[inside, 3] = 1.0
        covered |= inside
    return image, covered
