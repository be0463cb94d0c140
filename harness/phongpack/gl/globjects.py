"""What GL objects a context holds, counted by GL itself (a diagnostic for leaks: bench/soak.py)."""

from __future__ import annotations

import ctypes
from typing import TYPE_CHECKING, Any, Callable, Sequence

if TYPE_CHECKING:  # pragma: no cover
    from .renderer import Renderer


def gl_objects(renderer: "Renderer") -> dict[str, int]:
    """Live GL objects of ``renderer``'s context, by kind, as GL itself reports them.

    Keys: buffers, vertex_arrays, textures, framebuffers, renderbuffers, programs, shaders
    (moderngl keeps a program's shaders attached, so they live as long as it does). Buffers
    of dead meshes queued for release are released first: the counts are what is in use.
    Objects anyone made on this context count, not only the renderer's. Makes the context
    current itself (call it outside ``with renderer.ctx``); costs about a microsecond per
    name ever issued, so it is a diagnostic, not something to call per frame.

    moderngl keeps no registry of live objects (its ``ctx.objects`` only queues collected
    ones for ``ctx.gc()``), so each kind's names are asked with glIs*: from 1 past a fresh
    name (glGen* / glCreateProgram, then deleted again), which lies above every live name in
    an allocator that counts up as Mesa's does, and on until 1024 names in a row are free,
    which covers an allocator that reuses the lowest free names.
    """
    is_fn = ctypes.CFUNCTYPE(ctypes.c_ubyte, ctypes.c_uint)
    names_fn = ctypes.CFUNCTYPE(None, ctypes.c_int, ctypes.POINTER(ctypes.c_uint))

    def gl(name: str, kind: Any) -> Any:
        address = renderer.gl.get_proc(name)
        if not address:
            raise RuntimeError(f"{name} is not reachable through this context's GL loader")
        return kind(address)

    def fresh_name(stem: str) -> int:
        """A name glGen<stem> issues now (deleted again at once)."""
        name = ctypes.c_uint(0)
        gl(f"glGen{stem}", names_fn)(1, ctypes.byref(name))
        gl(f"glDelete{stem}", names_fn)(1, ctypes.byref(name))
        return name.value

    def count(probes: Sequence[Callable[[int], int]], frontier: int, gap: int = 1024) -> list[int]:
        """How many names from 1 each probe says are live."""
        counts = [0] * len(probes)
        name, free = 1, 0
        while name <= frontier or free < gap:
            hits = [bool(probe(name)) for probe in probes]
            for i, hit in enumerate(hits):
                counts[i] += hit
            free = 0 if any(hits) else free + 1
            name += 1
        return counts

    out: dict[str, int] = {}
    with renderer.ctx:
        renderer.gpu_meshes.bury()
        for kind, stem, probe in (("buffers", "Buffers", "glIsBuffer"),
                                  ("vertex_arrays", "VertexArrays", "glIsVertexArray"),
                                  ("textures", "Textures", "glIsTexture"),
                                  ("framebuffers", "Framebuffers", "glIsFramebuffer"),
                                  ("renderbuffers", "Renderbuffers", "glIsRenderbuffer")):
            out[kind] = count([gl(probe, is_fn)], fresh_name(stem))[0]
        # Programs and shaders share one namespace.
        program = gl("glCreateProgram", ctypes.CFUNCTYPE(ctypes.c_uint))()
        gl("glDeleteProgram", ctypes.CFUNCTYPE(None, ctypes.c_uint))(program)
        out["programs"], out["shaders"] = count([gl("glIsProgram", is_fn), gl("glIsShader", is_fn)], program)
    return out
