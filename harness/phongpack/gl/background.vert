#version 330 core
// background.vert: one triangle over the whole viewport on the far plane (depth 1), for the
// environment drawn behind the model ([environment] background = true).
out vec2 v_ndc;  // normalised device coordinates, exact at every pixel centre (linear)

void main() {
    vec2 corner = vec2(float((gl_VertexID & 1) << 2), float((gl_VertexID & 2) << 1)) - 1.0;
    v_ndc = corner;
    gl_Position = vec4(corner, 1.0, 1.0);
}
