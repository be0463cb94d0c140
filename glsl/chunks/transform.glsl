// transform.glsl: vertex attributes and the model/view/projection uniforms shared by both vertex stages.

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
