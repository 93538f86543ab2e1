"""SciPy for the modal analysis, an optional dependency (the ``modes``
extra, left out of the runtime-only install for its size): imported here
once, so that without it ``kanechain modes`` says in one line what to
install instead of showing a traceback."""

from __future__ import annotations

from ..derivation.model import ModelError

try:
    from scipy import linalg
    from scipy.optimize import least_squares, nnls
    from scipy.spatial.transform import Rotation
except ModuleNotFoundError:
    raise ModelError("modes", "needs SciPy, which the runtime-only install leaves out: "
                              "pip install \"kanechain[modes]\" (make test installs it)") from None

__all__ = ["Rotation", "least_squares", "linalg", "nnls"]
