"""One lock that keeps imports and loads of compiled code apart from threadpoolctl's scans.

A scan of the loaded libraries (``dl_iterate_phdr``) holds the dynamic
loader's lock while it calls back into Python; an import of an extension
module holds the GIL while ``dlopen`` waits for that lock. At the same moment
the two wait on each other for ever: seen at numba 0.62, whose kernel load
from its cache imports extension modules, while the study pinned BLAS.
"""

import threading

LOADING = threading.RLock()
"""Held around every import or load of compiled code in a thread, and every threadpoolctl scan."""
