"""JSON the way every reader parses it: a non-finite number is ``null``.

Python's ``json`` writes ``NaN`` and ``Infinity``, which are not JSON: JavaScript's
``JSON.parse``, jq and strict parsers reject or mangle them.  The summaries, reports and
metrics icedock writes go through :func:`dumps`.
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np


def finite(value: Any) -> Any:
    """``value`` with every non-finite float (at any depth, numpy's too) replaced by None."""
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite(v) for v in value]
    return value


def dumps(value: Any, **kwargs: Any) -> str:
    """:func:`json.dumps` of :func:`finite` ``value`` (``allow_nan`` off: none is left)."""
    return json.dumps(finite(value), allow_nan=False, **kwargs)
