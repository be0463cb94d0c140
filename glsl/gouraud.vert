#version 330 core
// gouraud.vert: Gouraud shading; the equation runs per vertex and the colour is interpolated.
#define PP_SPECULAR_BLINN 1
#include "chunks/transform.glsl"
#include "chunks/lighting.glsl"

#if PP_VERTEX_COLOR
layout(location = 3) in vec3 a_color;     // C: linear RGB, multiplies m_amb and m_diff at the vertex
#endif
#if PP_ANY_MAP
layout(location = 2) in vec2 a_texcoord;  // where the maps are sampled (v = 0 at the image bottom)
out vec2 v_texcoord;
out vec3 v_ambient_diffuse;  // pp_light's two sums at this vertex; the maps multiply them per fragment
out vec3 v_specular;
#if PP_TWO_SIDED
out vec3 v_back_ambient_diffuse;  // the same for the back faces: flipped normal, back material
out vec3 v_back_specular;
#endif
#else
out vec3 v_color;  // lit colour of this vertex, unclamped linear RGB
#if PP_TWO_SIDED
out vec3 v_back_color;  // the back faces' colour: flipped normal, back material
#endif
#endif

// Lights the vertex in world space and projects it.
void main() {
    vec4 world = pp_world_position();
    vec3 n_world = pp_safe_normalize(u_normal_matrix * a_normal);
    PPMaterial m = pp_material();
#if PP_TWO_SIDED
    PPMaterial back = pp_back_material();
#endif
#if PP_VERTEX_COLOR
    m = pp_color_material(m, a_color);
#if PP_TWO_SIDED
    back = pp_color_material(back, a_color);
#endif
#endif
#if PP_ANY_MAP
    // Emission is left to the fragment stage, where the emission map multiplies it.
    pp_light(world.xyz, n_world, m, v_ambient_diffuse, v_specular);
#if PP_TWO_SIDED
    pp_light(world.xyz, -n_world, back, v_back_ambient_diffuse, v_back_specular);
#endif
    v_texcoord = a_texcoord;
#else
    v_color = pp_shade(world.xyz, n_world, m);
#if PP_TWO_SIDED
    v_back_color = pp_shade(world.xyz, -n_world, back);
#endif
#endif
    gl_Position = pp_clip_position(world);
}
