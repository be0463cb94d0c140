#version 300 es
precision highp float;
precision highp int;
precision highp sampler2D;
precision highp samplerCube;
// phongpack gouraud vertex shader, self-contained (300 es).
// Generated from glsl/gouraud.vert by `make dist`; edit the sources, not this file.
// Interface: docs/shaders.md. Raise MAX_LIGHTS by editing its #define below;
// turn a surface option on by uncommenting its #define PP_... 1 line below (in both files).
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
// Included by the stage that shades: gouraud.vert (per vertex) and phong.frag (per fragment),
// which build the material (pp_material, then the surface options) and call pp_shade or pp_light.
// Every constant and branch here has a float64 twin in harness/phongpack/reference/oracle.py; keep them in sync.

// Capacity of the light arrays; the live count is u_light_count. Keep in sync with
// phongpack.model.variants.DEFAULT_MAX_LIGHTS. The harness overrides this line, never inserts one.
#ifndef MAX_LIGHTS
#define MAX_LIGHTS 16
#endif

// 1: the light data as the uniform block PPLights; 0: as uniform arrays. A layout, not a
// shading option: phongpack export --lights ubo sets it.
#ifndef PP_LIGHTS_UBO
#define PP_LIGHTS_UBO 0
#endif

// 1: Blinn highlight (half vector); 0: Phong highlight (reflection vector).
#ifndef PP_SPECULAR_BLINN
#define PP_SPECULAR_BLINN 1
#endif

// begin common.glsl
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
// end common.glsl
// begin material.glsl
// material.glsl: the material uniforms and the material the equation is given (docs/equation.md).
// Included by lighting.glsl; the stages apply the colour-material options to what pp_material returns.

uniform vec3 u_material_ambient;    // m_amb
uniform vec3 u_material_diffuse;    // m_diff
uniform vec3 u_material_specular;   // m_spec
uniform float u_material_shininess; // m_shi
uniform vec3 u_material_emission;   // m_emi
#if PP_TWO_SIDED
uniform vec3 u_back_material_ambient;    // the back faces' m_amb (two-sided lighting)
uniform vec3 u_back_material_diffuse;    // the back faces' m_diff
uniform vec3 u_back_material_specular;   // the back faces' m_spec
uniform float u_back_material_shininess; // the back faces' m_shi
uniform vec3 u_back_material_emission;   // the back faces' m_emi
#endif

// The material terms of the equation at one point (with PP_VERTEX_COLOR or a map option on, after
// the vertex colour and the maps).
struct PPMaterial {
    vec3 ambient;     // m_amb
    vec3 diffuse;     // m_diff
    vec3 specular;    // m_spec
    float shininess;  // m_shi
    vec3 emission;    // m_emi
};

// The uniform material, as set by the application.
PPMaterial pp_material() {
    return PPMaterial(u_material_ambient, u_material_diffuse, u_material_specular, u_material_shininess,
                      u_material_emission);
}

#if PP_TWO_SIDED
// The back faces' uniform material (GL_BACK of glMaterial).
PPMaterial pp_back_material() {
    return PPMaterial(u_back_material_ambient, u_back_material_diffuse, u_back_material_specular,
                      u_back_material_shininess, u_back_material_emission);
}
#endif

// Colour material (GL_AMBIENT_AND_DIFFUSE): c multiplies m_amb and m_diff, nothing else.
PPMaterial pp_color_material(PPMaterial m, vec3 c) {
    m.ambient *= c;
    m.diffuse *= c;
    return m;
}
// end material.glsl

uniform vec3 u_eye;                 // e: camera position, world space

#if PP_LIGHTS_UBO
// The lights as one std140 uniform block (docs/shaders.md, "The light block"): the app fills
// one buffer and binds it at binding point 0 with glUniformBlockBinding (GLSL 3.30 and ES 3.00
// have no binding= qualifier). The members keep the arrays' names, so the code below reads them
// as it reads the arrays; the count comes first and the light-type arrays last, so a buffer
// filled for a program with light types also serves one without.
layout(std140) uniform PPLights {
    int u_light_count;                      // N: lights in use, 0..MAX_LIGHTS
    vec3 u_light_position[MAX_LIGHTS];      // s_pos_i, world space
    vec3 u_light_ambient[MAX_LIGHTS];       // s_amb_i
    vec3 u_light_diffuse[MAX_LIGHTS];       // s_diff_i
    vec3 u_light_specular[MAX_LIGHTS];      // s_spec_i
    vec3 u_light_attenuation[MAX_LIGHTS];   // (s_c_i, s_l_i, s_q_i)
#if PP_LIGHT_TYPES
    int u_light_type[MAX_LIGHTS];           // PP_POINT_LIGHT, PP_DIRECTIONAL_LIGHT or PP_SPOT_LIGHT
    vec3 u_light_direction[MAX_LIGHTS];     // unit: the way light i travels (directional, spot)
    vec3 u_light_spot[MAX_LIGHTS];          // spot cone (cos outer, cos inner, exponent)
#endif
};
#else
uniform int u_light_count;                      // N: lights in use, 0..MAX_LIGHTS
uniform vec3 u_light_position[MAX_LIGHTS];      // s_pos_i, world space
uniform vec3 u_light_ambient[MAX_LIGHTS];       // s_amb_i
uniform vec3 u_light_diffuse[MAX_LIGHTS];       // s_diff_i
uniform vec3 u_light_specular[MAX_LIGHTS];      // s_spec_i
uniform vec3 u_light_attenuation[MAX_LIGHTS];   // (s_c_i, s_l_i, s_q_i)
#if PP_LIGHT_TYPES
uniform int u_light_type[MAX_LIGHTS];           // PP_POINT_LIGHT, PP_DIRECTIONAL_LIGHT or PP_SPOT_LIGHT
uniform vec3 u_light_direction[MAX_LIGHTS];     // unit: the way light i travels (directional, spot)
uniform vec3 u_light_spot[MAX_LIGHTS];          // spot cone (cos outer, cos inner, exponent)
#endif
#endif
#if PP_FIXED_FUNCTION
uniform vec3 u_light_model_ambient;             // GL_LIGHT_MODEL_AMBIENT
uniform vec4 u_viewer;                          // (eye, 1): local viewer; (unit vector to the viewer, 0)
#endif

// Values of u_light_type; twins in phongpack.model.scene.LIGHT_TYPE_CODES.
const int PP_POINT_LIGHT = 0;
const int PP_DIRECTIONAL_LIGHT = 1;
const int PP_SPOT_LIGHT = 2;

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

#if PP_LIGHT_TYPES
// The spot factor of light i for the unit vector l towards it, with d = -l.axis: 0 outside the
// outer cone (d < cos outer), d^exponent inside the inner one, times a smoothstep between the
// two. GL's cone has inner = outer = cut-off, so a point exactly at its cut-off is lit.
float pp_spot(int i, vec3 l) {
    vec3 cone = u_light_spot[i];
    float d = dot(-l, u_light_direction[i]);
    if (d < cone.x) return 0.0;
    float s = pp_pow(max(d, 0.0), cone.z);
    return d < cone.y ? s * smoothstep(cone.x, cone.y, d) : s;
}
#endif

// The terms of light i at world point p (unit normal n, unit view vector v), for the two sums
// below: the ambient m_amb*s_amb_i, the diffuse max(n.l, 0) m_diff*s_diff_i and the highlight
// f_i spec_i m_spec*s_spec_i, and the light's falloff there: the attenuation (with
// PP_LIGHT_TYPES, 1 for a directional light, and times the spot factor for a spot). The sums
// decide what the falloff multiplies.
void pp_light_terms(int i, vec3 p, vec3 n, vec3 v, PPMaterial m,
                    out vec3 ambient, out vec3 diffuse, out vec3 highlight, out float attenuation) {
    vec3 l;
#if PP_LIGHT_TYPES
    int type = u_light_type[i];
    if (type == PP_DIRECTIONAL_LIGHT) {
        l = -u_light_direction[i];                // from infinitely far: no attenuation
        attenuation = 1.0;
    } else
#endif
    {
        vec3 to_light = u_light_position[i] - p;
        float r = length(to_light);
        l = r < PP_EPS ? n : to_light / r;       // light on the surface: l = n
        attenuation = pp_attenuation(u_light_attenuation[i], r);
#if PP_LIGHT_TYPES
        if (type == PP_SPOT_LIGHT) attenuation *= pp_spot(i, l);
#endif
    }
    float ndotl = dot(n, l);
    float f = ndotl > 0.0 ? 1.0 : 0.0;           // no highlight on a side turned away
    float spec = f * pp_specular(n, l, v, m.shininess);
    ambient = m.ambient * u_light_ambient[i];
    diffuse = max(ndotl, 0.0) * m.diffuse * u_light_diffuse[i];
    highlight = spec * m.specular * u_light_specular[i];
}

// The unit vector v from world point p towards the viewer: the eye; under PP_FIXED_FUNCTION
// GL_LIGHT_MODEL_LOCAL_VIEWER's choice, the eye (u_viewer.w = 1) or one direction for every
// point (w = 0, GL's default infinite viewer).
vec3 pp_view(vec3 p) {
#if PP_FIXED_FUNCTION
    return u_viewer.w != 0.0 ? pp_safe_normalize(u_viewer.xyz - p) : u_viewer.xyz;
#else
    return pp_safe_normalize(u_eye - p);
#endif
}

// The equation without emission, split where a map multiplies: ambient_diffuse =
// sum_i m_amb*s_amb_i + max(n.l, 0) m_diff*s_diff_i att_i and specular = sum_i f_i spec_i
// m_spec*s_spec_i att_i, at world point p with normal n_in (renormalised here), seen from u_eye.
// Under PP_FIXED_FUNCTION GL's two colours with its separate specular colour instead, each
// clamped to [0, 1]: the primary m_emi + m_amb*a_global + sum_i att_i spot_i (ambient + diffuse)
// (emission included) and the secondary sum_i att_i spot_i highlight.
void pp_light(vec3 p, vec3 n_in, PPMaterial m, out vec3 ambient_diffuse, out vec3 specular) {
    vec3 n = pp_safe_normalize(n_in);
    vec3 v = pp_view(p);
#if PP_FIXED_FUNCTION
    ambient_diffuse = m.emission + m.ambient * u_light_model_ambient;
#else
    ambient_diffuse = vec3(0.0);
#endif
    specular = vec3(0.0);
    for (int i = 0; i < MAX_LIGHTS; ++i) {
        if (i >= u_light_count) break;
        vec3 ambient, diffuse, highlight;
        float attenuation;
        pp_light_terms(i, p, n, v, m, ambient, diffuse, highlight, attenuation);
#if PP_FIXED_FUNCTION
        ambient_diffuse += (ambient + diffuse) * attenuation;  // GL attenuates and spots the ambient too
#else
        // The per-light ambient stands outside the attenuation fraction.
        ambient_diffuse += ambient + diffuse * attenuation;
#endif
        specular += highlight * attenuation;
    }
#if PP_FIXED_FUNCTION
    ambient_diffuse = clamp(ambient_diffuse, 0.0, 1.0);
    specular = clamp(specular, 0.0, 1.0);
#endif
}

// Unclamped linear colour i = m.emission + ambient_diffuse + specular of pp_light, at world point p
// with normal n_in (renormalised here), seen from u_eye. Summed light by light as
// emission + (ambient + (diffuse + highlight) att): the plain programs' float rounding, kept.
// Under PP_FIXED_FUNCTION OpenGL 1.x's single colour, clamped to [0, 1]: m_emi + m_amb*a_global
// + sum_i att_i spot_i (ambient + diffuse + highlight).
vec3 pp_shade(vec3 p, vec3 n_in, PPMaterial m) {
    vec3 n = pp_safe_normalize(n_in);
    vec3 v = pp_view(p);
#if PP_FIXED_FUNCTION
    vec3 result = m.emission + m.ambient * u_light_model_ambient;
#else
    vec3 result = m.emission;
#endif
    for (int i = 0; i < MAX_LIGHTS; ++i) {
        if (i >= u_light_count) break;
        vec3 ambient, diffuse, highlight;
        float attenuation;
        pp_light_terms(i, p, n, v, m, ambient, diffuse, highlight, attenuation);
#if PP_FIXED_FUNCTION
        result += (ambient + diffuse + highlight) * attenuation;
#else
        // The per-light ambient stands outside the attenuation fraction.
        result += ambient + (diffuse + highlight) * attenuation;
#endif
    }
#if PP_FIXED_FUNCTION
    result = clamp(result, 0.0, 1.0);
#endif
    return result;
}
// end chunks/lighting.glsl

#if PP_VERTEX_COLOR
layout(location = 3) in vec3 a_color;     // C: linear RGB, multiplies m_amb and m_diff at the vertex
#endif
#if PP_ANY_MAP
layout(location = 2) in vec2 a_texcoord;  // where the maps are sampled (v = 0 at the image bottom)
out vec2 v_texcoord;
out vec3 v_ambient_diffuse;  // pp_light's two sums at this vertex; the maps multiply them per fragment
out vec3 v_specular;
#if PP_TWO_SIDED
out vec3 v_back_ambient_diffuse;  // the same for the back faces: flipped normal, back material
out vec3 v_back_specular;
#endif
#else
out vec3 v_color;  // lit colour of this vertex, unclamped linear RGB
#if PP_TWO_SIDED
out vec3 v_back_color;  // the back faces' colour: flipped normal, back material
#endif
#endif

// Lights the vertex in world space and projects it.
void main() {
    vec4 world = pp_world_position();
    vec3 n_world = pp_safe_normalize(u_normal_matrix * a_normal);
    PPMaterial m = pp_material();
#if PP_TWO_SIDED
    PPMaterial back = pp_back_material();
#endif
#if PP_VERTEX_COLOR
    m = pp_color_material(m, a_color);
#if PP_TWO_SIDED
    back = pp_color_material(back, a_color);
#endif
#endif
#if PP_ANY_MAP
    // Emission is left to the fragment stage, where the emission map multiplies it.
    pp_light(world.xyz, n_world, m, v_ambient_diffuse, v_specular);
#if PP_TWO_SIDED
    pp_light(world.xyz, -n_world, back, v_back_ambient_diffuse, v_back_specular);
#endif
    v_texcoord = a_texcoord;
#else
    v_color = pp_shade(world.xyz, n_world, m);
#if PP_TWO_SIDED
    v_back_color = pp_shade(world.xyz, -n_world, back);
#endif
#endif
    gl_Position = pp_clip_position(world);
}
