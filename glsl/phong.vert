#version 330 core
// phong.vert: per-fragment shading (Phong and Blinn-Phong); passes world position and normal on.
#include "chunks/common.glsl"
#include "chunks/transform.glsl"

#if PP_VERTEX_COLOR
layout(location = 3) in vec3 a_color;     // C: linear RGB, multiplies m_amb and m_diff
out vec3 v_vertex_color;
#endif
#if PP_ANY_MAP
layout(location = 2) in vec2 a_texcoord;  // where the maps are sampled (v = 0 at the image bottom)
out vec2 v_texcoord;
#endif
out vec3 v_world_position;  // p, interpolated
out vec3 v_world_normal;    // unit world normal at the vertex, interpolated (renormalised later)

// Transforms the vertex and its normal to world space and projects it.
void main() {
    vec4 world = pp_world_position();
    v_world_position = world.xyz;
    v_world_normal = pp_safe_normalize(u_normal_matrix * a_normal);
#if PP_VERTEX_COLOR
    v_vertex_color = a_color;
#endif
#if PP_ANY_MAP
    v_texcoord = a_texcoord;
#endif
    gl_Position = pp_clip_position(world);
}
