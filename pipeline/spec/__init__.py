"""Stage 1: read and validate a study spec (TOML).

``load.py`` orchestrates; ``keys.py`` reads the document and checks keys, ``parameters.py``
the parameter tables, [sweep] and [dispersions], ``tables.py`` [study], [traces],
[requirements] and [verify], ``designs.py`` the sampler, [[correlation]] and the design
tables; ``checks.py`` checks what the values make together. ``study.py`` holds the
dataclasses (``Spec``), ``dispersions.py`` a parameter's distribution, ``joint.py`` the
joint distribution, ``box.py`` the dispersions' box, ``document.py`` the resolved spec
a store freezes, ``unjudged.py`` the requirements some runs leave unjudged.
"""

from pipeline.errors import SpecError
from pipeline.spec.load import load_spec
from pipeline.spec.study import Spec

__all__ = ["Spec", "SpecError", "load_spec"]
