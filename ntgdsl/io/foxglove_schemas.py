"""JSON Schemas of the Foxglove message types that ntg logs write.

Foxglove recognises its types only by exact schema *name* (``foxglove.SceneUpdate``, …) and
reads the fields by name, so these follow the JSON Schemas published in the npm package
``@foxglove/schemas`` (folder ``jsonschema/``, MIT licence; generated from
github.com/foxglove/foxglove-sdk): the same titles, field names, types and ``required``
lists, written out here from small building blocks. Two newer, optional fields of the
published files (``message_id``, ``lineage``) are left out: the viewer ignores them and ntg
never sets them.

Like the published files these declare no ``$schema``; a validator's default (JSON Schema
Draft 2020-12) applies. Every schema is self-contained (no ``$ref``), which is what an MCAP
``jsonschema`` schema record needs.

Times are ``{"sec": int >= 0, "nsec": int in [0, 1e9)}``; colours are RGBA in [0, 1];
a quaternion ``{x, y, z, w}`` with ``w = 1`` is the identity (a zero quaternion is invalid).
"""

from __future__ import annotations

from typing import Any

Schema = dict[str, Any]

_COMMENT = "Follows @foxglove/schemas (jsonschema/, MIT); written for ntg"


# --------------------------------------------------------------------------- building blocks


def _obj(
    title: str | None, description: str, properties: dict[str, Schema], required: list[str] | None = None
) -> Schema:
    s: Schema = {}
    if title:
        s["title"] = title
    s["description"] = description
    s["type"] = "object"
    s["properties"] = properties
    s["required"] = list(properties) if required is None else required
    return s


def _num(description: str) -> Schema:
    return {"type": "number", "description": description}


def _int(description: str, minimum: int | None = 0) -> Schema:
    s: Schema = {"type": "integer", "description": description}
    if minimum is not None:
        s["minimum"] = minimum
    return s


def _str(description: str) -> Schema:
    return {"type": "string", "description": description}


def _bool(description: str) -> Schema:
    return {"type": "boolean", "description": description}


def _array(items: Schema, description: str) -> Schema:
    return {"type": "array", "items": items, "description": description}


def _enum(title: str, description: str, values: list[tuple[str, int, str]]) -> Schema:
    return {
        "title": title,
        "description": description,
        "oneOf": [{"title": name, "const": value, "description": desc} for name, value, desc in values],
    }


def time_schema(description: str) -> Schema:
    """A timestamp ``{sec, nsec}`` (the published files list no required keys for it)."""
    return {
        "type": "object",
        "title": "time",
        "properties": {
            "sec": {"type": "integer", "minimum": 0},
            "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999},
        },
        "description": description,
    }


def duration_schema(description: str) -> Schema:
    """A duration ``{sec, nsec}`` (sec may be negative)."""
    return {
        "type": "object",
        "title": "duration",
        "properties": {
            "sec": {"type": "integer"},
            "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999},
        },
        "description": description,
    }


def vector3(description: str = "Point denoting position in 3D space") -> Schema:
    """foxglove.Vector3."""
    return _obj(
        "foxglove.Vector3",
        description,
        {"x": _num("x coordinate length"), "y": _num("y coordinate length"), "z": _num("z coordinate length")},
    )


def point3(description: str = "A point representing a position in 3D space") -> Schema:
    """foxglove.Point3."""
    return _obj(
        "foxglove.Point3",
        description,
        {"x": _num("x coordinate position"), "y": _num("y coordinate position"), "z": _num("z coordinate position")},
    )


def quaternion(description: str = "Quaternion denoting orientation in 3D space") -> Schema:
    """foxglove.Quaternion."""
    return _obj(
        "foxglove.Quaternion",
        description,
        {"x": _num("x value"), "y": _num("y value"), "z": _num("z value"), "w": _num("w value")},
    )


def pose(description: str) -> Schema:
    """foxglove.Pose."""
    return _obj("foxglove.Pose", description, {"position": vector3(), "orientation": quaternion()})


def color(description: str = "A color in RGBA format") -> Schema:
    """foxglove.Color."""
    return _obj(
        "foxglove.Color",
        description,
        {
            "r": _num("Red value between 0 and 1"),
            "g": _num("Green value between 0 and 1"),
            "b": _num("Blue value between 0 and 1"),
            "a": _num("Alpha value between 0 and 1"),
        },
    )


def key_value_pair() -> Schema:
    """foxglove.KeyValuePair."""
    return _obj(
        "foxglove.KeyValuePair", "A key with its associated value", {"key": _str("Key"), "value": _str("Value")}
    )


def _indices() -> Schema:
    return _array(
        {"type": "integer", "minimum": 0},
        "Indices into the `points` and `colors` attribute arrays; empty means no indexing",
    )


# --------------------------------------------------------------------------- primitives


def arrow_primitive() -> Schema:
    """foxglove.ArrowPrimitive."""
    return _obj(
        "foxglove.ArrowPrimitive",
        "A primitive representing an arrow",
        {
            "pose": pose("Position of the arrow's tail and orientation of the arrow (identity: +x)"),
            "shaft_length": _num("Length of the arrow shaft"),
            "shaft_diameter": _num("Diameter of the arrow shaft"),
            "head_length": _num("Length of the arrow head"),
            "head_diameter": _num("Diameter of the arrow head"),
            "color": color("Color of the arrow"),
        },
    )


def cube_primitive() -> Schema:
    """foxglove.CubePrimitive."""
    return _obj(
        "foxglove.CubePrimitive",
        "A primitive representing a cube or rectangular prism",
        {
            "pose": pose("Position of the center of the cube and orientation of the cube"),
            "size": vector3("Size of the cube along each axis"),
            "color": color("Color of the cube"),
        },
    )


def sphere_primitive() -> Schema:
    """foxglove.SpherePrimitive."""
    return _obj(
        "foxglove.SpherePrimitive",
        "A primitive representing a sphere or ellipsoid",
        {
            "pose": pose("Position of the center of the sphere and orientation of the sphere"),
            "size": vector3("Size (diameter) of the sphere along each axis"),
            "color": color("Color of the sphere"),
        },
    )


def cylinder_primitive() -> Schema:
    """foxglove.CylinderPrimitive."""
    return _obj(
        "foxglove.CylinderPrimitive",
        "A primitive representing a cylinder, elliptic cylinder, or truncated cone",
        {
            "pose": pose(
                "Position of the center of the cylinder and orientation of the cylinder; flat faces normal to z"
            ),
            "size": vector3("Size of the cylinder's bounding box"),
            "bottom_scale": _num(
                "0-1, ratio of the diameter of the cylinder's bottom face (min z) to the bottom of the bounding box"
            ),
            "top_scale": _num(
                "0-1, ratio of the diameter of the cylinder's top face (max z) to the top of the bounding box"
            ),
            "color": color("Color of the cylinder"),
        },
    )


def line_primitive() -> Schema:
    """foxglove.LinePrimitive."""
    return _obj(
        "foxglove.LinePrimitive",
        "A primitive representing a series of points connected by lines",
        {
            "type": _enum(
                "foxglove.LineType",
                "Drawing primitive to use for lines",
                [
                    ("LINE_STRIP", 0, "Connected line segments: 0-1, 1-2, ..., (n-1)-n"),
                    ("LINE_LOOP", 1, "Closed polygon: 0-1, 1-2, ..., (n-1)-n, n-0"),
                    ("LINE_LIST", 2, "Individual line segments: 0-1, 2-3, 4-5, ..."),
                ],
            ),
            "pose": pose("Origin of lines relative to reference frame"),
            "thickness": _num("Line thickness"),
            "scale_invariant": _bool("Whether `thickness` is in screen pixels (true) or world units (false)"),
            "points": _array(point3(), "Points along the line"),
            "color": color("Solid color to use for the whole line. Ignored if `colors` is non-empty."),
            "colors": _array(color(), "Per-point colors (if non-empty, must have the same length as `points`)."),
            "indices": _indices(),
        },
    )


def triangle_list_primitive() -> Schema:
    """foxglove.TriangleListPrimitive."""
    return _obj(
        "foxglove.TriangleListPrimitive",
        "A primitive representing a set of triangles or a surface tiled by triangles",
        {
            "pose": pose("Origin of triangles relative to reference frame"),
            "points": _array(
                point3(), "Vertices to use for triangles, interpreted as a list of triples (0-1-2, 3-4-5, ...)"
            ),
            "color": color("Solid color to use for the whole shape. Ignored if `colors` is non-empty."),
            "colors": _array(color(), "Per-vertex colors (if specified, must have the same length as `points`)."),
            "indices": _indices(),
        },
    )


def text_primitive() -> Schema:
    """foxglove.TextPrimitive."""
    return _obj(
        "foxglove.TextPrimitive",
        "A primitive representing a text label",
        {
            "pose": pose("Position of the center of the text box and orientation of the text"),
            "billboard": _bool(
                "Whether the text should respect `pose.orientation` (false) or always face the camera (true)"
            ),
            "font_size": _num("Font size (height of one line of text)"),
            "scale_invariant": _bool("Whether `font_size` is in screen pixels (true) or world units (false)"),
            "color": color("Color of the text"),
            "text": _str("Text"),
        },
    )


def model_primitive() -> Schema:
    """foxglove.ModelPrimitive."""
    return _obj(
        "foxglove.ModelPrimitive",
        "A primitive representing a 3D model file loaded from an external URL or embedded data",
        {
            "pose": pose("Origin of model relative to reference frame"),
            "scale": vector3("Scale factor to apply to the model along each axis"),
            "color": color("Solid color to use for the whole model if `override_color` is true."),
            "override_color": _bool("Whether to use `color` instead of any materials embedded in the model"),
            "url": _str("URL pointing to model file. One of `url` or `data` should be non-empty."),
            "media_type": _str("Media type of embedded model (e.g. `model/gltf-binary`)"),
            "data": {
                "type": "string",
                "contentEncoding": "base64",
                "description": "Embedded model. One of `url` or `data` should be non-empty.",
            },
        },
    )


# --------------------------------------------------------------------------- message types


def frame_transform() -> Schema:
    """foxglove.FrameTransform."""
    return _obj(
        "foxglove.FrameTransform",
        "A transform between two reference frames in 3D space (translation applied first, then rotation)",
        {
            "timestamp": time_schema("Timestamp of transform"),
            "parent_frame_id": _str("Name of the parent frame"),
            "child_frame_id": _str("Name of the child frame"),
            "translation": vector3("Position of the child frame's origin in the parent frame"),
            "rotation": quaternion("Orientation of the child frame in the parent frame"),
        },
    )


def frame_transforms() -> Schema:
    """foxglove.FrameTransforms."""
    return _obj(
        "foxglove.FrameTransforms",
        "An array of FrameTransform messages",
        {"transforms": _array(frame_transform(), "Array of transforms")},
    )


def scene_entity_deletion() -> Schema:
    """foxglove.SceneEntityDeletion."""
    return _obj(
        "foxglove.SceneEntityDeletion",
        "Command to remove previously published entities",
        {
            "timestamp": time_schema(
                "Timestamp of the deletion. Only matching entities earlier than this timestamp will be deleted."
            ),
            "type": _enum(
                "foxglove.SceneEntityDeletionType",
                "Type of deletion action to perform",
                [
                    ("MATCHING_ID", 0, "Delete the existing entity on the same topic that has the provided `id`"),
                    ("ALL", 1, "Delete all existing entities on the same topic"),
                ],
            ),
            "id": _str("Identifier which must match if `type` is `MATCHING_ID`."),
        },
    )


def scene_entity() -> Schema:
    """foxglove.SceneEntity."""
    return _obj(
        "foxglove.SceneEntity",
        "A visual element in a 3D scene, made of primitives sharing one frame",
        {
            "timestamp": time_schema("Timestamp of the entity"),
            "frame_id": _str("Frame of reference"),
            "id": _str("Identifier for the entity; replaces any prior entity on the same topic with the same `id`"),
            "lifetime": duration_schema(
                "Time after `timestamp` at which the entity is removed; zero: until replaced or deleted"
            ),
            "frame_locked": _bool(
                "Whether the entity follows `frame_id` as it moves (true) or keeps its place in the fixed frame (false)"
            ),
            "metadata": _array(
                key_value_pair(), "Additional user-provided metadata associated with the entity. Keys must be unique."
            ),
            "arrows": _array(arrow_primitive(), "Arrow primitives"),
            "cubes": _array(cube_primitive(), "Cube primitives"),
            "spheres": _array(sphere_primitive(), "Sphere primitives"),
            "cylinders": _array(cylinder_primitive(), "Cylinder primitives"),
            "lines": _array(line_primitive(), "Line primitives"),
            "triangles": _array(triangle_list_primitive(), "Triangle list primitives"),
            "texts": _array(text_primitive(), "Text primitives"),
            "models": _array(model_primitive(), "Model primitives"),
        },
    )


def scene_update() -> Schema:
    """foxglove.SceneUpdate."""
    return _obj(
        "foxglove.SceneUpdate",
        "An update to the entities displayed in a 3D scene",
        {
            "deletions": _array(scene_entity_deletion(), "Scene entities to delete"),
            "entities": _array(scene_entity(), "Scene entities to add or replace"),
        },
    )


def location_fix() -> Schema:
    """foxglove.LocationFix."""
    covariance = {
        **_array(_num("Covariance entry"), "Position covariance (m^2), East-North-Up, row-major"),
        "minItems": 9,
    }
    kinds = [("UNKNOWN", 0, "Unknown"), ("APPROXIMATED", 1, "Approximated"), ("DIAGONAL_KNOWN", 2, "Per-axis")]
    return _obj(
        "foxglove.LocationFix",
        "A navigation satellite fix for any Global Navigation Satellite System",
        {
            "timestamp": time_schema("Timestamp of the message"),
            "frame_id": _str("Frame for the sensor (the fix is at the origin of the frame)"),
            "latitude": _num("Latitude in degrees"),
            "longitude": _num("Longitude in degrees"),
            "altitude": _num("Altitude in meters"),
            "position_covariance": {**covariance, "maxItems": 9},
            "position_covariance_type": _enum(
                "foxglove.PositionCovarianceType", "Type of position_covariance", [*kinds, ("KNOWN", 3, "Known")]
            ),
        },
    )


def log() -> Schema:
    """foxglove.Log."""
    return _obj(
        "foxglove.Log",
        "A log message",
        {
            "timestamp": time_schema("Timestamp of log message"),
            "level": _enum(
                "foxglove.LogLevel",
                "Log level",
                [
                    ("UNKNOWN", 0, "Unknown log level"),
                    ("DEBUG", 1, "Debug log level"),
                    ("INFO", 2, "Info log level"),
                    ("WARNING", 3, "Warning log level"),
                    ("ERROR", 4, "Error log level"),
                    ("FATAL", 5, "Fatal log level"),
                ],
            ),
            "message": _str("Log message"),
            "name": _str("Process or node name"),
            "file": _str("Filename"),
            "line": _int("Line number in the file"),
        },
    )


_BUILDERS = {
    "foxglove.ArrowPrimitive": arrow_primitive,
    "foxglove.Color": color,
    "foxglove.CubePrimitive": cube_primitive,
    "foxglove.CylinderPrimitive": cylinder_primitive,
    "foxglove.FrameTransform": frame_transform,
    "foxglove.FrameTransforms": frame_transforms,
    "foxglove.KeyValuePair": key_value_pair,
    "foxglove.LinePrimitive": line_primitive,
    "foxglove.LocationFix": location_fix,
    "foxglove.Log": log,
    "foxglove.ModelPrimitive": model_primitive,
    "foxglove.Point3": point3,
    "foxglove.Pose": lambda: pose("A position and orientation for an object or reference frame in 3D space"),
    "foxglove.Quaternion": quaternion,
    "foxglove.SceneEntity": scene_entity,
    "foxglove.SceneEntityDeletion": scene_entity_deletion,
    "foxglove.SceneUpdate": scene_update,
    "foxglove.SpherePrimitive": sphere_primitive,
    "foxglove.TextPrimitive": text_primitive,
    "foxglove.TriangleListPrimitive": triangle_list_primitive,
    "foxglove.Vector3": vector3,
}


def foxglove_schema(name: str) -> Schema:
    """The JSON Schema of a Foxglove type by its published name (``foxglove.SceneUpdate``).

    Raises
    ------
    KeyError
        Naming the known types.
    """
    try:
        build = _BUILDERS[name]
    except KeyError:
        raise KeyError(f"unknown Foxglove schema '{name}' (known: {', '.join(sorted(_BUILDERS))})") from None
    s = build()  # a fresh dict each call
    s["$comment"] = _COMMENT
    return s


FOXGLOVE_SCHEMA_NAMES: tuple[str, ...] = tuple(sorted(_BUILDERS))
"""Names :func:`foxglove_schema` knows."""
