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
