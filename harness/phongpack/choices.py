"""The fixed sets of names the tools accept, in one place: the modules that act on them and the
command line's ``choices`` both read them from here (pure Python, so ``--help`` loads no GL or NumPy)."""

#: GL context backends (``auto`` tries them in this order).
BACKENDS = ("egl", "osmesa")
#: Client APIs: desktop OpenGL 3.3 core, OpenGL ES 3.
APIS = ("gl", "gles")
#: Where a model's vertex normals come from.
NORMALS = ("file", "smooth", "flat")
#: A model's up axis (``auto``: z for STL, else y).
UP_AXES = ("auto", "y", "z")
#: The highlight models a lit variant may be given (``specular``).
SPECULARS = ("phong", "blinn")
#: Where a check's visibility comes from.
VISIBILITY_SOURCES = ("gpu", "raycast")
#: The output stage's tone maps (``[output] tone_map``) and framebuffer encodings (``encoding``).
TONE_MAPS = ("none", "reinhard", "aces")
ENCODINGS = ("linear", "srgb")
#: What a baseline update writes (regress --update=MODE, the plugin's --phongpack-update=MODE):
#: the meaning of each is phongpack.verify.baselines.update_writes's.
UPDATE_MODES = ("changed", "missing", "all", "facts")
