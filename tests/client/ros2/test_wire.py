"""rmw_zenoh's wire format: the design document's examples reproduced, the attachment against zenoh-ext's serialiser."""

from __future__ import annotations

import pytest
import zenoh
import zenoh.ext as ze
from hypothesis import given
from hypothesis import strategies as st

from fuzzygrasp.client.ros2 import wire as W
from fuzzygrasp.client.ros2.types import TypeInfo

STRING = TypeInfo(
    "std_msgs/msg/String",
    "std_msgs::msg::dds_::String_",
    "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18",
)
ADD_TWO_INTS = TypeInfo(
    "example_interfaces/srv/AddTwoInts",
    "example_interfaces::srv::dds_::AddTwoInts_",
    "RIHS01_e118de6bf5eeb66a2491b5bda11202e7b68f198d6f67922cf30364858239c81a",
)
int64 = st.integers(-(2**63), 2**63 - 1)
gids = st.binary(min_size=16, max_size=16)


def test_topic_keys_are_the_documented_ones():
    assert W.topic_key(0, "/chatter", STRING) == f"0/chatter/std_msgs::msg::dds_::String_/{STRING.rihs01}"
    assert W.topic_key(0, "/robot1/chatter", STRING) == f"0/robot1/chatter/std_msgs::msg::dds_::String_/{STRING.rihs01}"
    assert W.topic_key(2, "/add_two_ints", ADD_TWO_INTS) == (
        f"2/add_two_ints/example_interfaces::srv::dds_::AddTwoInts_/{ADD_TWO_INTS.rihs01}"
    )


def test_liveliness_tokens_are_the_documented_ones():
    """docs/design.md, "Graph Cache": the demo_nodes_cpp examples (ROS_DOMAIN_ID 2)."""
    assert W.node_token(2, "aac3178e146ba6f1fc6e6a4085e77f21", 0, "/", "listener") == (
        "@ros2_lv/2/aac3178e146ba6f1fc6e6a4085e77f21/0/0/NN/%/%/listener"
    )
    sub = W.entity_token(
        2,
        "aac3178e146ba6f1fc6e6a4085e77f21",
        0,
        10,
        W.EntityKind.SUBSCRIPTION,
        "/",
        "listener",
        "/chatter",
        STRING,
        W.Qos(),
    )
    assert sub == (
        "@ros2_lv/2/aac3178e146ba6f1fc6e6a4085e77f21/0/10/MS/%/%/listener/%chatter/std_msgs::msg::dds_::String_/"
        f"{STRING.rihs01}/::,10:,:,:,,"
    )
    pub = W.entity_token(
        2,
        "8b20917502ee955ac4476e0266340d5c",
        0,
        10,
        W.EntityKind.PUBLISHER,
        "/",
        "talker",
        "/chatter",
        STRING,
        W.Qos(depth=7),
    )
    assert pub.endswith("/0/10/MP/%/%/talker/%chatter/std_msgs::msg::dds_::String_/" + STRING.rihs01 + "/::,7:,:,:,,")
    srv = W.entity_token(
        2,
        "f9980ee0495eaafb3e38f0d19e2eae12",
        0,
        10,
        W.EntityKind.SERVICE,
        "/",
        "add_two_ints_server",
        "/add_two_ints",
        ADD_TWO_INTS,
        W.Qos(),
    )
    assert srv == (
        "@ros2_lv/2/f9980ee0495eaafb3e38f0d19e2eae12/0/10/SS/%/%/add_two_ints_server/%add_two_ints/"
        f"example_interfaces::srv::dds_::AddTwoInts_/{ADD_TWO_INTS.rihs01}/::,10:,:,:,,"
    )


def test_a_namespaced_node_mangles_its_namespace():
    tok = W.node_token(0, "ab", 3, "/robot1/arm", "grasps")
    assert tok == "@ros2_lv/0/ab/3/3/NN/%/%robot1%arm/grasps"
    assert W.parse_token(tok).namespace == "/robot1/arm"


@pytest.mark.parametrize(
    "qos,keyexpr",
    [
        (W.Qos(), "::,10:,:,:,,"),
        (W.Qos(depth=42), "::,:,:,:,,"),
        (W.Qos(reliability=W.BEST_EFFORT, depth=5), "2::,5:,:,:,,"),
        (W.Qos(durability=W.TRANSIENT_LOCAL, history=W.KEEP_ALL, depth=1), ":1:2,1:,:,:,,"),
    ],
)
def test_qos_keyexpr_leaves_rmw_zenohs_defaults_empty(qos, keyexpr):
    assert qos.keyexpr() == keyexpr
    assert W.Qos.parse(keyexpr) == qos


@given(st.sampled_from([1, 2]), st.sampled_from([1, 2]), st.sampled_from([1, 2]), st.integers(1, 10_000))
def test_qos_keyexpr_round_trips(rel, dur, hist, depth):
    q = W.Qos(rel, dur, hist, depth)
    assert W.Qos.parse(q.keyexpr()) == q


@pytest.mark.parametrize("bad", ["::,10:,:,:", "a::,10:,:,:,,", "::10:,:,:,,"])
def test_qos_parse_refuses_other_shapes(bad):
    with pytest.raises(ValueError, match="QoS"):
        W.Qos.parse(bad)


@given(int64, int64, gids)
def test_attachment_is_zenoh_exts_serialisation(seq, ts, gid):
    a = W.Attachment(seq, ts, gid)
    wire = a.encode()
    assert wire == bytes(ze.z_serialize((ze.Int64(seq), ze.Int64(ts), gid)))
    assert len(wire) == W.ATTACHMENT_BYTES == 33
    assert W.Attachment.decode(wire) == a
    assert ze.z_deserialize(tuple[ze.Int64, ze.Int64, bytes], zenoh.ZBytes(wire)) == (seq, ts, gid)


@pytest.mark.parametrize(
    "raw,reason",
    [
        (None, "missing"),
        (b"", "missing"),
        (bytes(32), "has 32 bytes"),
        (bytes(8) + bytes(8) + b"\x0f" + bytes(16), "15-byte GID"),
        (bytes(ze.z_serialize({"sequence_number": b"\x01", "source_timestamp": b"\x02"})), "named-field"),
        (
            bytes(
                ze.z_serialize(
                    ("sequence_number", ze.Int64(1), "source_timestamp", ze.Int64(2), "source_gid", bytes(16))
                )
            ),
            "named-field",
        ),
    ],
    ids=["none", "empty", "short", "gid-length", "zenoh-c-map", "named-pre-0.2.4"],
)
def test_attachment_decode_says_what_is_wrong(raw, reason):
    with pytest.raises(W.AttachmentError, match=reason) as e:
        W.Attachment.decode(raw)
    assert e.value.field == "attachment"


def test_an_attachment_needs_a_16_byte_gid():
    with pytest.raises(W.AttachmentError, match="16 bytes"):
        W.Attachment(1, 2, b"\x00" * 15)


def test_gid_is_xxh3_128_low_half_first_little_endian():
    # XXH3-128("") = 0x99aa06d3014798d8_6001c324468d497f (high 64 bits first in the canonical form)
    assert W.gid_of("") == bytes.fromhex("99aa06d3014798d86001c324468d497f")[::-1]
    assert len(W.gid_of("@ros2_lv/0/ab/0/0/NN/%/%/n")) == 16
    assert W.gid_of("a") != W.gid_of("b")


@given(st.text(alphabet="abc/%_", max_size=30))
def test_mangle_replaces_every_slash(name):
    assert "/" not in W.mangle(name)
    if "%" not in name:
        assert W.demangle(W.mangle(name)) == name


def test_parse_token_reads_back_what_entity_token_wrote():
    tok = W.entity_token(7, "ff", 0, 4, W.EntityKind.CLIENT, "/ns", "node", "/ns/srv", ADD_TWO_INTS, W.Qos(depth=3))
    e = W.parse_token(tok)
    assert (e.domain_id, e.zid, e.node_id, e.entity_id, e.kind) == (7, "ff", "0", "4", W.EntityKind.CLIENT)
    assert (e.enclave, e.namespace, e.node_name, e.topic) == ("/", "/ns", "node", "/ns/srv")
    assert (e.type_name, e.type_hash, e.qos) == (ADD_TWO_INTS.dds_name, ADD_TWO_INTS.rihs01, W.Qos(depth=3))


@pytest.mark.parametrize(
    "tok,reason",
    [
        ("@ros2_lv/0/ab/0/0/NN/%/%", "at least 9"),
        ("ros2_lv/0/ab/0/0/NN/%/%/n", "does not start"),
        ("@ros2_lv/0/ab/0/0/XX/%/%/n", "unknown entity kind"),
        ("@ros2_lv/x/ab/0/0/NN/%/%/n", "domain id"),
        ("@ros2_lv/0/ab/0/0/NN/%//n", "empty part"),
        ("@ros2_lv/0/ab/0/1/MP/%/%/n/%t/T_/RIHS01_x", "13 parts"),
    ],
)
def test_parse_token_refuses_what_rmw_zenoh_refuses(tok, reason):
    with pytest.raises(ValueError, match=reason):
        W.parse_token(tok)


@pytest.mark.parametrize("bad", ["grasps", "/", "/a//b", "/a/", "/1abc", "/a b"])
def test_names_must_be_fully_qualified(bad):
    with pytest.raises(ValueError, match="fully qualified"):
        W.check_name(bad)


def test_node_names_are_checked():
    with pytest.raises(ValueError, match="node name"):
        W.node_token(0, "ab", 0, "/", "my-node")
