"""OpenGL contexts and the process settings a render process needs."""

from __future__ import annotations

import moderngl

_blas_limit = None


def pin_blas() -> None:
    """Limit BLAS to one thread for the life of the process: OpenBLAS threads
    fight llvmpipe's for the same cores (FIELD-NOTES: 19 ms median and 44 ms
    p90 with two BLAS threads against 11 ms with one)."""
    global _blas_limit
    if _blas_limit is None:
        from threadpoolctl import threadpool_limits
        _blas_limit = threadpool_limits(limits=1, user_api="blas")


def headless_context() -> moderngl.Context:
    """A standalone GL 3.3+ context through EGL (no display needed).

    ``backend="egl"`` matters: without it moderngl tries X11 and fails headless."""
    pin_blas()
    try:
        return moderngl.create_standalone_context(require=330, backend="egl")
    except Exception as exc:   # moderngl raises plain Exception with the EGL reason
        raise RuntimeError(f"cannot create a headless OpenGL context through EGL: {exc}") from None
