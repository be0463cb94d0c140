#version 330 core
// phongpack phong fragment shader, self-contained (330 core).
// Generated from glsl/phong.frag by `make dist`; edit the sources, not this file.
// Interface: docs/shaders.md. Raise MAX_LIGHTS by editing its #define below;
// turn a surface option on by uncommenting its #define PP_... 1 line below (in both files).
// phong.frag: per-fragment shading; PP_SPECULAR_BLINN picks Phong (0) or Blinn-Phong (1).
#define PP_SPECULAR_BLINN 0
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
#define PP_SPECULAR_BLINN 0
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
// Read only with PP_REFLECTION on; otherwise the compiler drops its sampler and uniforms.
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

in vec3 v_world_position;               // p
in vec3 v_world_normal;                 // interpolated normal, renormalised by pp_shade
#if PP_VERTEX_COLOR
in vec3 v_vertex_color;                 // C, interpolated
#endif
#if PP_OUTPUT
layout(location = 0) out vec4 o_color;  // the output stage's colour (pp_output), alpha 1
#else
layout(location = 0) out vec4 o_color;  // unclamped linear RGB, alpha 1 on the surface
#endif

// The material at this fragment: the uniforms (with PP_TWO_SIDED, the back material on a back
// face), times the vertex colour and the maps that are on (PP_VERTEX_COLOR, PP_DIFFUSE_MAP,
// PP_SPECULAR_MAP, PP_EMISSION_MAP). Under PP_FIXED_FUNCTION the maps multiply GL's two colours
// after lighting instead (main).
PPMaterial pp_surface_material() {
#if PP_TWO_SIDED
    PPMaterial m = gl_FrontFacing ? pp_material() : pp_back_material();
#else
    PPMaterial m = pp_material();
#endif
#if PP_VERTEX_COLOR
    m = pp_color_material(m, v_vertex_color);
#endif
#if PP_DIFFUSE_MAP && !PP_FIXED_FUNCTION
    m = pp_color_material(m, texture(u_diffuse_map, v_texcoord).rgb);
#endif
#if PP_SPECULAR_MAP && !PP_FIXED_FUNCTION
    m.specular *= texture(u_specular_map, v_texcoord).rgb;
#endif
#if PP_EMISSION_MAP && !PP_FIXED_FUNCTION
    m.emission *= texture(u_emission_map, v_texcoord).rgb;
#endif
    return m;
}

// The normal the fragment is lit with: the interpolated one, flipped on a back face under
// two-sided lighting (the back is lit from its own side).
vec3 pp_lit_normal() {
#if PP_TWO_SIDED
    return gl_FrontFacing ? v_world_normal : -v_world_normal;
#else
    return v_world_normal;
#endif
}

// Shades the fragment with the interpolated position and normal. With PP_REFLECTION the mirror
// reflection is mixed in, mix(lit, E(reflect(-v, n)), rho): the mirror-to-diffuse continuum. With
// PP_REFLECTION it is written out as lit (1 - rho) + E rho, not mix(): llvmpipe's mix is
// lit + (E - lit) rho, which at rho = 1 misses E by an ulp; this form gives lit exactly at rho = 0
// and the mirror at rho = 1.
void main() {
#if PP_FIXED_FUNCTION && PP_ANY_MAP
    // GL's separate specular colour: the texture modulates the clamped primary colour, the
    // clamped secondary is added after (GL has no emission map).
    vec3 primary, secondary;
    pp_light(v_world_position, pp_lit_normal(), pp_surface_material(), primary, secondary);
#if PP_DIFFUSE_MAP
    primary *= texture(u_diffuse_map, v_texcoord).rgb;
#endif
#if PP_SPECULAR_MAP
    secondary *= texture(u_specular_map, v_texcoord).rgb;
#endif
    vec3 result = primary + secondary;
#elif PP_REFLECTION
    vec3 lit = pp_shade(v_world_position, pp_lit_normal(), pp_surface_material());
    vec3 n = pp_facing_normal(pp_safe_normalize(v_world_normal));
    vec3 v = pp_safe_normalize(u_eye - v_world_position);
    float rho = u_material_reflectivity;
    vec3 result = lit * (1.0 - rho) + pp_mirror(n, v) * rho;
#elif PP_TWO_SIDED
    vec3 result = pp_shade(v_world_position, pp_lit_normal(), pp_surface_material());
#else
    vec3 result = pp_shade(v_world_position, v_world_normal, pp_surface_material());
#endif
#if PP_OUTPUT
    result = pp_output(result);
#endif
    o_color = vec4(result, 1.0);
}
