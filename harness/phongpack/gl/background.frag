#version 330 core
// background.frag: the environment seen along the camera ray through each pixel centre. Alpha
// stays 0: the background is no surface (coverage is alpha, as on a plain background).
#include "chunks/common.glsl"
#include "chunks/environment.glsl"

uniform mat4 u_inverse_view_projection;  // (P V)^-1: normalised device coordinates -> world
uniform vec3 u_eye;                      // e: camera position, world space
in vec2 v_ndc;
layout(location = 0) out vec4 o_color;

void main() {
    vec4 far = u_inverse_view_projection * vec4(v_ndc, 1.0, 1.0);
    o_color = vec4(pp_environment(far.xyz / far.w - u_eye), 0.0);
}
