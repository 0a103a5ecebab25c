"""MAVLink messages PX4 sends that this pymavlink's ``common`` dialect lacks (pure).

PROTOCOL_VERSION (#300, MAVLink ``minimal.xml``): QGroundControl asks for it with
MAV_CMD_REQUEST_PROTOCOL_VERSION and falls back to MAVLink 1 without an answer (which a
signed link then rejects). Wire format from the XML: three uint16 then two uint8[8],
22 bytes, CRC_EXTRA 217. ``register()`` lets a pymavlink decoder read it (tests, tools).
"""

from __future__ import annotations

import struct
from collections.abc import Sequence

from pymavlink.dialects.v20 import common as mav

PROTOCOL_VERSION_ID = 300
PROTOCOL_VERSION_CRC_EXTRA = 217


class ProtocolVersionMessage(mav.MAVLink_message):
    """PROTOCOL_VERSION: version, min_version, max_version (100 x major + minor), hashes."""

    id = PROTOCOL_VERSION_ID
    msgname = "PROTOCOL_VERSION"
    fieldnames = ["version", "min_version", "max_version", "spec_version_hash",
                  "library_version_hash"]
    ordered_fieldnames = fieldnames
    fieldtypes = ["uint16_t", "uint16_t", "uint16_t", "uint8_t", "uint8_t"]
    fielddisplays_by_name: dict[str, str] = {}
    fieldenums_by_name: dict[str, str] = {}
    fieldunits_by_name: dict[str, str] = {}
    native_format = bytearray(b"<HHHBB")
    orders = [0, 1, 2, 3, 4]
    lengths = [1, 1, 1, 8, 8]
    array_lengths = [0, 0, 0, 8, 8]
    crc_extra = PROTOCOL_VERSION_CRC_EXTRA
    unpacker = struct.Struct("<HHH8B8B")
    instance_field = None
    instance_offset = -1

    def __init__(self, version: int, min_version: int, max_version: int,
                 spec_version_hash: Sequence[int], library_version_hash: Sequence[int]):
        mav.MAVLink_message.__init__(self, self.id, self.msgname)
        self._fieldnames = self.fieldnames
        self._instance_field = None
        self._instance_offset = -1
        self.version, self.min_version, self.max_version = version, min_version, max_version
        self.spec_version_hash = list(spec_version_hash)
        self.library_version_hash = list(library_version_hash)

    def pack(self, mav_: mav.MAVLink, force_mavlink1: bool = False) -> bytes:
        payload = self.unpacker.pack(self.version, self.min_version, self.max_version,
                                     *self.spec_version_hash, *self.library_version_hash)
        return self._pack(mav_, self.crc_extra, payload, force_mavlink1=force_mavlink1)


def register() -> None:
    """Teach pymavlink's decoder PROTOCOL_VERSION (idempotent)."""
    mav.mavlink_map.setdefault(PROTOCOL_VERSION_ID, ProtocolVersionMessage)


COMPONENT_METADATA_ID = 397
COMPONENT_METADATA_CRC_EXTRA = 182  # from the XML definition (pymavlink mavparse)


class ComponentMetadataMessage(mav.MAVLink_message):
    """COMPONENT_METADATA (#397, ``common.xml``): time_boot_ms, file_crc and the URI of the
    "general" metadata file (``mftp://...``). 108 bytes on the wire."""

    id = COMPONENT_METADATA_ID
    msgname = "COMPONENT_METADATA"
    fieldnames = ["time_boot_ms", "file_crc", "uri"]
    ordered_fieldnames = fieldnames
    fieldtypes = ["uint32_t", "uint32_t", "char"]
    fielddisplays_by_name: dict[str, str] = {}
    fieldenums_by_name: dict[str, str] = {}
    fieldunits_by_name: dict[str, str] = {"time_boot_ms": "ms"}
    native_format = bytearray(b"<IIc")
    orders = [0, 1, 2]
    lengths = [1, 1, 1]
    array_lengths = [0, 0, 100]
    crc_extra = COMPONENT_METADATA_CRC_EXTRA
    unpacker = struct.Struct("<II100s")
    instance_field = None
    instance_offset = -1

    def __init__(self, time_boot_ms: int, file_crc: int, uri: bytes | str):
        mav.MAVLink_message.__init__(self, self.id, self.msgname)
        self._fieldnames = self.fieldnames
        self._instance_field = None
        self._instance_offset = -1
        self.time_boot_ms, self.file_crc = time_boot_ms, file_crc
        self.uri = uri.encode() if isinstance(uri, str) else uri

    def pack(self, mav_: mav.MAVLink, force_mavlink1: bool = False) -> bytes:
        payload = self.unpacker.pack(self.time_boot_ms, self.file_crc, self.uri)
        return self._pack(mav_, self.crc_extra, payload, force_mavlink1=force_mavlink1)


def register_component_metadata(dialect=mav) -> None:
    """Teach a pymavlink dialect's decoder COMPONENT_METADATA (idempotent)."""
    dialect.mavlink_map.setdefault(COMPONENT_METADATA_ID, ComponentMetadataMessage)
