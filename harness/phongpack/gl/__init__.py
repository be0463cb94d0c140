"""OpenGL: contexts (EGL, OSMesa), shader sources and the program cache, the renderer, the ID pass."""
