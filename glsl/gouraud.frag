#version 330 core
// gouraud.frag: writes the colour interpolated from the vertices; with a map on, the maps
// multiply the interpolated sums here: m_emi*T_e + T_d*ambient_diffuse + T_s*specular.
#include "chunks/common.glsl"
#include "chunks/maps.glsl"
#include "chunks/output.glsl"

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
