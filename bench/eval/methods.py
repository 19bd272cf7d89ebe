"""Deprecated home of the method contract; import it from :mod:`bench.eval.contract`.

Policy plugins written before the harness moved to :mod:`bench.harness` import
``MethodContext`` from here; these names stay importable, with a DeprecationWarning, for one
release. The method lookup (``make_controller``, ``resolve_methods``, the method sets) is the
harness's: :mod:`bench.harness.methods`.
"""

from __future__ import annotations

import warnings

from bench.eval.contract import MethodContext, OpenLoopRetargeting, training_keypoints

warnings.warn(
    "bench.eval.methods is deprecated: import MethodContext, OpenLoopRetargeting and "
    "training_keypoints from bench.eval.contract (the method lookup is bench.harness.methods)",
    DeprecationWarning,
    stacklevel=2,
)

__all__ = ["MethodContext", "OpenLoopRetargeting", "training_keypoints"]
