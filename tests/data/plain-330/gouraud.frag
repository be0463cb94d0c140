#version 330 core
// phongpack gouraud fragment shader, self-contained (330 core).
// Generated from glsl/gouraud.frag by `make dist`; edit the sources, not this file.
// Interface: docs/shaders.md. Raise MAX_LIGHTS by editing its #define below.
// gouraud.frag: writes the colour interpolated from the vertices.

in vec3 v_color;                      // perspective-correct interpolation of the vertex colours
layout(location = 0) out vec4 o_color;  // unclamped linear RGB, alpha 1 on the surface

// Passes the interpolated colour through.
void main() {
    o_color = vec4(v_color, 1.0);
}
