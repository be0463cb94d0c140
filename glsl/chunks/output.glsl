// output.glsl: the output stage (docs/equation.md, "The output stage"), applied to the lit
// colour last: c_out = encode(tone_map(clamp(e c, 0, PP_OUTPUT_MAX))), per channel.
// Twin in harness/phongpack/reference/output.py; keep them in sync.
#if PP_OUTPUT
uniform float u_exposure;  // e: the lit colour's factor, > 0

// The largest value passed on (half float's largest): the tone maps' products stay finite.
const float PP_OUTPUT_MAX = 65504.0;

// The tone map of x >= 0.
vec3 pp_tone_map(vec3 x) {
#if PP_TONE_MAP == 1
    return x / (1.0 + x);  // Reinhard
#elif PP_TONE_MAP == 2
    // ACES: Krzysztof Narkowicz's fit of the filmic curve (2016), clamped to [0, 1]
    return clamp((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14), 0.0, 1.0);
#else
    return x;  // none
#endif
}

// The framebuffer encoding of c >= 0.
vec3 pp_encode(vec3 c) {
#if PP_ENCODING == 1
    // The sRGB transfer function, for an app writing to an 8-bit framebuffer that is not sRGB
    // (an sRGB framebuffer encodes by itself): 12.92 c up to 0.0031308, 1.055 c^(1/2.4) - 0.055 above.
    return mix(12.92 * c, 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055, greaterThan(c, vec3(0.0031308)));
#else
    return c;  // linear
#endif
}

// The colour the fragment writes for the lit colour c: exposed, clamped to [0, PP_OUTPUT_MAX]
// (a value below 0 is 0), tone mapped, encoded.
vec3 pp_output(vec3 c) {
    return pp_encode(pp_tone_map(clamp(c * u_exposure, 0.0, PP_OUTPUT_MAX)));
}
#endif
