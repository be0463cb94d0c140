#version 300 es
precision highp float;
precision highp int;
precision highp sampler2D;
precision highp samplerCube;
// phongpack dispersion fragment shader, self-contained (300 es).
// Generated from glsl/environment.frag by `make dist`; edit the sources, not this file.
// Interface: docs/shaders.md. Reads the environment cube map u_environment (no lights);
// bind it as docs/shaders.md's conventions say (linear texels, seamless filtering).
// environment.frag: the environment variants; PP_OPTICS picks mirror (1), glass (2) or dispersion (3).
// Drawn with phong.vert. Reads no light: the colour is what the surface shows of the environment.
#define PP_OPTICS 3
// begin chunks/common.glsl
// common.glsl: the surface options, the numerical-policy threshold and the safe normalisation.
// Included by every stage. Twins in harness/phongpack/reference/oracle.py (EPS, safe_normalize)
// and phongpack.model.variants (OPTION_DEFINES); keep them in sync.

// Opt-in surface options (docs/shaders.md), each 0 (off) unless turned on: uncomment its line
// below in both files of a program, or put `#define PP_X 1` right after the #version line.
// With every option off a program reads exactly the plain attributes and uniforms.
// #define PP_VERTEX_COLOR 1  // a_color (location 3) multiplies m_amb and m_diff
#ifndef PP_VERTEX_COLOR
#define PP_VERTEX_COLOR 0
#endif
// #define PP_DIFFUSE_MAP 1  // u_diffuse_map (unit 0) at a_texcoord multiplies m_amb and m_diff
#ifndef PP_DIFFUSE_MAP
#define PP_DIFFUSE_MAP 0
#endif
// #define PP_SPECULAR_MAP 1  // u_specular_map (unit 1) at a_texcoord multiplies m_spec
#ifndef PP_SPECULAR_MAP
#define PP_SPECULAR_MAP 0
#endif
// #define PP_EMISSION_MAP 1  // u_emission_map (unit 2) at a_texcoord multiplies m_emi
#ifndef PP_EMISSION_MAP
#define PP_EMISSION_MAP 0
#endif

// #define PP_REFLECTION 1  // phong.frag: mix u_material_reflectivity of the mirror (u_environment, unit 3)
#ifndef PP_REFLECTION
#define PP_REFLECTION 0
#endif

// Lighting options (docs/shaders.md): which lights and which equation. Off, every light is a
// point light lit by the pack's own equation (docs/equation.md), one-sided.
// #define PP_LIGHT_TYPES 1  // u_light_type, u_light_direction, u_light_spot: directional and spot lights
#ifndef PP_LIGHT_TYPES
#define PP_LIGHT_TYPES 0
#endif
// #define PP_FIXED_FUNCTION 1  // OpenGL 1.x's glLight equation: u_light_model_ambient, u_viewer, clamped colour
#ifndef PP_FIXED_FUNCTION
#define PP_FIXED_FUNCTION 0
#endif
// #define PP_TWO_SIDED 1  // back faces lit with the flipped normal and u_back_material_*
#ifndef PP_TWO_SIDED
#define PP_TWO_SIDED 0
#endif

// The output stage (docs/equation.md): what the app does to the lit colour before writing it.
// Off, the fragment writes the lit colour itself (unclamped linear RGB).
// #define PP_OUTPUT 1  // u_exposure, then the tone map and the encoding below (fragment stage)
#ifndef PP_OUTPUT
#define PP_OUTPUT 0
#endif
// #define PP_TONE_MAP 1  // with PP_OUTPUT: 0 none, 1 Reinhard, 2 ACES (Narkowicz's fit)
#ifndef PP_TONE_MAP
#define PP_TONE_MAP 0
#endif
// #define PP_ENCODING 1  // with PP_OUTPUT: 0 linear, 1 the sRGB transfer function
#ifndef PP_ENCODING
#define PP_ENCODING 0
#endif

// 1 when any map is sampled: the program then reads a_texcoord (location 2).
#define PP_ANY_MAP (PP_DIFFUSE_MAP || PP_SPECULAR_MAP || PP_EMISSION_MAP)

// Below this a length counts as zero (the numerical policy, docs/equation.md).
const float PP_EPS = 1e-6;

// v / |v|, or the zero vector when |v| < PP_EPS (degenerate normals shade as n = 0).
vec3 pp_safe_normalize(vec3 v) {
    float len = length(v);
    return len < PP_EPS ? vec3(0.0) : v / len;
}
// end chunks/common.glsl
// begin chunks/environment.glsl
// environment.glsl: mirror and glass optics against an environment cube map (docs/equation.md).
// For the fragment stages that see the environment: environment.frag (the mirror, glass and
// dispersion variants) and phong.frag with PP_REFLECTION on. The float64 twins are
// harness/phongpack/reference/environment.py (optics, cube sampling) and oracle.py (the variants).
// One bounce: a reflected or refracted ray goes straight to the environment, never through the
// object again.

uniform samplerCube u_environment;     // E: linear RGB, texture unit 3, GL_LINEAR, seamless filtering
uniform vec3 u_material_ior;           // eta_r, eta_g, eta_b: the index of refraction per channel
uniform float u_material_reflectivity; // rho: the share of mirror reflection (phong.frag)

// The environment seen along d (any length, not zero).
vec3 pp_environment(vec3 d) {
    return texture(u_environment, d).rgb;
}

// The normal on the viewer's side: n on a front face, -n on a back face (seen from inside).
vec3 pp_facing_normal(vec3 n) {
    return gl_FrontFacing ? n : -n;
}

// Mirror: the environment along r = reflect(-v, n), unit normal n on the viewer's side, unit v.
vec3 pp_mirror(vec3 n, vec3 v) {
    return pp_environment(reflect(-v, n));
}

// The exact reflectance of unpolarised light at a dielectric boundary, (Rs + Rp) / 2, from the
// cosines of the incidence and transmission angles and eta = n1 / n2. Each denominator is
// floored at PP_EPS (both cosines 0 happens only at eta = 1, grazing: there F = 0).
float pp_fresnel(float cos_i, float cos_t, float eta) {
    float rs = (eta * cos_i - cos_t) / max(eta * cos_i + cos_t, PP_EPS);
    float rp = (eta * cos_t - cos_i) / max(eta * cos_t + cos_i, PP_EPS);
    return 0.5 * (rs * rs + rp * rp);
}

// Glass of index ior: a front face is entered from air (n1 = 1, n2 = ior), a back face left
// (n1 = ior, n2 = 1). The refracted ray t = refract(-v, n, n1 / n2) (Snell's law) and the
// reflected ray r = reflect(-v, n) are mixed by the exact Fresnel reflectance F:
// (1 - F) E(t) + F E(r). Past the critical angle refract gives 0 (total internal reflection) and
// the colour is E(r). n: unit normal as interpolated (turned to the viewer here), v: unit view
// vector, reflected: E(r) (pp_mirror with the turned normal; no index is in it, so the channels
// of dispersion share one lookup of it).
vec3 pp_glass_with(vec3 n, vec3 v, float ior, vec3 reflected) {
    vec3 nf = pp_facing_normal(n);
    float eta = gl_FrontFacing ? 1.0 / ior : ior;
    vec3 t = refract(-v, nf, eta);
    if (t == vec3(0.0)) return reflected;
    float fresnel = pp_fresnel(max(dot(nf, v), 0.0), max(-dot(nf, t), 0.0), eta);
    return mix(pp_environment(t), reflected, fresnel);
}

// Glass of index ior (pp_glass_with, the reflected ray looked up here).
vec3 pp_glass(vec3 n, vec3 v, float ior) {
    return pp_glass_with(n, v, ior, pp_mirror(pp_facing_normal(n), v));
}

// Dispersion: glass with its own index per colour channel, each channel taken from its own
// refracted ray; the reflected ray is the same for all three.
vec3 pp_dispersion(vec3 n, vec3 v, vec3 ior) {
    vec3 reflected = pp_mirror(pp_facing_normal(n), v);
    return vec3(pp_glass_with(n, v, ior.r, reflected).r, pp_glass_with(n, v, ior.g, reflected).g,
                pp_glass_with(n, v, ior.b, reflected).b);
}
// end chunks/environment.glsl

uniform vec3 u_eye;                     // e: camera position, world space
in vec3 v_world_position;               // p
in vec3 v_world_normal;                 // interpolated normal, renormalised here
layout(location = 0) out vec4 o_color;  // unclamped linear RGB, alpha 1 on the surface

void main() {
    vec3 n = pp_safe_normalize(v_world_normal);
    vec3 v = pp_safe_normalize(u_eye - v_world_position);
#if PP_OPTICS == 1
    vec3 result = pp_mirror(pp_facing_normal(n), v);
#elif PP_OPTICS == 2
    vec3 result = pp_glass(n, v, u_material_ior.g);  // one index for every channel: green's
#else
    vec3 result = pp_dispersion(n, v, u_material_ior);
#endif
    o_color = vec4(result, 1.0);
}
