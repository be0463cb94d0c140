#version 330 core
// idpass.vert: the visibility ID pass. gl_Position comes from the pack's own transform chunk,
// so the ID pass rasterises exactly the triangles the shaded image does.
#include "chunks/transform.glsl"

layout(location = 4) in vec3 a_barycentric;  // (1,0,0), (0,1,0), (0,0,1) at the three corners
layout(location = 5) in float a_triangle;    // triangle index (exact in float32 below 2^24)

out vec3 v_barycentric;
flat out float v_triangle;

void main() {
    v_barycentric = a_barycentric;
    v_triangle = a_triangle;
    gl_Position = pp_clip_position(pp_world_position());
}
