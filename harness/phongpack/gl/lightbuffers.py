"""The buffers that feed the light block of a program made with ``export --lights ubo``.

A program with the block (PPLights, under the interface's name) gets one uniform buffer of its
own, filled from each frame's lights (:func:`~phongpack.model.lightblock.pack_light_block`) and
bound at binding point 0 before each of its draws; its GL layout is checked once
(:func:`~phongpack.gl.uniforms.light_block_of`), and the block's members join the program's
member set, so the notes count them as read.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import TYPE_CHECKING

import moderngl

from ..model.lightblock import BLOCK_BINDING, BLOCK_NAME, pack_light_block
from ..model.program import Interface
from .uniforms import LightBlock, light_block_of

if TYPE_CHECKING:  # pragma: no cover
    from ..model.scene import Light
    from .shaders import ProgramCache


class LightBuffers:
    """The light blocks of one context's programs and their buffers."""

    def __init__(self, ctx: moderngl.Context, get_proc: Callable[[str], int], programs: "ProgramCache") -> None:
        self.ctx, self.get_proc, self.programs = ctx, get_proc, programs
        # (program glo, interface key) -> (program, its block or None): a glo may be reused
        # after a program is released, so the program itself is kept to compare.
        self._blocks: dict[tuple, tuple[moderngl.Program, LightBlock | None]] = {}
        self._buffers: dict[int, moderngl.Buffer] = {}

    def block(self, program: moderngl.Program, interface: Interface, label: str) -> LightBlock | None:
        """``program``'s light block (None: it reads the light arrays); the first time, its GL
        layout is checked, it gets a buffer, and its ProgramInfo's members gain the block's. The
        caller holds the context current."""
        key = (program.glo, interface.key())
        known = self._blocks.get(key)
        if known is not None and known[0] is program:
            return known[1]
        info = self.programs.info.get(program.glo)
        members = info.members if info is not None and info.members else frozenset(program)
        block = None
        if interface.uniform(BLOCK_NAME) in members:
            block = light_block_of(self.get_proc, program, interface, label)
        if block is not None:
            old = self._buffers.pop(program.glo, None)
            if old is not None:
                old.release()
            self._buffers[program.glo] = self.ctx.buffer(reserve=block.size)
            if info is not None:
                self.programs.info[program.glo] = replace(info, members=info.members | block.members)
        self._blocks[key] = (program, block)
        return block

    def upload(self, program: moderngl.Program, block: LightBlock, lights: "tuple[Light, ...]") -> None:
        """Fill ``program``'s buffer with ``lights`` and point its block at the binding point
        (what the app's glUniformBlockBinding does); the caller checked that they fit."""
        self._buffers[program.glo].write(pack_light_block(lights, block.capacity, block.light_types))
        program[block.name].binding = BLOCK_BINDING

    def bind(self, program: moderngl.Program) -> None:
        """Bind ``program``'s buffer at the binding point, if it has one: every program's block
        reads binding point 0, so each draw binds its own program's."""
        buffer = self._buffers.get(program.glo)
        if buffer is not None:
            buffer.bind_to_uniform_block(BLOCK_BINDING)

    def release(self) -> None:
        """Free the buffers; the caller holds the context current."""
        for buffer in self._buffers.values():
            buffer.release()
        self._buffers.clear()
        self._blocks.clear()
