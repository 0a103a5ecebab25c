"""Topic names and JSON schemas of the run log (``docs/flightlog.md`` has the tables).

Poses, transforms and events use the Foxglove well-known protobuf schemas
(``foxglove.PoseInFrame``, ``foxglove.FrameTransform``, ``foxglove.Log``) so that Foxglove
opens the file with no custom decoder; everything else is a JSON channel with the schema
below. All times in payloads are **sim time**; the MCAP ``log_time`` is sim time in
nanoseconds (the project's only clock, docs/architecture.md, principle 2).

Conventions: world frame NED (``frame_id = "ned"``), body FRD, quaternions ``[w, x, y, z]``
in the JSON payloads (the Foxglove messages carry their own ``x, y, z, w`` fields); ``j`` is
the ILC trial, ``k`` the sample of a set-point table; ``null`` means "not set".

Every JSON schema lists each field with its type, unit and meaning and which are required;
``additionalProperties: false`` where the set of fields is fixed (the controller internals
of the FCC status and the learner parameters stay open). ``tests/gcs/flightlog/test_schemas.py``
validates every message of a real run against them; add a field here when a producer gains
one.
"""

from __future__ import annotations

from typing import Any

from learnfly import plugins
from learnfly.px4 import LandedState, NavState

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

DRAFT = "https://json-schema.org/draft/2020-12/schema"
_NUM = {"type": "number"}
_VEC3 = {"type": "array", "items": _NUM, "minItems": 3, "maxItems": 3}
_QUAT = {"type": "array", "items": _NUM, "minItems": 4, "maxItems": 4,
         "description": "[w, x, y, z], body FRD -> world NED"}
_T = {"type": "number", "minimum": 0, "description": "sim time, s"}
_V = {"type": "integer", "description": "version of the Zenoh JSON message it came from "
      "(spawned runs only)"}
_TABLE = {"type": "array", "minItems": 1,
          "items": {"type": "array", "items": _NUM, "minItems": 2, "maxItems": 2},
          "description": "samples k x axes (North, East), m NED"}


def _null(s: dict[str, Any], description: str | None = None) -> dict[str, Any]:
    """``s`` or null ("not set")."""
    t = s["type"] if isinstance(s["type"], list) else [s["type"]]
    out = {**s, "type": [*t, "null"]}
    if description:
        out["description"] = description
    return out


def _obj(title: str, props: dict[str, Any], required: list[str] | None = None,
         closed: bool = True, description: str = "") -> dict[str, Any]:
    """An object schema; every property is required unless ``required`` says otherwise."""
    out = {"$schema": DRAFT, "title": title, "type": "object", "properties": props,
           "required": list(props) if required is None else required,
           "additionalProperties": not closed}
    if description:
        out["description"] = description
    return out


TRUTH_TWIST = _obj("learnfly.TruthTwist", {
    "t": _T,
    "velocity": {**_VEC3, "description": "true velocity, m/s, world NED"},
    "rates": {**_VEC3, "description": "true body rates, rad/s, body FRD"},
    "quaternion": _QUAT,
    "on_ground": {"type": "boolean", "description": "resting on the ground (truth flags)"},
    "armed": {"type": "boolean", "description": "motors armed (truth flags)"},
}, ["t", "velocity", "rates", "quaternion"],
    description="world truth beside /world/<veh>/truth; on_ground/armed when flags known")

MOCAP_TRACKING = _obj("learnfly.MocapTracking", {
    "t": {**_T, "description": "capture time of the first frame in the new state, s"},
    "valid": {"type": "boolean", "description": "the body is tracked (false: occluded)"},
}, description="written on each change of the tracking state")

TELEMETRY = _obj("learnfly.FcuTelemetry", {
    "t": _T,
    "v": _V,
    "position": _null(_VEC3, "estimated local position, m, NED"),
    "velocity": _null(_VEC3, "estimated local velocity, m/s, NED"),
    "quaternion": _null(_QUAT, "estimated attitude [w, x, y, z], body FRD -> NED"),
    "q_sp": _null(_QUAT, "attitude set-point [w, x, y, z], body FRD -> NED"),
    "thrust_sp": _null(_NUM, "collective thrust set-point, normalised 0..1"),
    "rates_sp": _null(_VEC3, "body-rate set-point, rad/s, body FRD"),
    "mode": {"type": ["string", "null"], "enum": [s.name for s in NavState] + [None],
             "description": "PX4 navigation state (learnfly.px4.NavState name)"},
    "armed": {"type": "boolean"},
    "landed": {"type": "boolean", "description": "landed_state is ON_GROUND"},
    "landed_state": {"type": ["string", "null"], "enum": [s.name for s in LandedState] + [None],
                     "description": "MAV_LANDED_STATE (learnfly.px4.LandedState name)"},
    "pacing_slips": {"type": "integer", "minimum": 0,
                     "description": "fcu-sim: times its real-time pacing gave up so far"},
    "fusion_latency_p99": _null(_NUM, "fcu-sim: p99 of the last 100 mocap capture -> fusion "
                                "latencies, s"),
}, ["t", "position", "velocity", "quaternion", "q_sp", "thrust_sp", "rates_sp", "mode",
    "armed", "landed", "landed_state"],
    description="the fcu_sim's estimate and set-points, as published on Zenoh")

SETPOINT = _obj("learnfly.Setpoint", {
    "t": {**_T, "description": "sim time the set-point was sent, s"},
    "j": {"type": "integer", "minimum": -1,
          "description": "ILC trial of its table; -1: not a table"},
    "k": {"type": "integer", "minimum": -1,
          "description": "sample k of the table U_j; -1: before the table, or none"},
    "position": {**_VEC3, "description": "applied position set-point, m, NED"},
}, description="learnfly.records.SetpointRecord: what the FCC sent, not what was intended")

FCC_STATES = ["idle", "hold", "goto", "table", "landing", "gcs_lost_hold", "gcs_lost_land"]
CONTROLLERS = list(plugins.controller_names())  # built-ins and installed plug-ins

STATUS = _obj("learnfly.FccStatus", {
    "t": _T,
    "v": _V,
    "vehicle": {"type": "string", "description": "vehicle name"},
    "state": {"type": "string", "enum": FCC_STATES, "description": "FCC state machine"},
    "gcs_lost": {"type": "boolean", "description": "no GCS heartbeat within the timeout"},
    "fcu_mode": {"type": "string", "description": "flight mode the FCU reports (MAVSDK "
                 "name; UNKNOWN before telemetry)"},
    "armed": {"type": "boolean", "description": "FCU armed"},
    "in_air": {"type": "boolean", "description": "FCU in air"},
    "fcu_position": {"type": "array", "items": {"type": ["number", "null"]}, "minItems": 3,
                     "maxItems": 3, "description": "FCU local position, m NED (null: none)"},
    "table_iteration": {"type": ["integer", "null"],
                        "description": "trial j of the set-point table; null: no table"},
    "last_setpoint": _null(_VEC3, "last position set-point sent, m NED"),
    "rejected_commands": {"type": "integer", "minimum": 0,
                          "description": "GCS commands refused so far"},
    "dropped": {"type": "object", "additionalProperties": {
        "type": "object", "additionalProperties": {"type": "integer", "minimum": 0}},
        "description": "input messages dropped so far, per Zenoh key and reason "
                       "(learnfly.intake)"},
    "pose_guard": {"type": "object", "properties": {
        "suspect": {"type": "boolean"},
        "flags": {"type": "object", "additionalProperties": {"type": "integer", "minimum": 0}},
        "last": {"type": "string"}}, "additionalProperties": False,
        "description": "spoofing detection on the body's mocap stream (learnfly.pose_guard):"
                       " suspect (poses not forwarded), flags per reason, the last one"},
    "controller": {"type": "string", "enum": CONTROLLERS,
                   "description": "position controller (fcc/controllers.py)"},
    "internals": {"type": "object", "additionalProperties": True,
                  "description": "the adaptive controller's state (l1, mrac...): fields "
                  "differ per controller; absent for px4"},
}, ["t", "vehicle", "state", "gcs_lost", "fcu_mode", "armed", "in_air", "fcu_position",
    "table_iteration", "last_setpoint", "rejected_commands", "controller"],
    description="fcc.core.FccCore.status()")

_NNUM = {"type": ["number", "null"]}
ITERATION = _obj("learnfly.Iteration", {
    "t": _T,
    "j": {"type": "integer", "minimum": 0, "description": "ILC trial index"},
    "phase": {"type": "string", "enum": ["start", "stop"]},
    "mission": {"type": "string", "description": "mission name"},
    "algorithm": {"type": "string", "description": "learner: s-ilc, k-ilc or none"},
    "t_ilc": {"type": "number", "description": "sample time of the tables, s"},
    "shift": {"type": "integer", "description": "relative-degree shift of the lifted "
              "model, samples"},
    "delay_steps": {"type": "integer", "description": "input delay of the lifted model, "
                    "samples"},
    "markov": {"type": "array", "items": {"type": "array", "items": _NUM},
               "description": "Markov parameters of the lifted model, axes x samples"},
    "params": {"type": "object", "additionalProperties": True,
               "description": "learner parameters (P0, R, Q, W_e, W_du, W_u, accel_max)"},
    "t_start": {**_NNUM, "description": "sim time the table started, s"},
    "U_j": {**_TABLE, "description": "set-points flown at trial j, samples x (N, E), m NED"},
    "Y_j": {**_TABLE, "description": "measured outputs of trial j, samples x (N, E), m NED"},
    "Y_d": {**_TABLE, "description": "reference, samples x (N, E), m NED"},
    "e_pos": {**_NNUM, "description": "e_pos of trial j, eq. (9.11), m"},
    "U_next": {**_TABLE, "description": "set-points of trial j + 1, m NED"},
    "update_seconds": {**_NNUM, "description": "wall time of the offline update, s"},
    "last": {"type": "boolean", "description": "no trial follows"},
    "case": {"type": "string", "description": "transfer mission case (source, no_tl, ...)"},
    "vehicle": {"type": "string", "description": "vehicle flown (transfer mission)"},
    "controller": {"type": "string", "description": "position controller (transfer)"},
    "map": {"type": "object", "additionalProperties": True,
            "description": "transfer map of the case (num, den, norm, ...)"},
    "valid": {"type": "boolean", "description": "trial health's verdict (gcs.trial_health)"},
    "health": {"type": "string", "maxLength": 256,
               "description": "trial health's summary: gaps, OFFBOARD, pacing, latency"},
}, ["t", "j", "phase"],
    description="learnfly.records.IterationRecord; at phase stop everything gcs learn "
    "needs to redo the update")

_PARAMS = {"type": "object", "additionalProperties": _NUM,
           "description": "PX4 parameters as flown (name -> value)"}
_FILE = _obj("learnfly.File", {"path": {"type": "string"}, "text": {"type": "string"}})
del _FILE["$schema"]
_VEHICLE = _obj("learnfly.VehicleProvenance", {
    "profile": {"type": "string", "description": "vehicle profile applied"},
    "files": {"type": "array", "items": _FILE, "minItems": 1,
              "description": "the vehicle file, then the file it extends, if any"},
    "px4_params": _PARAMS,
})
del _VEHICLE["$schema"]
PROVENANCE = _obj("learnfly.Provenance", {
    "t": _T,
    "project_version": {"type": "string", "description": "learnfly package version"},
    "git_revision": {"type": ["string", "null"], "description": "commit of the checkout "
                     "the code ran from; null: not a git checkout"},
    "git_dirty": {"type": ["boolean", "null"], "description": "uncommitted changes"},
    "mission_file": {"type": ["string", "null"], "description": "path of the mission file"},
    "mission_text": {"type": ["string", "null"], "description": "the mission file as flown"},
    "vehicles": {"type": "object", "additionalProperties": _VEHICLE,
                 "description": "per vehicle name: profile, files, PX4 parameters"},
    "run": {"type": "object", "additionalProperties": True,
            "description": "how the session ran it (link, seed, ...), as it gave them"},
}, description="gcs.flightlog.provenance.collect(), written once at the start")


def json_schemas(veh: str = "<veh>", body: str = "<body>") -> dict[str, dict[str, Any]]:
    """Topic -> JSON schema of every JSON channel (for one vehicle and mocap body)."""
    return {truth_twist_topic(veh): TRUTH_TWIST, mocap_tracking_topic(body): MOCAP_TRACKING,
            telemetry_topic(veh): TELEMETRY, setpoint_topic(veh): SETPOINT,
            status_topic(veh): STATUS, ITERATION_TOPIC: ITERATION,
            PROVENANCE_TOPIC: PROVENANCE}


BY_TITLE: dict[str, dict[str, Any]] = {s["title"]: s for s in json_schemas().values()}
