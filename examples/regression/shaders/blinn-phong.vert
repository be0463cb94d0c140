#version 330 core
// phongpack 0.1.0 export: phongpack export blinn-phong --api gl --max-lights 16 --option output --rename u_eye=uCameraPos --rename u_light_count=uNumLights --rename u_exposure=uExposure
// Made from the phongpack shaders; docs/shaders.md of phongpack describes the interface.

// Below this a length counts as zero (the numerical policy, docs/equation.md).
const float PP_EPS = 1e-6;

// v / |v|, or the zero vector when |v| < PP_EPS (degenerate normals shade as n = 0).
vec3 pp_safe_normalize(vec3 v) {
    float len = length(v);
    return len < PP_EPS ? vec3(0.0) : v / len;
}

layout(location = 0) in vec3 a_position;  // object-space position
layout(location = 1) in vec3 a_normal;    // object-space vertex normal (any length)

uniform mat4 u_model;          // object -> world
uniform mat4 u_view;           // world -> eye: look-at(e, target, up)
uniform mat4 u_projection;     // eye -> clip: the OpenGL perspective matrix
uniform mat3 u_normal_matrix;  // inverse-transpose of u_model's upper 3x3: object normals -> world

// World-space position of the current vertex.
vec4 pp_world_position() {
    return u_model * vec4(a_position, 1.0);
}

// Clip-space position of a world-space point.
vec4 pp_clip_position(vec4 world) {
    return u_projection * (u_view * world);
}

out vec3 v_world_position;  // p, interpolated
out vec3 v_world_normal;    // unit world normal at the vertex, interpolated (renormalised later)

// Transforms the vertex and its normal to world space and projects it.
void main() {
    vec4 world = pp_world_position();
    v_world_position = world.xyz;
    v_world_normal = pp_safe_normalize(u_normal_matrix * a_normal);
    gl_Position = pp_clip_position(world);
}
