"""`pcc-replay export LOG --mcap OUT`: an LCM log as MCAP that Foxglove and
Lichtblick open without a plugin. One topic per LCM channel whose messages
are pcc types, JSON-encoded with a JSON schema derived from the LCM type
(every field, lossless: integers as integers, doubles as the shortest
decimal that reads back to the same double, non-finite doubles as the
strings "NaN", "Infinity", "-Infinity"); `/pcc/scene` with a
`foxglove.SceneUpdate` (entity `backbone`: a line strip per segment; entity
`target`: the target pose as an arrow along its z axis) of the configuration,
at most 50 times a second of the log, and `/tf` with the `foxglove.FrameTransform` of the base
frame."""
from __future__ import annotations

import json
import math
from typing import Any, Dict, List, Optional, Tuple

import lcm
import numpy as np

from . import ReplayError, scene
from .kinematics import matrix_from_quaternion, quaternion_from_matrix
from .lcmtypes import (actuator_command_t, actuator_state_t, command_t, configuration_t, configuration_target_t,
                       status_t, target_pose_t)

TYPES = (target_pose_t, configuration_t, status_t, actuator_command_t, actuator_state_t, command_t,
         configuration_target_t)
BY_FINGERPRINT = {t._get_packed_fingerprint(): t for t in TYPES}
SCENE_TOPIC = "/pcc/scene"
TF_TOPIC = "/tf"
BASE_FRAME = "base"  # B
WORLD_FRAME = "world"

_INTEGER = {"int8_t", "int16_t", "int32_t", "int64_t", "byte"}
_FLOAT = {"float", "double"}
_NONFINITE = {"NaN": math.nan, "Infinity": math.inf, "-Infinity": -math.inf}


def type_of(data: bytes):
    """The pcc type whose fingerprint starts the payload, or None."""
    return BY_FINGERPRINT.get(data[:8])


def _scalar_schema(typename: str) -> Dict[str, Any]:
    if typename in _INTEGER:
        return {"type": "integer"}
    if typename in _FLOAT:
        return {"oneOf": [{"type": "number"}, {"type": "string", "enum": list(_NONFINITE)}]}
    if typename == "string":
        return {"type": "string"}
    if typename == "boolean":
        return {"type": "boolean"}
    raise ReplayError(f"LCM type {typename} has no JSON schema here")


def json_schema(cls) -> Dict[str, Any]:
    """The JSON schema of an LCM class: its fields in order, arrays nested
    per dimension, each described by the .lcm file's comment."""
    props: Dict[str, Any] = {}
    for name, typename, dims in zip(cls.__slots__, cls.__typenames__, cls.__dimensions__):
        s = _scalar_schema(typename)
        for _ in dims or []:
            s = {"type": "array", "items": s}
        props[name] = s
    return {"title": f"pcc.{cls.__name__}", "type": "object", "properties": props,
            "required": list(cls.__slots__), "additionalProperties": False}


def _encode(v: Any, typename: str) -> Any:
    if isinstance(v, (list, tuple)):
        return [_encode(x, typename) for x in v]
    if typename in _FLOAT:
        f = float(v)
        if math.isnan(f):
            return "NaN"
        if math.isinf(f):
            return "Infinity" if f > 0 else "-Infinity"
        return f
    if typename in _INTEGER:
        return int(v)
    return v


def to_json(msg) -> Dict[str, Any]:
    """Every field of an LCM message, lossless."""
    cls = type(msg)
    return {n: _encode(getattr(msg, n), t) for n, t in zip(cls.__slots__, cls.__typenames__)}


def _decode(v: Any, typename: str) -> Any:
    if isinstance(v, list):
        return [_decode(x, typename) for x in v]
    if typename in _FLOAT:
        return _NONFINITE[v] if isinstance(v, str) else float(v)
    return v


def from_json(cls, d: Dict[str, Any]):
    """The LCM message back from to_json's dict."""
    m = cls()
    for n, t in zip(cls.__slots__, cls.__typenames__):
        setattr(m, n, _decode(d[n], t))
    return m


def _stamp(t_ns: int) -> Dict[str, int]:
    return {"sec": t_ns // 1_000_000_000, "nsec": t_ns % 1_000_000_000}


def _xyz(p) -> Dict[str, float]:
    return {"x": float(p[0]), "y": float(p[1]), "z": float(p[2])}


def _quat(wxyz) -> Dict[str, float]:
    return {"x": float(wxyz[1]), "y": float(wxyz[2]), "z": float(wxyz[3]), "w": float(wxyz[0])}


def scene_update(c, target: Optional[Tuple[List[float], List[float]]], t_ns: int) -> Dict[str, Any]:
    """foxglove.SceneUpdate of one configuration: the backbone (a line strip
    per segment, base frame B) and the target (an arrow along its z axis)."""
    bb = scene.backbone(list(zip(c.theta, c.phi, c.length)))
    identity = {"position": _xyz((0, 0, 0)), "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}
    lines = [{"type": 0, "pose": identity, "thickness": 0.006, "scale_invariant": False,
              "points": [_xyz(p) for p in strip],
              "color": {"r": col[0], "g": col[1], "b": col[2], "a": 1.0}, "colors": [], "indices": []}
             for strip, col in zip(bb.strips, scene.SEGMENT_COLORS)]
    entities = [{"timestamp": _stamp(t_ns), "frame_id": BASE_FRAME, "id": "backbone", "lifetime": _stamp(0),
                 "frame_locked": False, "metadata": [{"key": "status", "value": str(c.status)}],
                 "arrows": [], "cubes": [], "spheres": [], "cylinders": [], "lines": lines, "triangles": [],
                 "texts": [], "models": []}]
    if target is not None:
        p, q = target
        # Foxglove's arrow points along its pose's +x: turn x onto the target's z axis.
        R = matrix_from_quaternion(q) @ np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
        arrow = {"pose": {"position": _xyz(p), "orientation": _quat(quaternion_from_matrix(R))},
                 "shaft_length": 0.03, "shaft_diameter": 0.004, "head_length": 0.01, "head_diameter": 0.01,
                 "color": {"r": 0.84, "g": 0.15, "b": 0.16, "a": 1.0}}
        entities.append({"timestamp": _stamp(t_ns), "frame_id": BASE_FRAME, "id": "target", "lifetime": _stamp(0),
                         "frame_locked": False, "metadata": [], "arrows": [arrow], "cubes": [], "spheres": [],
                         "cylinders": [], "lines": [], "triangles": [], "texts": [], "models": []})
    return {"deletions": [], "entities": entities}


def _foxglove_schema(name: str) -> Dict[str, Any]:
    """A JSON schema naming the foxglove type (Foxglove picks its renderer by
    the schema name; the body documents the fields written here)."""
    return {"title": name, "type": "object"}


def export_mcap(log_path: str, out_path: str, target_channel: str = "PCC_TARGET",
                configuration_channel: str = "PCC_CONFIGURATION",
                scene_hz: float = 50.0) -> Tuple[Dict[str, int], Dict[str, int]]:
    """Writes the MCAP; returns the messages written per topic, and those
    skipped per LCM channel (not pcc types). The scene is written at most
    scene_hz times a second of the log (every LCM message is exported)."""
    from mcap.writer import Writer
    try:
        log = lcm.EventLog(log_path, "r")
    except (IOError, OSError) as e:
        raise ReplayError(f"{log_path}: not an LCM log ({e})")
    counts: Dict[str, int] = {}
    skipped: Dict[str, int] = {}
    with open(out_path, "wb") as f:
        w = Writer(f)
        w.start(profile="", library="pcc-replay")
        schemas: Dict[Any, int] = {}
        channels: Dict[str, int] = {}

        def channel(topic: str, schema_name: str, schema: Dict[str, Any]) -> int:
            if topic not in channels:
                if schema_name not in schemas:
                    schemas[schema_name] = w.register_schema(name=schema_name, encoding="jsonschema",
                                                             data=json.dumps(schema).encode())
                channels[topic] = w.register_channel(topic=topic, message_encoding="json",
                                                     schema_id=schemas[schema_name])
            return channels[topic]

        def write(topic: str, t_ns: int, body: Dict[str, Any], schema_name: str, schema: Dict[str, Any]):
            cid = channel(topic, schema_name, schema)
            w.add_message(channel_id=cid, log_time=t_ns, publish_time=t_ns, sequence=counts.get(topic, 0),
                          data=json.dumps(body, allow_nan=False).encode())
            counts[topic] = counts.get(topic, 0) + 1

        target = None
        wrote_tf = False
        last_scene_ns = None
        for ev in log:
            cls = type_of(ev.data)
            if cls is None:
                skipped[ev.channel] = skipped.get(ev.channel, 0) + 1
                continue
            try:
                m = cls.decode(ev.data)
            except ValueError:
                skipped[ev.channel] = skipped.get(ev.channel, 0) + 1
                continue
            t_ns = int(ev.timestamp) * 1000
            write(ev.channel, t_ns, to_json(m), f"pcc.{cls.__name__}", json_schema(cls))
            if not wrote_tf:
                tf = {"timestamp": _stamp(t_ns), "parent_frame_id": WORLD_FRAME, "child_frame_id": BASE_FRAME,
                      "translation": _xyz((0, 0, 0)), "rotation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}
                write(TF_TOPIC, t_ns, tf, "foxglove.FrameTransform", _foxglove_schema("foxglove.FrameTransform"))
                wrote_tf = True
            if cls is target_pose_t and ev.channel == target_channel:
                target = (list(m.position), list(m.orientation))
            if cls is configuration_t and ev.channel == configuration_channel and (
                    last_scene_ns is None or t_ns - last_scene_ns >= 1e9 / scene_hz):
                last_scene_ns = t_ns
                write(SCENE_TOPIC, t_ns, scene_update(m, target, t_ns), "foxglove.SceneUpdate",
                      _foxglove_schema("foxglove.SceneUpdate"))
        w.finish()
    log.close()
    return counts, skipped
