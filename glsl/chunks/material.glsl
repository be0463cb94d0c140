// material.glsl: the material uniforms and the material the equation is given (docs/equation.md).
// Included by lighting.glsl; the stages apply the colour-material options to what pp_material returns.

uniform vec3 u_material_ambient;    // m_amb
uniform vec3 u_material_diffuse;    // m_diff
uniform vec3 u_material_specular;   // m_spec
uniform float u_material_shininess; // m_shi
uniform vec3 u_material_emission;   // m_emi
#if PP_TWO_SIDED
uniform vec3 u_back_material_ambient;    // the back faces' m_amb (two-sided lighting)
uniform vec3 u_back_material_diffuse;    // the back faces' m_diff
uniform vec3 u_back_material_specular;   // the back faces' m_spec
uniform float u_back_material_shininess; // the back faces' m_shi
uniform vec3 u_back_material_emission;   // the back faces' m_emi
#endif

// The material terms of the equation at one point (with PP_VERTEX_COLOR or a map option on, after
// the vertex colour and the maps).
struct PPMaterial {
    vec3 ambient;     // m_amb
    vec3 diffuse;     // m_diff
    vec3 specular;    // m_spec
    float shininess;  // m_shi
    vec3 emission;    // m_emi
};

// The uniform material, as set by the application.
PPMaterial pp_material() {
    return PPMaterial(u_material_ambient, u_material_diffuse, u_material_specular, u_material_shininess,
                      u_material_emission);
}

#if PP_TWO_SIDED
// The back faces' uniform material (GL_BACK of glMaterial).
PPMaterial pp_back_material() {
    return PPMaterial(u_back_material_ambient, u_back_material_diffuse, u_back_material_specular,
                      u_back_material_shininess, u_back_material_emission);
}
#endif

// Colour material (GL_AMBIENT_AND_DIFFUSE): c multiplies m_amb and m_diff, nothing else.
PPMaterial pp_color_material(PPMaterial m, vec3 c) {
    m.ambient *= c;
    m.diffuse *= c;
    return m;
}
