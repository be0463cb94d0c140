// maps.glsl: the texture maps of the surface options, for the fragment stages (docs/shaders.md).
// Each sampler exists only under its option; the application binds the texture units below by
// setting the sampler uniforms. Textures should be sRGB-format so texture() returns linear colour.

#if PP_ANY_MAP
in vec2 v_texcoord;                // a_texcoord, interpolated (OpenGL convention: v = 0 at the image bottom)
#endif
#if PP_DIFFUSE_MAP
uniform sampler2D u_diffuse_map;   // T_d, texture unit 0: multiplies m_amb and m_diff
#endif
#if PP_SPECULAR_MAP
uniform sampler2D u_specular_map;  // T_s, texture unit 1: multiplies m_spec
#endif
#if PP_EMISSION_MAP
uniform sampler2D u_emission_map;  // T_e, texture unit 2: multiplies m_emi
#endif
