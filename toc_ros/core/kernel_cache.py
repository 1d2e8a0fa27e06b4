"""numba's on-disk cache of the package's compiled kernels, keyed on all their source files.

numba keys a cached function on its own source file only, so a kernel that calls kernels of
other files would keep their old code after those files change. The cache locators here
stamp each kernel of the files in `KERNEL_FILES` (the arm's terms and the plant) with the
modification times and sizes of all of those files: a change to any of them recompiles
them all. `install` puts the locators ahead of numba's own (once per process); the kernel
modules call it before they define their kernels. Where numba's locator list is not found,
numba's own per-file keys apply.
"""

from __future__ import annotations

import os
from pathlib import Path

from numba.core import caching

CORE = Path(__file__).resolve().parent
KERNEL_FILES = tuple(sorted({CORE / "model" / "arm_scalar.py", *(CORE / "plant").glob("*.py")}))


def kernels_stamp() -> tuple[tuple[float, int], ...]:
    """(modification time, size) of every file in `KERNEL_FILES`."""
    out = []
    for path in KERNEL_FILES:
        st = os.stat(path)
        out.append((st.st_mtime, st.st_size))
    return tuple(out)


class AllKernelFiles:
    """Mixin for a numba cache locator: only the functions of `KERNEL_FILES`, stamped with
    `kernels_stamp`."""

    @classmethod
    def from_function(cls, py_func, py_file):
        if Path(py_file).resolve() not in KERNEL_FILES:
            return None
        return super().from_function(py_func, py_file)

    def get_source_stamp(self):
        return kernels_stamp()


LOCATORS = tuple(type(f"Kernel{base.__name__}", (AllKernelFiles, base), {})
                 for base in (caching.UserProvidedCacheLocator, caching.InTreeCacheLocator,
                              caching.UserWideCacheLocator))


def install() -> None:
    """Put `LOCATORS` first in numba's list of cache locators (no-op when already there)."""
    classes = getattr(caching.CacheImpl, "_locator_classes", None)
    if isinstance(classes, list) and LOCATORS[0] not in classes:
        classes[:0] = LOCATORS
