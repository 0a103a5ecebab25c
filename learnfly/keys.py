"""Every Zenoh key of the arena, in one namespace, with one check of a key segment.

| key | from -> to | payload |
| --- | --- | --- |
| ``learnfly/world/<veh>/truth`` | fcu_sim -> gcs | binary ``world.truth`` |
| ``learnfly/mocap/<body>/pose`` | gcs mocap -> fcc, gcs | binary ``mocap.pose`` |
| ``learnfly/fcc/<veh>/command`` | gcs -> fcc | JSON, :mod:`learnfly.commands` |
| ``learnfly/fcc/<veh>/status`` | fcc -> gcs | JSON status digest |
| ``learnfly/fcc/<veh>/setpoint`` | fcc -> gcs | JSON, :class:`learnfly.records.SetpointRecord` |
| ``learnfly/fcu/<veh>/telemetry`` | fcu_sim -> gcs | JSON FCU telemetry (estimate, set-points) |
"""

from __future__ import annotations

from learnfly.payloads import PayloadError

ROOT = "learnfly"
_FORBIDDEN = set("/*$#? \x00")
MAX_SEGMENT = 64


def segment(name: str) -> str:
    """``name`` if it can stand as one Zenoh key segment, else :class:`PayloadError`."""
    if not isinstance(name, str) or not name or len(name) > MAX_SEGMENT or \
            any(c in _FORBIDDEN or not c.isprintable() for c in name):
        raise PayloadError(f"name {name!r} cannot be a Zenoh key segment (1-{MAX_SEGMENT} "
                           f"printable characters, none of / * $ # ? or space)")
    return name


def _key(template: str):
    """A key function: ``template`` with one checked segment (the vehicle or body name)."""

    def key(name: str) -> str:
        return f"{ROOT}/" + template.format(segment(name))

    key.__doc__ = f"``{ROOT}/{template.format('<name>')}``"
    return key


truth_key = _key("world/{}/truth")
mocap_key = _key("mocap/{}/pose")
command_key = _key("fcc/{}/command")
status_key = _key("fcc/{}/status")
setpoint_key = _key("fcc/{}/setpoint")
telemetry_key = _key("fcu/{}/telemetry")
