#version 330 core
// gouraud.vert: Gouraud shading; the equation runs per vertex and the colour is interpolated.
#define PP_SPECULAR_BLINN 1
#include "chunks/transform.glsl"
#include "chunks/lighting.glsl"

out vec3 v_color;  // lit colour of this vertex, unclamped linear RGB

// Lights the vertex in world space and projects it.
void main() {
    vec4 world = pp_world_position();
    v_color = pp_shade(world.xyz, pp_safe_normalize(u_normal_matrix * a_normal));
    gl_Position = pp_clip_position(world);
}
