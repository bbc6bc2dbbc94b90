"""A 32-bit float depth buffer with reversed Z, which moderngl does not expose.

With glClipControl(GL_LOWER_LEFT, GL_ZERO_TO_ONE) and a projection that sends the near
plane to depth 1 and the far plane to 0, float's dense exponents near 0 go to the far
distances, where a 24-bit fixed-point buffer runs out (docs/numerics.md).  The few GL calls
go through ctypes on the function pointers EGL hands out (the readback's too,
server/gpu/readback.py); the framebuffer is then wrapped with ``ctx.detect_framebuffer`` so
the rest of the renderer uses it like any other.
"""

from __future__ import annotations

import ctypes
from functools import lru_cache

GL_RENDERBUFFER = 0x8D41
GL_FRAMEBUFFER = 0x8D40
GL_COLOR_ATTACHMENT0 = 0x8CE0
GL_DEPTH_ATTACHMENT = 0x8D00
GL_DEPTH_COMPONENT32F = 0x8CAC
GL_FRAMEBUFFER_COMPLETE = 0x8CD5
GL_LOWER_LEFT = 0x8CA1
GL_NEGATIVE_ONE_TO_ONE = 0x935E
GL_ZERO_TO_ONE = 0x935F

_U, _I = ctypes.c_uint, ctypes.c_int


class _GL:
    def __init__(self) -> None:
        egl = ctypes.CDLL("libEGL.so.1")
        egl.eglGetProcAddress.restype = ctypes.c_void_p
        egl.eglGetProcAddress.argtypes = [ctypes.c_char_p]

        def fn(name: str, restype, *args):
            pointer = egl.eglGetProcAddress(name.encode())
            if not pointer:
                raise RuntimeError(f"EGL offers no {name}")
            return ctypes.CFUNCTYPE(restype, *args)(pointer)

        self.gen_renderbuffers = fn("glGenRenderbuffers", None, _I, ctypes.POINTER(_U))
        self.delete_renderbuffers = fn("glDeleteRenderbuffers", None, _I, ctypes.POINTER(_U))
        self.bind_renderbuffer = fn("glBindRenderbuffer", None, _U, _U)
        self.storage = fn("glRenderbufferStorageMultisample", None, _U, _I, _U, _I, _I)
        self.gen_framebuffers = fn("glGenFramebuffers", None, _I, ctypes.POINTER(_U))
        self.delete_framebuffers = fn("glDeleteFramebuffers", None, _I, ctypes.POINTER(_U))
        self.bind_framebuffer = fn("glBindFramebuffer", None, _U, _U)
        self.attach = fn("glFramebufferRenderbuffer", None, _U, _U, _U, _U)
        self.status = fn("glCheckFramebufferStatus", _U, _U)
        self.clip_control = fn("glClipControl", None, _U, _U)
        # The readback's (server/gpu/readback.py): what moderngl's read does not expose.
        self.pixel_store = fn("glPixelStorei", None, _U, _I)
        self.get_error = fn("glGetError", _U)


@lru_cache(maxsize=1)
def gl() -> _GL:
    return _GL()


class FloatDepthFramebuffer:
    """A framebuffer of ``color`` (a moderngl renderbuffer) and a DEPTH_COMPONENT32F buffer."""

    def __init__(self, ctx, color, width: int, height: int, samples: int) -> None:
        g = gl()
        self._depth, self._fbo = _U(), _U()
        g.gen_renderbuffers(1, ctypes.byref(self._depth))
        g.bind_renderbuffer(GL_RENDERBUFFER, self._depth.value)
        g.storage(GL_RENDERBUFFER, samples, GL_DEPTH_COMPONENT32F, width, height)
        g.gen_framebuffers(1, ctypes.byref(self._fbo))
        g.bind_framebuffer(GL_FRAMEBUFFER, self._fbo.value)
        g.attach(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, color.glo)
        g.attach(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, self._depth.value)
        status = g.status(GL_FRAMEBUFFER)
        if status != GL_FRAMEBUFFER_COMPLETE:
            self.release()
            raise RuntimeError(f"float depth framebuffer incomplete (status {status:#x})")
        self.fbo = ctx.detect_framebuffer(self._fbo.value)

    def release(self) -> None:
        g = gl()
        if self._fbo.value:
            g.delete_framebuffers(1, ctypes.byref(self._fbo))
            self._fbo = _U()
        if self._depth.value:
            g.delete_renderbuffers(1, ctypes.byref(self._depth))
            self._depth = _U()


class reversed_z_clip:
    """Depth in [0, 1] (not [−1, 1]) for the draws inside; restored afterwards, since clip
    control is context state that every later draw would inherit."""

    def __enter__(self) -> None:
        gl().clip_control(GL_LOWER_LEFT, GL_ZERO_TO_ONE)

    def __exit__(self, *exc) -> None:
        gl().clip_control(GL_LOWER_LEFT, GL_NEGATIVE_ONE_TO_ONE)
