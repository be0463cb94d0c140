"""What llvmpipe makes of a fragment shader: instructions in its JIT code, and how many of them
move single lanes (vpextrd/vpinsrd: a gather done by hand).

Explains the benchmark's per-light cost on Mesa's llvmpipe: every uniform component a fragment
shader reads is loaded lane by lane, whether its index is a constant, a loop counter or a plain
uniform, so a light's 15 uniform components cost more than its arithmetic. Linux and llvmpipe
only: it diffs the process's executable mappings around the first draw and disassembles the new
code with objdump (binutils). A measurement, not a test.

    python bench/llvmpipe_jit.py
"""

from __future__ import annotations

import collections
import re
import shutil
import subprocess
import sys
import tempfile

import moderngl
import numpy as np

VERTEX = """#version 330 core
layout(location = 0) in vec3 a_position;
out vec3 v_p;
void main() { v_p = a_position; gl_Position = vec4(a_position, 1.0); }
"""

N = 8  # lights (vec3 reads) in the array cases


def shaders() -> dict[str, str]:
    """Fragment stages that differ only in how many uniform components they read, and how."""
    unrolled = "".join(f"c += u_pos[{k}] * v_p.x; " for k in range(N))
    separate = "".join(f"uniform vec3 u_p{k}; " for k in range(N))
    return {
        "no uniform": "void main() { o = vec4(v_p, 1.0); }",
        "1 vec3 uniform": "uniform vec3 u_a; void main() { o = vec4(v_p * u_a, 1.0); }",
        f"{N} vec3, constant indices": f"uniform vec3 u_pos[{N}]; void main() {{ vec3 c = vec3(0.0); {unrolled}o = vec4(c, 1.0); }}",
        f"{N} vec3, loop index": (f"uniform vec3 u_pos[{N}]; uniform int u_n; void main() {{ vec3 c = vec3(0.0); "
                                  f"for (int i = 0; i < {N}; ++i) {{ if (i >= u_n) break; c += u_pos[i] * v_p.x; }} "
                                  "o = vec4(c, 1.0); }"),
        f"{N} separate vec3": (separate + "void main() { vec3 c = vec3(0.0); "
                               + "".join(f"c += u_p{k} * v_p.x; " for k in range(N)) + "o = vec4(c, 1.0); }"),
    }


def executable_regions() -> set[tuple[int, int]]:
    """Anonymous executable mappings of this process (where LLVM puts JIT code)."""
    out = set()
    with open("/proc/self/maps") as maps:
        for line in maps:
            parts = line.split()
            if parts[1] == "r-xp" and len(parts) == 5:
                start, end = (int(x, 16) for x in parts[0].split("-"))
                out.add((start, end))
    return out


def instructions(regions: list[tuple[int, int]]) -> collections.Counter:
    """Mnemonic counts of the code in ``regions``."""
    counts: collections.Counter = collections.Counter()
    with tempfile.NamedTemporaryFile(suffix=".bin") as tmp:
        for start, end in regions:
            with open("/proc/self/mem", "rb") as mem:
                mem.seek(start)
                data = mem.read(end - start)
            tmp.seek(0)
            tmp.truncate()
            tmp.write(data)
            tmp.flush()
            asm = subprocess.run(["objdump", "-b", "binary", "-m", "i386:x86-64", "-D", tmp.name],
                                 capture_output=True, text=True, check=True).stdout
            counts.update(re.findall(r"^\s+[0-9a-f]+:\t(?:[0-9a-f]{2} )+\s*\t(\S+)", asm, re.M))
    return counts


def main() -> int:
    if shutil.which("objdump") is None:
        print("llvmpipe_jit: needs objdump (Debian package binutils)", file=sys.stderr)
        return 2
    ctx = moderngl.create_standalone_context(backend="egl")
    renderer = ctx.info["GL_RENDERER"]
    if "llvmpipe" not in renderer:
        print(f"llvmpipe_jit: this GL is {renderer}, not llvmpipe", file=sys.stderr)
        return 2
    print(f"GL: {renderer}, {ctx.info['GL_VERSION']}; fragment shaders drawn once into a 64x64 float target")
    fbo = ctx.framebuffer([ctx.renderbuffer((64, 64), 4, dtype="f4")])
    fbo.use()
    triangle = ctx.buffer(np.array([[-1, -1, 0], [3, -1, 0], [-1, 3, 0]], dtype="f4").tobytes())
    print(f"{'fragment shader':>28} {'instructions':>13} {'lane moves':>11}")
    for name, body in shaders().items():
        program = ctx.program(vertex_shader=VERTEX,
                              fragment_shader="#version 330 core\nin vec3 v_p;\nout vec4 o;\n" + body)
        if "u_n" in program:
            program["u_n"].value = N
        vao = ctx.vertex_array(program, [(triangle, "3f", "a_position")])
        before = executable_regions()
        vao.render()  # llvmpipe compiles the fragment code for this state at the first draw
        ctx.finish()
        counts = instructions(sorted(executable_regions() - before))
        moves = counts["vpextrd"] + counts["vpinsrd"]
        print(f"{name:>28} {sum(counts.values()):>13} {moves:>11}")
    print("lane moves per uniform component read: (row - 'no uniform') / components "
          f"(3 for one vec3, {3 * N} for {N})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
