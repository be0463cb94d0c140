#version 330 core
// phong.frag: per-fragment shading; PP_SPECULAR_BLINN picks Phong (0) or Blinn-Phong (1).
#define PP_SPECULAR_BLINN 0
#include "chunks/lighting.glsl"

in vec3 v_world_position;               // p
in vec3 v_world_normal;                 // interpolated normal, renormalised by pp_shade
layout(location = 0) out vec4 o_color;  // unclamped linear RGB, alpha 1 on the surface

// Shades the fragment with the interpolated position and normal.
void main() {
    o_color = vec4(pp_shade(v_world_position, v_world_normal), 1.0);
}
