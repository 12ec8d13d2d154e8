"""What every table of the mission schema shares: the strict pydantic base and the [x, y] vector."""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import BaseModel, BeforeValidator, ConfigDict


def _vec2(value: Any) -> Any:
    """Accept ``[x, y]`` only; anything else is a clear error."""
    if isinstance(value, (list, tuple)):
        if len(value) != 2:
            raise ValueError(f"expected [x, y] (2 numbers), got {len(value)} values {list(value)!r}")
        return tuple(value)
    raise ValueError(f"expected [x, y] (2 numbers), got {value!r}")


Vec2 = Annotated[tuple[float, float], BeforeValidator(_vec2)]
"""A 2-D vector [x, y] of finite numbers."""


class Table(BaseModel):
    """A mission table: unknown keys are errors, numbers finite, types strict, values frozen."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True, strict=True)
