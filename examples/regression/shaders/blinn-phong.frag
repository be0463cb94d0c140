#version 330 core
// phongpack 0.1.0 export: phongpack export blinn-phong --api gl --max-lights 16 --option output --rename u_eye=uCameraPos --rename u_light_count=uNumLights --rename u_exposure=uExposure
// Made from the phongpack shaders; docs/shaders.md of phongpack describes the interface.

#define MAX_LIGHTS 16

// Below this a length counts as zero (the numerical policy, docs/equation.md).
const float PP_EPS = 1e-6;

// v / |v|, or the zero vector when |v| < PP_EPS (degenerate normals shade as n = 0).
vec3 pp_safe_normalize(vec3 v) {
    float len = length(v);
    return len < PP_EPS ? vec3(0.0) : v / len;
}

uniform vec3 u_material_ambient;    // m_amb
uniform vec3 u_material_diffuse;    // m_diff
uniform vec3 u_material_specular;   // m_spec
uniform float u_material_shininess;  // m_shi
uniform vec3 u_material_emission;   // m_emi

// The material terms of the equation at one point.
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

uniform vec3 uCameraPos;            // e: camera position, world space

uniform int uNumLights;                         // N: lights in use, 0..MAX_LIGHTS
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

// Blinn highlight max(n.h, 0)^shi with h = (l + v)/|l + v|; 0 when |l + v| < PP_EPS.
float pp_specular_blinn(vec3 n, vec3 l, vec3 v, float shininess) {
    vec3 hv = l + v;
    float len = length(hv);
    if (len < PP_EPS) return 0.0;
    return pp_pow(max(dot(n, hv / len), 0.0), shininess);
}

float pp_specular(vec3 n, vec3 l, vec3 v, float shininess) {
    return pp_specular_blinn(n, l, v, shininess);
}

// The terms of light i at world point p (unit normal n, unit view vector v), for the two sums
// below: the ambient m_amb*s_amb_i, the diffuse max(n.l, 0) m_diff*s_diff_i and the highlight f_i
// spec_i m_spec*s_spec_i, and the light's falloff there: the attenuation. The sums decide what the
// falloff multiplies.
void pp_light_terms(int i, vec3 p, vec3 n, vec3 v, PPMaterial m,
                    out vec3 ambient, out vec3 diffuse, out vec3 highlight, out float attenuation) {
    vec3 l;
    {
        vec3 to_light = u_light_position[i] - p;
        float r = length(to_light);
        l = r < PP_EPS ? n : to_light / r;       // light on the surface: l = n
        attenuation = pp_attenuation(u_light_attenuation[i], r);
    }
    float ndotl = dot(n, l);
    float f = ndotl > 0.0 ? 1.0 : 0.0;           // no highlight on a side turned away
    float spec = f * pp_specular(n, l, v, m.shininess);
    ambient = m.ambient * u_light_ambient[i];
    diffuse = max(ndotl, 0.0) * m.diffuse * u_light_diffuse[i];
    highlight = spec * m.specular * u_light_specular[i];
}

// The unit vector v from world point p towards the viewer: the eye.
vec3 pp_view(vec3 p) {
    return pp_safe_normalize(uCameraPos - p);
}

// Unclamped linear colour i = m.emission + ambient_diffuse + specular of pp_light, at world point p
// with normal n_in (renormalised here), seen from uCameraPos. Summed light by light as emission +
// (ambient + (diffuse + highlight) att): the plain programs' float rounding, kept.
vec3 pp_shade(vec3 p, vec3 n_in, PPMaterial m) {
    vec3 n = pp_safe_normalize(n_in);
    vec3 v = pp_view(p);
    vec3 result = m.emission;
    for (int i = 0; i < MAX_LIGHTS; ++i) {
        if (i >= uNumLights) break;
        vec3 ambient, diffuse, highlight;
        float attenuation;
        pp_light_terms(i, p, n, v, m, ambient, diffuse, highlight, attenuation);
        // The per-light ambient stands outside the attenuation fraction.
        result += ambient + (diffuse + highlight) * attenuation;
    }
    return result;
}

uniform float uExposure;   // e: the lit colour's factor, > 0

// The largest value passed on (half float's largest): the tone maps' products stay finite.
const float PP_OUTPUT_MAX = 65504.0;

// The tone map of x >= 0.
vec3 pp_tone_map(vec3 x) {
    return x;  // none
}

// The framebuffer encoding of c >= 0.
vec3 pp_encode(vec3 c) {
    return c;  // linear
}

// The colour the fragment writes for the lit colour c: exposed, clamped to [0, PP_OUTPUT_MAX]
// (a value below 0 is 0), tone mapped, encoded.
vec3 pp_output(vec3 c) {
    return pp_encode(pp_tone_map(clamp(c * uExposure, 0.0, PP_OUTPUT_MAX)));
}

in vec3 v_world_position;               // p
in vec3 v_world_normal;                 // interpolated normal, renormalised by pp_shade
layout(location = 0) out vec4 o_color;  // the output stage's colour (pp_output), alpha 1

// The material at this fragment: the uniforms, times the vertex colour and the maps that are on.
PPMaterial pp_surface_material() {
    PPMaterial m = pp_material();
    return m;
}

// Shades the fragment with the interpolated position and normal.
void main() {
    vec3 result = pp_shade(v_world_position, v_world_normal, pp_surface_material());
    result = pp_output(result);
    o_color = vec4(result, 1.0);
}
