"""The optional CHOLMOD import (scikit-sparse, the "fast" extra), shared by the solver back-ends."""
from __future__ import annotations

import warnings

try:  # optional fast path
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        from sksparse import cholmod
    HAVE_CHOLMOD = True
except Exception:  # pragma: no cover - depends on the environment
    cholmod = None
    HAVE_CHOLMOD = False
