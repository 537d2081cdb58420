"""Give memory the process no longer uses back to the operating system.

glibc's allocator keeps freed blocks of the sizes a banded solve allocates (its mmap threshold
rises to the largest block freed), so after a long solve the process holds the factors' pages
while it writes the files.  ``malloc_trim`` returns them; elsewhere (not glibc) this does nothing.
"""

from __future__ import annotations

__all__ = ["release_memory"]

_libc = None


def release_memory() -> bool:
    """``malloc_trim(0)`` where the C library has it; whether it returned any memory."""
    global _libc
    if _libc is None:
        import ctypes  # noqa: PLC0415 - only long programs call this: no import cost for the others
        import ctypes.util  # noqa: PLC0415

        try:
            _libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
            _libc.malloc_trim.argtypes = [ctypes.c_size_t]
            _libc.malloc_trim.restype = ctypes.c_int
        except (OSError, AttributeError):
            _libc = False
    if not _libc:
        return False
    return bool(_libc.malloc_trim(0))
