"""Topic names and JSON schemas of the run log (``docs/flightlog.md`` has the tables).

Poses, transforms and events use the Foxglove well-known protobuf schemas
(``foxglove.PoseInFrame``, ``foxglove.FrameTransform``, ``foxglove.Log``) so that Foxglove
opens the file with no custom decoder; everything else is a JSON channel with the schema
below. All times in payloads are **sim time**; the MCAP ``log_time`` is sim time in
nanoseconds (the project's only clock, docs/architecture.md, principle 2).

Conventions: world frame NED (``frame_id = "ned"``), body FRD, quaternions ``[w, x, y, z]``
in the JSON payloads (the Foxglove messages carry their own ``x, y, z, w`` fields).
"""

from __future__ import annotations

from typing import Any

FRAME_NED = "ned"
FRAME_WORLD_ENU = "world"  # z-up display frame for Foxglove's 3D panel; parent of "ned"


def truth_topic(veh: str) -> str:
    return f"/world/{veh}/truth"


def truth_twist_topic(veh: str) -> str:
    return f"/world/{veh}/truth/twist"


def tf_topic(veh: str) -> str:
    return f"/world/{veh}/tf"


TF_STATIC_TOPIC = "/world/tf"


def mocap_topic(body: str) -> str:
    return f"/mocap/{body}/pose"


def mocap_tracking_topic(body: str) -> str:
    return f"/mocap/{body}/tracking"


def telemetry_topic(veh: str) -> str:
    return f"/fcu/{veh}/telemetry"


def setpoint_topic(veh: str) -> str:
    return f"/fcc/{veh}/setpoint"


def status_topic(veh: str) -> str:
    return f"/fcc/{veh}/status"


EVENTS_TOPIC = "/events"
PROVENANCE_TOPIC = "/provenance"
ITERATION_TOPIC = "/iteration"

_VEC3 = {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3}
_QUAT = {"type": "array", "items": {"type": "number"}, "minItems": 4, "maxItems": 4,
         "description": "[w, x, y, z], body FRD -> world NED"}
_T = {"type": "number", "description": "sim time, s"}


def _obj(title: str, props: dict[str, Any], required: list[str],
         open_: bool = True) -> dict[str, Any]:
    return {"title": title, "type": "object", "properties": props, "required": required,
            "additionalProperties": open_}


TRUTH_TWIST = _obj("learnfly.TruthTwist", {
    "t": _T,
    "velocity": {**_VEC3, "description": "m/s, world NED"},
    "rates": {**_VEC3, "description": "rad/s, body FRD"},
    "quaternion": _QUAT,
    "on_ground": {"type": "boolean"},
    "armed": {"type": "boolean"},
}, ["t", "velocity", "rates"])

MOCAP_TRACKING = _obj("learnfly.MocapTracking", {
    "t": {**_T, "description": "capture time of the first frame in the new state, s"},
    "valid": {"type": "boolean"},
}, ["t", "valid"])

TELEMETRY = _obj("learnfly.FcuTelemetry", {
    "t": _T,
    "position": {**_VEC3, "description": "estimated local position, m, NED"},
    "velocity": {**_VEC3, "description": "estimated local velocity, m/s, NED"},
    "quaternion": _QUAT,
    "mode": {"type": "string", "description": "PX4 flight mode"},
    "armed": {"type": "boolean"},
    "landed": {"type": "boolean"},
}, ["t"])

SETPOINT = _obj("learnfly.Setpoint", {
    "t": {**_T, "description": "sim time the set-point was sent"},
    "j": {"type": "integer", "description": "ILC trial (iteration) of its table; -1: none"},
    "k": {"type": "integer", "description": "sample k of the table U_j; -1: none"},
    "position": {**_VEC3, "description": "applied position set-point, m, NED"},
}, ["t", "j", "k", "position"], open_=False)

STATUS = _obj("learnfly.FccStatus", {"t": _T}, ["t"])

ITERATION = _obj("learnfly.Iteration", {
    "t": _T,
    "j": {"type": "integer", "description": "ILC trial (iteration) index"},
    "phase": {"type": "string", "enum": ["start", "stop"]},
    "Y_d": {"description": "reference, samples x axes, m NED"},
    "U_j": {"description": "set-point table of this trial, samples x axes, m NED"},
    "t_ilc": {"type": "number", "description": "sample time of the tables, s"},
    "model": {"description": "identified/learning model used for the update"},
}, ["t", "j", "phase"])

PROVENANCE = _obj("learnfly.Provenance", {
    "t": _T,
    "project_version": {"type": "string"},
    "git_revision": {"type": ["string", "null"], "description": "commit, if known"},
    "mission_file": {"type": ["string", "null"], "description": "path of the mission file"},
    "mission_text": {"type": ["string", "null"], "description": "the mission file as flown"},
    "vehicles": {"type": "object", "description": "per vehicle: file, profile, text, PX4 "
                 "parameters as flown"},
}, ["t", "project_version"])
