"""A legacy OpenGL 1.x program: the torus under a point, a directional and a spot light (glLight),
drawn headless. Each call's comment names the key of after.toml it becomes.

    python examples/porting/before.py out/before.npy    # also writes out/before.png
"""
import os
import sys

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # headless: PyOpenGL on EGL ...
os.environ.setdefault("EGL_PLATFORM", "surfaceless")  # ... with no display at all
import numpy as np
import trimesh
from OpenGL import EGL, GL, GLU
from PIL import Image

W, H = 256, 256  # [render] width, height
mesh = trimesh.load(os.path.join(os.path.dirname(__file__), "../../models/torus.obj"), process=False)

display = EGL.eglGetDisplay(EGL.EGL_DEFAULT_DISPLAY)
EGL.eglInitialize(display, None, None)
EGL.eglBindAPI(EGL.EGL_OPENGL_API)  # desktop GL, compatibility profile: glLight and friends
context = EGL.eglCreateContext(display, None, EGL.EGL_NO_CONTEXT, None)
EGL.eglMakeCurrent(display, EGL.EGL_NO_SURFACE, EGL.EGL_NO_SURFACE, context)
fbo, color, depth = GL.glGenFramebuffers(1), *GL.glGenRenderbuffers(2)  # float colour, as phongpack reads
GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, fbo)
for rb, fmt, attachment in ((color, GL.GL_RGBA32F, GL.GL_COLOR_ATTACHMENT0),
                            (depth, GL.GL_DEPTH_COMPONENT24, GL.GL_DEPTH_ATTACHMENT)):
    GL.glBindRenderbuffer(GL.GL_RENDERBUFFER, rb)
    GL.glRenderbufferStorage(GL.GL_RENDERBUFFER, fmt, W, H)
    GL.glFramebufferRenderbuffer(GL.GL_FRAMEBUFFER, attachment, GL.GL_RENDERBUFFER, rb)
GL.glViewport(0, 0, W, H)
GL.glClearColor(0.0, 0.0, 0.0, 0.0)  # [render] background = [0, 0, 0]
GL.glClear(GL.GL_COLOR_BUFFER_BIT | GL.GL_DEPTH_BUFFER_BIT)
GL.glEnable(GL.GL_DEPTH_TEST), GL.glEnable(GL.GL_NORMALIZE)  # what phongpack always does
GL.glShadeModel(GL.GL_SMOOTH)  # per-vertex lighting, interpolated: --shading gouraud

GL.glMatrixMode(GL.GL_PROJECTION)
GLU.gluPerspective(40.0, W / H, 0.5, 20.0)  # [camera] fov_y, near, far
GL.glMatrixMode(GL.GL_MODELVIEW)
GLU.gluLookAt(0.0, 2.2, 3.6, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0)  # [camera] eye, target, up
# Lights given after gluLookAt are in world space, as [[lights]] are.
GL.glEnable(GL.GL_LIGHTING)  # [lighting] model = "fixed-function"
GL.glLightModelfv(GL.GL_LIGHT_MODEL_AMBIENT, (0.1, 0.1, 0.12, 1.0))  # [lighting] ambient
GL.glLightModeli(GL.GL_LIGHT_MODEL_LOCAL_VIEWER, GL.GL_FALSE)  # [lighting] local_viewer = false
GL.glLightModeli(GL.GL_LIGHT_MODEL_TWO_SIDE, GL.GL_FALSE)  # [lighting] two_sided = false

L0 = GL.GL_LIGHT0  # [[lights]] type = "point"
GL.glLightfv(L0, GL.GL_POSITION, (2.0, 2.5, 2.0, 1.0))  # position (w = 1)
GL.glLightfv(L0, GL.GL_AMBIENT, (0.05, 0.05, 0.05, 1.0))  # ambient
GL.glLightfv(L0, GL.GL_DIFFUSE, (0.9, 0.85, 0.8, 1.0))  # diffuse
GL.glLightfv(L0, GL.GL_SPECULAR, (1.0, 1.0, 1.0, 1.0))  # specular
GL.glLightf(L0, GL.GL_LINEAR_ATTENUATION, 0.1)  # attenuation = [1, 0.1, 0] (GL_CONSTANT_... is 1)
L1 = GL.GL_LIGHT1  # [[lights]] type = "directional"
GL.glLightfv(L1, GL.GL_POSITION, (-1.0, 0.5, 0.5, 0.0))  # w = 0: direction = [1, -0.5, -0.5]
GL.glLightfv(L1, GL.GL_DIFFUSE, (0.2, 0.25, 0.5, 1.0))  # diffuse (GL_LIGHT1's defaults are 0:
GL.glLightfv(L1, GL.GL_SPECULAR, (0.2, 0.2, 0.3, 1.0))  # specular  give ambient = [0, 0, 0] there)
L2 = GL.GL_LIGHT2  # [[lights]] type = "spot"
GL.glLightfv(L2, GL.GL_POSITION, (0.5, 3.0, 0.0, 1.0))  # position
GL.glLightfv(L2, GL.GL_SPOT_DIRECTION, (0.0, -1.0, 0.0))  # direction
GL.glLightf(L2, GL.GL_SPOT_CUTOFF, 20.0)  # spot_cutoff
GL.glLightf(L2, GL.GL_SPOT_EXPONENT, 8.0)  # spot_exponent
GL.glLightfv(L2, GL.GL_DIFFUSE, (0.9, 0.9, 0.3, 1.0))  # diffuse
GL.glLightfv(L2, GL.GL_SPECULAR, (0.9, 0.9, 0.3, 1.0))  # specular
GL.glEnable(L0), GL.glEnable(L1), GL.glEnable(L2)  # three [[lights]] tables, in this order

GL.glMaterialfv(GL.GL_FRONT_AND_BACK, GL.GL_AMBIENT, (0.3, 0.1, 0.1, 1.0))  # [material] ambient
GL.glMaterialfv(GL.GL_FRONT_AND_BACK, GL.GL_DIFFUSE, (0.8, 0.3, 0.2, 1.0))  # diffuse
GL.glMaterialfv(GL.GL_FRONT_AND_BACK, GL.GL_SPECULAR, (0.6, 0.6, 0.6, 1.0))  # specular
GL.glMaterialf(GL.GL_FRONT_AND_BACK, GL.GL_SHININESS, 40.0)  # shininess

GL.glEnableClientState(GL.GL_VERTEX_ARRAY)  # the model file: phongpack render models/torus.obj
GL.glEnableClientState(GL.GL_NORMAL_ARRAY)
GL.glVertexPointer(3, GL.GL_FLOAT, 0, np.ascontiguousarray(mesh.vertices, dtype=np.float32))
GL.glNormalPointer(GL.GL_FLOAT, 0, np.ascontiguousarray(mesh.vertex_normals, dtype=np.float32))
GL.glDrawElements(GL.GL_TRIANGLES, mesh.faces.size, GL.GL_UNSIGNED_INT, mesh.faces.astype(np.uint32))

rgba = np.frombuffer(GL.glReadPixels(0, 0, W, H, GL.GL_RGBA, GL.GL_FLOAT), np.float32).reshape(H, W, 4)[::-1]
out = sys.argv[1] if len(sys.argv) > 1 else "before.npy"
np.save(out, rgba)
Image.fromarray((np.clip(rgba, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)).save(out[:-4] + ".png")
