"""Foxglove messages that cdpm writes, decoded with Foxglove's published protobuf classes
(`foxglove-schemas-protobuf`), not with anything of cdpm's."""

import importlib

from google.protobuf import descriptor_pb2


def official_class(schema_name):
    """The published protobuf class of a `foxglove.*` schema name."""
    assert schema_name.startswith("foxglove."), schema_name
    name = schema_name.removeprefix("foxglove.")
    return getattr(importlib.import_module(f"foxglove_schemas_protobuf.{name}_pb2"), name)


def _fields(d):
    return [(f.name, f.number, f.type, f.label, f.type_name) for f in d.field]


def check_schema(schema, channel):
    """The channel is protobuf, and its schema (a FileDescriptorSet) describes the message as
    the published schema does: the same fields, numbers and types, for the message and every
    message type it uses."""
    assert schema.encoding == "protobuf", schema.encoding
    assert channel.message_encoding == "protobuf", channel.message_encoding
    fds = descriptor_pb2.FileDescriptorSet.FromString(schema.data)
    written = {f"{f.package}.{m.name}": m for f in fds.file for m in f.message_type}
    assert schema.name in written, (schema.name, sorted(written))
    for full_name, m in written.items():
        published = descriptor_pb2.DescriptorProto()
        if full_name.startswith("foxglove."):
            official_class(full_name).DESCRIPTOR.CopyToProto(published)
        else:  # google.protobuf.Timestamp / Duration
            module = importlib.import_module(
                f"google.protobuf.{full_name.split('.')[-1].lower()}_pb2")
            getattr(module, full_name.split(".")[-1]).DESCRIPTOR.CopyToProto(published)
        assert _fields(m) == _fields(published), full_name


def decode(schema, channel, data):
    """One message, parsed with the published class; re-encoding it gives the same bytes (no
    field the published schema does not know)."""
    msg = official_class(schema.name).FromString(data)
    assert msg.SerializeToString(deterministic=True) == data, schema.name
    return msg


def stamp_ns(ts):
    """A google.protobuf.Timestamp in ns."""
    return ts.seconds * 10**9 + ts.nanos
