"""rmw_zenoh's wire format as its current releases speak it: keys, attachments, liveliness tokens.

Followed: rmw_zenoh_cpp 0.2.5 (Jazzy; this attachment layout since 0.2.4, ros2/rmw_zenoh#605) and
0.6+ (Kilted, Rolling; #601), from ``docs/design.md`` and the sources (``liveliness_utils.cpp``,
``attachment_helpers.cpp``, ``qos.cpp``, ``rmw_*_data.cpp``):

- A topic or service is the key ``<domain_id>/<fully qualified name without its leading slash>/<DDS type
  name>/<RIHS01 type hash>``; payloads are CDR with their 4-byte encapsulation header.
- Every sample, query and reply carries a 33-byte attachment, zenoh-ext serialised: sequence number
  (int64 LE), source timestamp (int64 LE, ns since the UNIX epoch), GID length (1 byte, 16) and the GID.
  A service reply echoes the request's sequence number and GID with its own timestamp. Older releases
  sent named fields (``sequence_number``...); :meth:`Attachment.decode` names that case.
- Every entity declares a liveliness token ``@ros2_lv/<domain>/<zid>/<node_id>/<entity_id>/<kind>/
  <enclave>/<namespace>/<node name>[/<topic>/<type>/<hash>/<qos>]``, names mangled (``/`` -> ``%``);
  a node's token repeats its id as the entity id. An entity's GID is the XXH3-128 of its token.
- QoS travels as ``rel:dur:hist,depth:dl_s,dl_ns:ls_s,ls_ns:lv,lv_s,lv_ns``, each part empty where it
  equals rmw_zenoh's default (reliable, volatile, keep-last 42, infinite durations, automatic liveliness).
"""

from __future__ import annotations

import re
import struct
from dataclasses import dataclass
from enum import StrEnum

import xxhash

from fuzzygrasp.client.ros2.types import TypeInfo

__all__ = [
    "ADMIN_SPACE",
    "GID_BYTES",
    "ATTACHMENT_BYTES",
    "Attachment",
    "AttachmentError",
    "Entity",
    "EntityKind",
    "Qos",
    "RELIABLE",
    "BEST_EFFORT",
    "VOLATILE",
    "TRANSIENT_LOCAL",
    "KEEP_LAST",
    "KEEP_ALL",
    "check_name",
    "entity_token",
    "gid_of",
    "liveliness_prefix",
    "mangle",
    "demangle",
    "node_token",
    "parse_token",
    "topic_key",
]

ADMIN_SPACE = "@ros2_lv"
GID_BYTES = 16
ATTACHMENT_BYTES = 8 + 8 + 1 + GID_BYTES
_ATTACHMENT = struct.Struct("<qqB")

# rmw_qos_*_policy_e values
RELIABLE, BEST_EFFORT = 1, 2
TRANSIENT_LOCAL, VOLATILE = 1, 2
KEEP_LAST, KEEP_ALL = 1, 2

_NAME_RE = re.compile(r"^(/[A-Za-z_][A-Za-z0-9_]*)+$")
_NODE_NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


class AttachmentError(ValueError):
    """An attachment that is not rmw_zenoh's; ``field`` is ``attachment``, the message says what is wrong."""

    field = "attachment"


class EntityKind(StrEnum):
    NODE = "NN"
    PUBLISHER = "MP"
    SUBSCRIPTION = "MS"
    SERVICE = "SS"
    CLIENT = "SC"


def check_name(name: str, what: str = "topic") -> str:
    """A fully qualified ROS 2 name (``/a/b``), returned unchanged; ValueError naming ``what`` otherwise."""
    if not isinstance(name, str) or not _NAME_RE.match(name):
        raise ValueError(
            f"{what} name {name!r} is not a fully qualified ROS 2 name: use /token[/token...], "
            "tokens of letters, digits and _ not starting with a digit"
        )
    return name


def mangle(name: str) -> str:
    return name.replace("/", "%")


def demangle(name: str) -> str:
    return name.replace("%", "/")


def topic_key(domain_id: int, name: str, ti: TypeInfo) -> str:
    """The key expression of topic or service ``name`` of type ``ti`` in ``domain_id``."""
    return f"{int(domain_id)}/{check_name(name).strip('/')}/{ti.dds_name}/{ti.rihs01}"


@dataclass(frozen=True)
class Qos:
    """The QoS an entity declares in its liveliness token (rmw enum values; durations are left at infinite)."""

    reliability: int = RELIABLE
    durability: int = VOLATILE
    history: int = KEEP_LAST
    depth: int = 10

    _DEFAULT = (RELIABLE, VOLATILE, KEEP_LAST, 42)

    def keyexpr(self) -> str:
        rel, dur, hist, depth = (
            "" if v == d else str(int(v))
            for v, d in zip((self.reliability, self.durability, self.history, self.depth), self._DEFAULT)
        )
        return f"{rel}:{dur}:{hist},{depth}:,:,:,,"

    @classmethod
    def parse(cls, keyexpr: str) -> Qos:
        """Parse a token's QoS part; ValueError when it has not rmw_zenoh's shape."""
        parts = keyexpr.split(":")
        if len(parts) != 6 or [len(p.split(",")) for p in parts[2:]] != [2, 2, 2, 3]:
            raise ValueError(f"QoS {keyexpr!r} is not rel:dur:hist,depth:s,ns:s,ns:kind,s,ns")
        hist, depth = parts[2].split(",")
        d = cls._DEFAULT
        try:
            return cls(int(parts[0] or d[0]), int(parts[1] or d[1]), int(hist or d[2]), int(depth or d[3]))
        except ValueError:
            raise ValueError(f"QoS {keyexpr!r} has a non-numeric part") from None


@dataclass(frozen=True)
class Attachment:
    """The attachment of a sample, query or reply: ``sequence_number``, ``source_timestamp_ns``, ``gid``."""

    sequence_number: int
    source_timestamp_ns: int
    gid: bytes

    def __post_init__(self) -> None:
        if len(self.gid) != GID_BYTES:
            raise AttachmentError(f"gid must be {GID_BYTES} bytes, got {len(self.gid)}")

    def encode(self) -> bytes:
        return _ATTACHMENT.pack(self.sequence_number, self.source_timestamp_ns, GID_BYTES) + bytes(self.gid)

    @classmethod
    def decode(cls, data: bytes | None) -> Attachment:
        """Parse an attachment; AttachmentError says why one is missing or not rmw_zenoh's."""
        if data is None or len(data) == 0:
            raise AttachmentError("missing: rmw_zenoh puts the sequence number, timestamp and GID on every message")
        if b"sequence_number" in data:
            raise AttachmentError(
                "is an older rmw_zenoh's named-field attachment; this node speaks rmw_zenoh_cpp 0.2.4+ (Jazzy) / 0.6+"
            )
        if len(data) != ATTACHMENT_BYTES:
            raise AttachmentError(f"has {len(data)} bytes, rmw_zenoh's has {ATTACHMENT_BYTES}")
        seq, ts, n = _ATTACHMENT.unpack_from(data)
        if n != GID_BYTES:
            raise AttachmentError(f"declares a {n}-byte GID, rmw_zenoh's are {GID_BYTES}")
        return cls(seq, ts, bytes(data[_ATTACHMENT.size :]))


def gid_of(token: str) -> bytes:
    """An entity's GID: XXH3-128 of its liveliness token, low 64 bits then high, little-endian."""
    return xxhash.xxh3_128_intdigest(token.encode()).to_bytes(GID_BYTES, "little")


def liveliness_prefix(domain_id: int) -> str:
    return f"{ADMIN_SPACE}/{int(domain_id)}"


def node_token(domain_id: int, zid: str, node_id: int, namespace: str, name: str, enclave: str = "/") -> str:
    """The liveliness token of a node."""
    if namespace != "/":
        check_name(namespace, "namespace")
    if not _NODE_NAME_RE.match(name):
        raise ValueError(f"node name {name!r} must be letters, digits and _, not starting with a digit")
    return "/".join(
        (liveliness_prefix(domain_id), zid, str(node_id), str(node_id), EntityKind.NODE.value)
        + (mangle(enclave), mangle(namespace), name)
    )


def entity_token(
    domain_id: int,
    zid: str,
    node_id: int,
    entity_id: int,
    kind: EntityKind,
    namespace: str,
    node_name: str,
    name: str,
    ti: TypeInfo,
    qos: Qos,
    enclave: str = "/",
) -> str:
    """The liveliness token of a publisher, subscription, service or client of ``name`` (type ``ti``).

    A service's type is the service's own DDS name (``pkg::srv::dds_::Name_``) and hash.
    """
    node = node_token(domain_id, zid, node_id, namespace, node_name, enclave).split("/")
    node[4], node[5] = str(entity_id), EntityKind(kind).value
    return "/".join(node + [mangle(check_name(name)), mangle(ti.dds_name), mangle(ti.rihs01), qos.keyexpr()])


@dataclass(frozen=True)
class Entity:
    """A parsed liveliness token (what rmw_zenoh's graph cache reads from it)."""

    domain_id: int
    zid: str
    node_id: str
    entity_id: str
    kind: EntityKind
    enclave: str
    namespace: str
    node_name: str
    topic: str | None = None
    type_name: str | None = None
    type_hash: str | None = None
    qos: Qos | None = None


def parse_token(token: str) -> Entity:
    """Parse a liveliness token as rmw_zenoh's ``Entity::make`` does; ValueError says why it would refuse it."""
    parts = token.split("/")
    if len(parts) < 9:
        raise ValueError(f"token has {len(parts)} parts, at least 9 needed: {token}")
    if any(not p for p in parts):
        raise ValueError(f"token has an empty part: {token}")
    if parts[0] != ADMIN_SPACE:
        raise ValueError(f"token does not start with {ADMIN_SPACE}: {token}")
    try:
        kind = EntityKind(parts[5])
    except ValueError:
        raise ValueError(f"token has an unknown entity kind {parts[5]!r}") from None
    if not parts[1].isdigit():
        raise ValueError(f"token's domain id {parts[1]!r} is not a number")
    domain_id, zid, node_id, entity_id = int(parts[1]), parts[2], parts[3], parts[4]
    enclave, namespace, node_name = demangle(parts[6]), demangle(parts[7]), demangle(parts[8])
    if kind == EntityKind.NODE:
        if len(parts) != 9:
            raise ValueError(f"a node token has 9 parts, this one {len(parts)}")
        return Entity(domain_id, zid, node_id, entity_id, kind, enclave, namespace, node_name)
    if len(parts) != 13:
        raise ValueError(f"a {kind.name.lower()} token has 13 parts, this one {len(parts)}")
    return Entity(
        domain_id,
        zid,
        node_id,
        entity_id,
        kind,
        enclave,
        namespace,
        node_name,
        topic=demangle(parts[9]),
        type_name=demangle(parts[10]),
        type_hash=demangle(parts[11]),
        qos=Qos.parse(parts[12]),
    )
