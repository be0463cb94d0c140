// common.glsl: the numerical-policy threshold and the safe normalisation both stages use.
// Twins in harness/phongpack/reference/oracle.py (EPS, safe_normalize); keep them in sync.

// Below this a length counts as zero (the numerical policy, docs/equation.md).
const float PP_EPS = 1e-6;

// v / |v|, or the zero vector when |v| < PP_EPS (degenerate normals shade as n = 0).
vec3 pp_safe_normalize(vec3 v) {
    float len = length(v);
    return len < PP_EPS ? vec3(0.0) : v / len;
}
