#version 330 core
// phong.vert: per-fragment shading (Phong and Blinn-Phong); passes world position and normal on.
#include "chunks/common.glsl"
#include "chunks/transform.glsl"

out vec3 v_world_position;  // p, interpolated
out vec3 v_world_normal;    // unit world normal at the vertex, interpolated (renormalised later)

// Transforms the vertex and its normal to world space and projects it.
void main() {
    vec4 world = pp_world_position();
    v_world_position = world.xyz;
    v_world_normal = pp_safe_normalize(u_normal_matrix * a_normal);
    gl_Position = pp_clip_position(world);
}
