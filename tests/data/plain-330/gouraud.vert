#version 330 core
// phongpack gouraud vertex shader, self-contained (330 core).
// Generated from glsl/gouraud.vert by `make dist`; edit the sources, not this file.
// Interface: docs/shaders.md. Raise MAX_LIGHTS by editing its #define below.
// gouraud.vert: Gouraud shading; the equation runs per vertex and the colour is interpolated.
#define PP_SPECULAR_BLINN 1
// begin chunks/transform.glsl
// transform.glsl: vertex attributes and the model/view/projection uniforms shared by both vertex stages.

layout(location = 0) in vec3 a_position;  // object-space position
layout(location = 1) in vec3 a_normal;    // object-space vertex normal (any length)

uniform mat4 u_model;          // object -> world
uniform mat4 u_view;           // world -> eye: look-at(e, target, up)
uniform mat4 u_projection;     // eye -> clip: the OpenGL perspective matrix
uniform mat3 u_normal_matrix;  // inverse-transpose of u_model's upper 3x3: object normals -> world

// World-space position of the current vertex.
vec4 pp_world_position() {
    return u_model * vec4(a_position, 1.0);
}

// Clip-space position of a world-space point.
vec4 pp_clip_position(vec4 world) {
    return u_projection * (u_view * world);
}
// end chunks/transform.glsl
// begin chunks/lighting.glsl
// lighting.glsl: the lighting equation (docs/equation.md), written once.
// Included by the stage that shades: gouraud.vert (per vertex) and phong.frag (per fragment).
// Every constant and branch here has a float64 twin in harness/phongpack/reference/oracle.py; keep them in sync.

// Capacity of the light arrays; the live count is u_light_count. Keep in sync with
// phongpack.model.variants.DEFAULT_MAX_LIGHTS. The harness overrides this line, never inserts one.
#ifndef MAX_LIGHTS
#define MAX_LIGHTS 16
#endif

// 1: Blinn highlight (half vector); 0: Phong highlight (reflection vector).
#ifndef PP_SPECULAR_BLINN
#define PP_SPECULAR_BLINN 1
#endif

// begin common.glsl
// common.glsl: the numerical-policy threshold and the safe normalisation both stages use.
// Twins in harness/phongpack/reference/oracle.py (EPS, safe_normalize); keep them in sync.

// Below this a length counts as zero (the numerical policy, docs/equation.md).
const float PP_EPS = 1e-6;

// v / |v|, or the zero vector when |v| < PP_EPS (degenerate normals shade as n = 0).
vec3 pp_safe_normalize(vec3 v) {
    float len = length(v);
    return len < PP_EPS ? vec3(0.0) : v / len;
}
// end common.glsl

uniform vec3 u_eye;                 // e: camera position, world space

uniform vec3 u_material_ambient;    // m_amb
uniform vec3 u_material_diffuse;    // m_diff
uniform vec3 u_material_specular;   // m_spec
uniform float u_material_shininess; // m_shi
uniform vec3 u_material_emission;   // m_emi

uniform int u_light_count;                      // N: lights in use, 0..MAX_LIGHTS
uniform vec3 u_light_position[MAX_LIGHTS];      // s_pos_i, world space
uniform vec3 u_light_ambient[MAX_LIGHTS];       // s_amb_i
uniform vec3 u_light_diffuse[MAX_LIGHTS];       // s_diff_i
uniform vec3 u_light_specular[MAX_LIGHTS];      // s_spec_i
uniform vec3 u_light_attenuation[MAX_LIGHTS];   // (s_c_i, s_l_i, s_q_i)

// base^e for base >= 0: e = 0 gives 1 and base = 0 gives 0, never pow(0, 0) (undefined in GLSL).
float pp_pow(float base, float e) {
    if (e == 0.0) return 1.0;
    return base > 0.0 ? pow(base, e) : 0.0;
}

// Distance attenuation 1 / (s_c + s_l r + s_q r^2), the denominator floored at PP_EPS.
float pp_attenuation(vec3 k, float r) {
    return 1.0 / max(k.x + k.y * r + k.z * r * r, PP_EPS);
}

// Phong highlight max(r.v, 0)^shi with the reflection vector r = 2(n.l)n - l.
float pp_specular_phong(vec3 n, vec3 l, vec3 v, float shininess) {
    vec3 refl = 2.0 * dot(n, l) * n - l;
    return pp_pow(max(dot(refl, v), 0.0), shininess);
}

// Blinn highlight max(n.h, 0)^shi with h = (l + v)/|l + v|; 0 when |l + v| < PP_EPS.
float pp_specular_blinn(vec3 n, vec3 l, vec3 v, float shininess) {
    vec3 hv = l + v;
    float len = length(hv);
    if (len < PP_EPS) return 0.0;
    return pp_pow(max(dot(n, hv / len), 0.0), shininess);
}

// The highlight term spec_i of the variant chosen by PP_SPECULAR_BLINN.
float pp_specular(vec3 n, vec3 l, vec3 v, float shininess) {
#if PP_SPECULAR_BLINN
    return pp_specular_blinn(n, l, v, shininess);
#else
    return pp_specular_phong(n, l, v, shininess);
#endif
}

// Unclamped linear colour i at world point p with normal n_in (renormalised here), seen from u_eye.
vec3 pp_shade(vec3 p, vec3 n_in) {
    vec3 n = pp_safe_normalize(n_in);
    vec3 v = pp_safe_normalize(u_eye - p);
    vec3 color = u_material_emission;
    for (int i = 0; i < MAX_LIGHTS; ++i) {
        if (i >= u_light_count) break;
        vec3 to_light = u_light_position[i] - p;
        float r = length(to_light);
        vec3 l = r < PP_EPS ? n : to_light / r;       // light on the surface: l = n
        float ndotl = dot(n, l);
        float f = ndotl > 0.0 ? 1.0 : 0.0;           // no highlight on a side turned away
        float spec = f * pp_specular(n, l, v, u_material_shininess);
        vec3 direct = max(ndotl, 0.0) * u_material_diffuse * u_light_diffuse[i]
                    + spec * u_material_specular * u_light_specular[i];
        // The per-light ambient stands outside the attenuation fraction.
        color += u_material_ambient * u_light_ambient[i]
               + direct * pp_attenuation(u_light_attenuation[i], r);
    }
    return color;
}
// end chunks/lighting.glsl

out vec3 v_color;  // lit colour of this vertex, unclamped linear RGB

// Lights the vertex in world space and projects it.
void main() {
    vec4 world = pp_world_position();
    v_color = pp_shade(world.xyz, pp_safe_normalize(u_normal_matrix * a_normal));
    gl_Position = pp_clip_position(world);
}
