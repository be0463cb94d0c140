#version 330 core
// phongpack blinn-phong vertex shader, self-contained (330 core).
// Generated from glsl/phong.vert by `make dist`; edit the sources, not this file.
// Interface: docs/shaders.md. Raise MAX_LIGHTS by editing its #define below;
// turn a surface option on by uncommenting its #define PP_... 1 line below (in both files).
// phong.vert: per-fragment shading (Phong and Blinn-Phong); passes world position and normal on.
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

#if PP_VERTEX_COLOR
layout(location = 3) in vec3 a_color;     // C: linear RGB, multiplies m_amb and m_diff
out vec3 v_vertex_color;
#endif
#if PP_ANY_MAP
layout(location = 2) in vec2 a_texcoord;  // where the maps are sampled (v = 0 at the image bottom)
out vec2 v_texcoord;
#endif
out vec3 v_world_position;  // p, interpolated
out vec3 v_world_normal;    // unit world normal at the vertex, interpolated (renormalised later)

// Transforms the vertex and its normal to world space and projects it.
void main() {
    vec4 world = pp_world_position();
    v_world_position = world.xyz;
    v_world_normal = pp_safe_normalize(u_normal_matrix * a_normal);
#if PP_VERTEX_COLOR
    v_vertex_color = a_color;
#endif
#if PP_ANY_MAP
    v_texcoord = a_texcoord;
#endif
    gl_Position = pp_clip_position(world);
}
