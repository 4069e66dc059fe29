"""Deprecated: the tablet moved to :mod:`empc_core.tablet` (a web page of its own).

``from empc_core.viz.tablet import TabletResponder, TabletOptions`` keeps working and warns;
import them from :mod:`empc_core.tablet` instead.
"""

from __future__ import annotations

import warnings

from ..tablet import TabletOptions, TabletResponder

__all__ = ["TabletOptions", "TabletResponder"]

warnings.warn("empc_core.viz.tablet is deprecated: import TabletResponder and TabletOptions from empc_core.tablet",
              DeprecationWarning, stacklevel=2)
