"""Values fit for strict JSON (``allow_nan=False``): the one sanitizer of the ``--json`` output and the reports."""

from __future__ import annotations

import math
from typing import Any


def json_safe(v: Any) -> Any:
    """``v`` with every non-finite float replaced by ``None`` (JSON has no inf or NaN) and numpy scalars made
    Python ones, recursively through dicts, lists and tuples (tuples become lists)."""
    if hasattr(v, "item") and not isinstance(v, (list, dict, str, tuple)):
        v = v.item()  # a numpy scalar
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, dict):
        return {k: json_safe(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [json_safe(x) for x in v]
    return v
