"""Copies of the shaders with one subtle bug each: a check that cannot fail is worth nothing.

Each mutant is (name, [(file, old text, new text), ...]); :func:`make_mutant` writes a copy of
glsl/ with the replacements applied and fails if a replacement does not apply.
"""

from __future__ import annotations

import shutil
from pathlib import Path

MUTANTS = {
    "attenuation-r-not-r2": [("chunks/lighting.glsl", "k.z * r * r", "k.z * r")],
    "specular-without-ndotl-gate": [("chunks/lighting.glsl", "float f = ndotl > 0.0 ? 1.0 : 0.0;", "float f = 1.0;")],
    "ambient-attenuated": [("chunks/lighting.glsl",
                            "result += ambient + (diffuse + highlight) * attenuation;",
                            "result += (ambient + diffuse + highlight) * attenuation;")],
    "emission-dropped": [("chunks/lighting.glsl", "vec3 result = m.emission;", "vec3 result = vec3(0.0);")],
    "blinn-h-not-normalised": [("chunks/lighting.glsl", "dot(n, hv / len)", "dot(n, hv)")],
    "normal-matrix-left-out": [("gouraud.vert", "u_normal_matrix * a_normal", "a_normal"),
                               ("phong.vert", "u_normal_matrix * a_normal", "a_normal")],
    "output-scaled-1.003": [("gouraud.frag", "vec4(result, 1.0)", "vec4(1.003 * result, 1.0)"),
                            ("phong.frag", "vec4(result, 1.0)", "vec4(1.003 * result, 1.0)")],
    # Below the over-tolerance share's reach: every pixel off by 0.1% of its value.
    "output-brightened-0.1pct": [("gouraud.frag", "o_color = vec4(result, 1.0);",
                                  "o_color = vec4(result, 1.0);\n    o_color.rgb *= 1.001;"),
                                 ("phong.frag", "o_color = vec4(result, 1.0);",
                                  "o_color = vec4(result, 1.0);\n    o_color.rgb *= 1.001;")],
    # A few grazing pixels only (about 0.01% of an image): the surface shows just its emission
    # where the view is within 0.6 degrees of tangent.
    "emission-where-nv-below-0.01": [("phong.frag", "vec3 result = pp_shade(v_world_position, v_world_normal, pp_surface_material());",
                                      "vec3 n_m = pp_safe_normalize(v_world_normal);\n"
                                      "    vec3 v_m = pp_safe_normalize(u_eye - v_world_position);\n"
                                      "    vec3 result = dot(n_m, v_m) < 0.01 ? u_material_emission\n"
                                      "                 : pp_shade(v_world_position, v_world_normal, pp_surface_material());")],
}

#: The environment optics (chunks/environment.glsl, phong.frag's reflection), one rule broken each.
#: Kept apart from MUTANTS: the lit variants without reflection do not read these lines.
OPTICS_MUTANTS = {
    "eta-not-inverted-on-front-faces": [("chunks/environment.glsl", "float eta = gl_FrontFacing ? 1.0 / ior : ior;",
                                         "float eta = ior;")],
    "fresnel-schlick": [("chunks/environment.glsl",
                         "    float rs = (eta * cos_i - cos_t) / max(eta * cos_i + cos_t, PP_EPS);\n"
                         "    float rp = (eta * cos_t - cos_i) / max(eta * cos_t + cos_i, PP_EPS);\n"
                         "    return 0.5 * (rs * rs + rp * rp);",
                         "    float r0 = (1.0 - eta) / (1.0 + eta);\n"
                         "    r0 *= r0;\n"
                         "    float c = 1.0 - (eta <= 1.0 ? cos_i : cos_t);\n"
                         "    return r0 + (1.0 - r0) * c * c * c * c * c;")],
    "back-face-normal-not-flipped": [("chunks/environment.glsl", "return gl_FrontFacing ? n : -n;", "return n;")],
    "mirror-reflects-v": [("chunks/environment.glsl", "return pp_environment(reflect(-v, n));",
                           "return pp_environment(reflect(v, n));")],
    "dispersion-red-blue-swapped": [("chunks/environment.glsl",
                                     "pp_glass_with(n, v, ior.r, reflected).r, pp_glass_with(n, v, ior.g, reflected).g,\n"
                                     "                pp_glass_with(n, v, ior.b, reflected).b",
                                     "pp_glass_with(n, v, ior.b, reflected).r, pp_glass_with(n, v, ior.g, reflected).g,\n"
                                     "                pp_glass_with(n, v, ior.r, reflected).b")],
    "fresnel-mix-reversed": [("chunks/environment.glsl", "mix(pp_environment(t), reflected, fresnel)",
                              "mix(reflected, pp_environment(t), fresnel)")],
    "reflectivity-mix-reversed": [("phong.frag", "lit * (1.0 - rho) + pp_mirror(n, v) * rho",
                                   "pp_mirror(n, v) * (1.0 - rho) + lit * rho")],
}

#: Light types, the fixed-function model and two-sided lighting, one rule broken each (the
#: programs read these lines only with PP_LIGHT_TYPES, PP_FIXED_FUNCTION or PP_TWO_SIDED on).
LIGHT_MUTANTS = {
    "directional-light-reversed": [("chunks/lighting.glsl", "l = -u_light_direction[i];", "l = u_light_direction[i];")],
    "spot-exponent-ignored": [("chunks/lighting.glsl", "float s = pp_pow(max(d, 0.0), cone.z);", "float s = 1.0;")],
    "spot-smoothstep-dropped": [("chunks/lighting.glsl", "return d < cone.y ? s * smoothstep(cone.x, cone.y, d) : s;",
                                 "return s;")],
    "fixed-function-ambient-not-attenuated": [("chunks/lighting.glsl",
                                               "result += (ambient + diffuse + highlight) * attenuation;",
                                               "result += ambient + (diffuse + highlight) * attenuation;")],
    "fixed-function-unclamped": [("chunks/lighting.glsl", "    result = clamp(result, 0.0, 1.0);\n", "")],
    "fixed-function-viewer-w-ignored": [("chunks/lighting.glsl",
                                            "return u_viewer.w != 0.0 ? pp_safe_normalize(u_viewer.xyz - p) : u_viewer.xyz;",
                                            "return pp_safe_normalize(u_viewer.xyz - p);")],
    "two-sided-back-material-ignored": [("phong.frag", "gl_FrontFacing ? pp_material() : pp_back_material();",
                                         "pp_material();"),
                                        ("gouraud.vert", "pp_shade(world.xyz, -n_world, back);",
                                         "pp_shade(world.xyz, -n_world, m);")],
}


#: The output stage (chunks/output.glsl, read only with PP_OUTPUT on), each off by about 0.3%
#: somewhere in its range, or by a typo (the sRGB exponent, the knee). A bug below the check's
#: absolute gates is out of its reach: the knee's slope 12.89 for 12.92 moves no value by more
#: than 1e-4 (measured: it passes).
OUTPUT_MUTANTS = {
    "exposure-0.3pct": [("chunks/output.glsl", "clamp(c * u_exposure, 0.0, PP_OUTPUT_MAX)",
                         "clamp(c * u_exposure * 1.003, 0.0, PP_OUTPUT_MAX)")],
    "reinhard-denominator-0.3pct": [("chunks/output.glsl", "return x / (1.0 + x);", "return x / (1.003 + x);")],
    "aces-constant-0.3pct": [("chunks/output.glsl", "(x * (2.43 * x + 0.59) + 0.14)", "(x * (2.43 * x + 0.59) + 0.1404)")],
    "srgb-exponent-2.2": [("chunks/output.glsl", "pow(c, vec3(1.0 / 2.4))", "pow(c, vec3(1.0 / 2.2))")],
    # The knee a decimal place off (0.031308): a dim picture's darker half takes the line.
    "srgb-knee-at-0.031308": [("chunks/output.glsl", "greaterThan(c, vec3(0.0031308))", "greaterThan(c, vec3(0.031308))")],
}


def make_mutant(source: Path, target: Path, name: str) -> Path:
    """Copy ``source`` (a glsl folder) to ``target`` and apply mutant ``name`` (of MUTANTS,
    OPTICS_MUTANTS, LIGHT_MUTANTS or OUTPUT_MUTANTS)."""
    shutil.copytree(source, target)
    for rel, old, new in {**MUTANTS, **OPTICS_MUTANTS, **LIGHT_MUTANTS, **OUTPUT_MUTANTS}[name]:
        path = target / rel
        text = path.read_text()
        if text.count(old) != 1:
            raise AssertionError(f"mutant {name}: {old!r} occurs {text.count(old)} times in {rel}")
        path.write_text(text.replace(old, new))
    return target
