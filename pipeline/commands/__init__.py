"""Stage 5: one module per CLI command."""

from typing import Callable

Print = Callable[[str], None]  # where a command writes its lines (print, or a test's collector)
