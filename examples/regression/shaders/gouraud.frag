#version 330 core
// phongpack gouraud fragment shader, self-contained (330 core).
// My copy of glsl/dist/330, uniforms renamed (uCameraPos, uNumLights), plus uExposure.
// Interface: docs/shaders.md. Raise MAX_LIGHTS by editing its #define below.
// gouraud.frag: writes the colour interpolated from the vertices.

in vec3 v_color;                      // perspective-correct interpolation of the vertex colours
uniform float uExposure;  // mine: scales the output (1.0: the equation as shipped)
layout(location = 0) out vec4 o_color;  // unclamped linear RGB, alpha 1 on the surface

// Passes the interpolated colour through.
void main() {
    o_color = vec4(uExposure * v_color, 1.0);
}
