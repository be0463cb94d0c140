#version 330 core
// phongpack 0.1.0 export: phongpack export gouraud --api gl --max-lights 16 --option output --rename u_eye=uCameraPos --rename u_light_count=uNumLights --rename u_exposure=uExposure
// Made from the phongpack shaders; docs/shaders.md of phongpack describes the interface.

// Below this a length counts as zero (the numerical policy, docs/equation.md).

uniform float uExposure;   // e: the lit colour's factor, > 0

// The largest value passed on (half float's largest): the tone maps' products stay finite.
const float PP_OUTPUT_MAX = 65504.0;

// The tone map of x >= 0.
vec3 pp_tone_map(vec3 x) {
    return x;  // none
}

// The framebuffer encoding of c >= 0.
vec3 pp_encode(vec3 c) {
    return c;  // linear
}

// The colour the fragment writes for the lit colour c: exposed, clamped to [0, PP_OUTPUT_MAX]
// (a value below 0 is 0), tone mapped, encoded.
vec3 pp_output(vec3 c) {
    return pp_encode(pp_tone_map(clamp(c * uExposure, 0.0, PP_OUTPUT_MAX)));
}

in vec3 v_color;                      // perspective-correct interpolation of the vertex colours
layout(location = 0) out vec4 o_color;  // the output stage's colour (pp_output), alpha 1

// Passes the interpolated colour through (the maps applied first, when on); with two-sided
// lighting a back face takes the back colours.
void main() {
    vec3 result = v_color;
    result = pp_output(result);
    o_color = vec4(result, 1.0);
}
