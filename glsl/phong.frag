#version 330 core
// phong.frag: per-fragment shading; PP_SPECULAR_BLINN picks Phong (0) or Blinn-Phong (1).
#define PP_SPECULAR_BLINN 0
#include "chunks/lighting.glsl"
#include "chunks/maps.glsl"
// Read only with PP_REFLECTION on; otherwise the compiler drops its sampler and uniforms.
#include "chunks/environment.glsl"
#include "chunks/output.glsl"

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
