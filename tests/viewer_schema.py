"""What the JSON Schema reader of Foxglove and Lichtblick accepts (shared by the log tests)."""

from __future__ import annotations

from typing import Any


def viewer_accepts(schema: dict[str, Any], where: str) -> None:
    """The rules of the JSON Schema reader in Foxglove/Lichtblick (mcap-support parseJsonSchema): objects
    with properties; each field a single type among boolean/string/number/integer/object/array, or a
    oneOf of numeric constants (enums); strings plain or base64; array items of one such type."""
    assert schema.get("type") == "object" and isinstance(schema.get("properties"), dict), where
    for name, f in schema["properties"].items():
        at = f"{where}.{name}"
        if isinstance(f.get("oneOf"), list):
            assert all(isinstance(a.get("const"), (int, float)) for a in f["oneOf"]), at
            continue
        t = f.get("type")
        assert isinstance(t, str), f"{at}: type must be one name, got {t!r}"
        if t == "string":
            assert f.get("contentEncoding") in (None, "base64"), at
        elif t == "object":
            viewer_accepts(f, at)
        elif t == "array":
            it = f["items"].get("type")
            assert it in ("boolean", "string", "number", "integer", "object"), at
            if it == "object":
                viewer_accepts(f["items"], at + "[]")
            if it == "string":
                assert "contentEncoding" not in f["items"], at
        else:
            assert t in ("boolean", "number", "integer"), at
