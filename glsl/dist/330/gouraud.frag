#version 330 core
// phongpack gouraud fragment shader, self-contained (330 core).
// Generated from glsl/gouraud.frag by `make dist`; edit the sources, not this file.
// Interface: docs/shaders.md. Raise MAX_LIGHTS by editing its #define below;
// turn a surface option on by uncommenting its #define PP_... 1 line below (in both files).
// gouraud.frag: writes the colour interpolated from the vertices; with a map on, the maps
// multiply the interpolated sums here: m_emi*T_e + T_d*ambient_diffuse + T_s*specular.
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
// begin chunks/maps.glsl
// maps.glsl: the texture maps of the surface options, for the fragment stages (docs/shaders.md).
// Each sampler exists only under its option; the application binds the texture units below by
// setting the sampler uniforms. Textures should be sRGB-format so texture() returns linear colour.

#if PP_ANY_MAP
in vec2 v_texcoord;                // a_texcoord, interpolated (OpenGL convention: v = 0 at the image bottom)
#endif
#if PP_DIFFUSE_MAP
uniform sampler2D u_diffuse_map;   // T_d, texture unit 0: multiplies m_amb and m_diff
#endif
#if PP_SPECULAR_MAP
uniform sampler2D u_specular_map;  // T_s, texture unit 1: multiplies m_spec
#endif
#if PP_EMISSION_MAP
uniform sampler2D u_emission_map;  // T_e, texture unit 2: multiplies m_emi
#endif
// end chunks/maps.glsl
// begin chunks/output.glsl
// output.glsl: the output stage (docs/equation.md, "The output stage"), applied to the lit
// colour last: c_out = encode(tone_map(clamp(e c, 0, PP_OUTPUT_MAX))), per channel.
// Twin in harness/phongpack/reference/output.py; keep them in sync.
#if PP_OUTPUT
uniform float u_exposure;  // e: the lit colour's factor, > 0

// The largest value passed on (half float's largest): the tone maps' products stay finite.
const float PP_OUTPUT_MAX = 65504.0;

// The tone map of x >= 0.
vec3 pp_tone_map(vec3 x) {
#if PP_TONE_MAP == 1
    return x / (1.0 + x);  // Reinhard
#elif PP_TONE_MAP == 2
    // ACES: Krzysztof Narkowicz's fit of the filmic curve (2016), clamped to [0, 1]
    return clamp((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14), 0.0, 1.0);
#else
    return x;  // none
#endif
}

// The framebuffer encoding of c >= 0.
vec3 pp_encode(vec3 c) {
#if PP_ENCODING == 1
    // The sRGB transfer function, for an app writing to an 8-bit framebuffer that is not sRGB
    // (an sRGB framebuffer encodes by itself): 12.92 c up to 0.0031308, 1.055 c^(1/2.4) - 0.055 above.
    return mix(12.92 * c, 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055, greaterThan(c, vec3(0.0031308)));
#else
    return c;  // linear
#endif
}

// The colour the fragment writes for the lit colour c: exposed, clamped to [0, PP_OUTPUT_MAX]
// (a value below 0 is 0), tone mapped, encoded.
vec3 pp_output(vec3 c) {
    return pp_encode(pp_tone_map(clamp(c * u_exposure, 0.0, PP_OUTPUT_MAX)));
}
#endif
// end chunks/output.glsl

#if PP_ANY_MAP
in vec3 v_ambient_diffuse;            // interpolated sums of gouraud.vert (pp_light)
in vec3 v_specular;
uniform vec3 u_material_emission;     // m_emi (the vertex stage leaves emission out)
#if PP_TWO_SIDED
in vec3 v_back_ambient_diffuse;       // the back faces' sums
in vec3 v_back_specular;
uniform vec3 u_back_material_emission;
#endif
#else
in vec3 v_color;                      // perspective-correct interpolation of the vertex colours
#if PP_TWO_SIDED
in vec3 v_back_color;                 // the back faces' colours
#endif
#endif
#if PP_OUTPUT
layout(location = 0) out vec4 o_color;  // the output stage's colour (pp_output), alpha 1
#else
layout(location = 0) out vec4 o_color;  // unclamped linear RGB, alpha 1 on the surface
#endif

// Passes the interpolated colour through (the maps applied first, when on); with two-sided
// lighting a back face takes the back colours.
void main() {
#if PP_ANY_MAP
    vec3 emission = u_material_emission;
    vec3 ambient_diffuse = v_ambient_diffuse;
    vec3 specular = v_specular;
#if PP_TWO_SIDED
    if (!gl_FrontFacing) {
        emission = u_back_material_emission;
        ambient_diffuse = v_back_ambient_diffuse;
        specular = v_back_specular;
    }
#endif
#if PP_DIFFUSE_MAP
    ambient_diffuse *= texture(u_diffuse_map, v_texcoord).rgb;
#endif
#if PP_SPECULAR_MAP
    specular *= texture(u_specular_map, v_texcoord).rgb;
#endif
#if PP_FIXED_FUNCTION
    // GL's separate specular colour: the texture modulates the primary colour, emission
    // included (pp_light put it there); the secondary is added after. GL has no emission map.
    vec3 result = ambient_diffuse + specular;
#else
#if PP_EMISSION_MAP
    emission *= texture(u_emission_map, v_texcoord).rgb;
#endif
    vec3 result = emission + ambient_diffuse + specular;
#endif
#else
    vec3 result = v_color;
#if PP_TWO_SIDED
    if (!gl_FrontFacing) result = v_back_color;
#endif
#endif
#if PP_OUTPUT
    result = pp_output(result);
#endif
    o_color = vec4(result, 1.0);
}
