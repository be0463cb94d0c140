#version 330 core
// idpass.frag: perspective-correct barycentrics of the pixel centre and the triangle index + 1.

in vec3 v_barycentric;
flat in float v_triangle;
layout(location = 0) out vec4 o_id;

void main() {
    o_id = vec4(v_barycentric.xy, v_triangle + 1.0, 1.0);  // b2 = 1 - b0 - b1; 0 in z = no triangle
}
