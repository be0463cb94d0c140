#version 330 core
// environment.frag: the environment variants; PP_OPTICS picks mirror (1), glass (2) or dispersion (3).
// Drawn with phong.vert. Reads no light: the colour is what the surface shows of the environment.
#define PP_OPTICS 1
#include "chunks/common.glsl"
#include "chunks/environment.glsl"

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
