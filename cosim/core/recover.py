"""``cosim recover``: save what a killed run wrote. A run killed with SIGKILL cannot finish its
log; its ``<name>.<pid>.partial`` file holds every chunk written before the kill. This reads its
records in order with MCAP's stream reader, stops at the first incomplete one, and writes them to a
finished, indexed MCAP file (through a partial file and a rename, like every output)."""

from __future__ import annotations

import struct
from pathlib import Path

from mcap.exceptions import McapError
from mcap.records import Attachment, Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from .errors import CosimError
from .outputs import AtomicFile

MAGIC = b"\x89MCAP0\r\n"


class RecoverError(CosimError, ValueError):
    """A file that holds no recoverable MCAP records."""


def recover(src: str | Path, dst: str | Path) -> dict[str, int]:
    """Copy every complete record of ``src`` into a finished MCAP ``dst``; counts of what was saved."""
    src = Path(src)
    if not src.is_file():
        raise RecoverError(f"{src}: no such file")
    with open(src, "rb") as f:
        if f.read(len(MAGIC)) != MAGIC:
            raise RecoverError(f"{src}: not an MCAP file (it does not start with the MCAP magic bytes)")
    out = AtomicFile(dst)
    counts = {"messages": 0, "channels": 0, "schemas": 0, "attachments": 0, "metadata": 0}
    schemas: dict[int, int] = {}
    channels: dict[int, int] = {}
    with open(src, "rb") as f, out.open() as g:
        w = Writer(g, compression=CompressionType.ZSTD)
        w.start(profile="", library="uav-platoon-cosim recover")
        truncated = False
        try:
            for rec in StreamReader(f, emit_chunks=False).records:
                if isinstance(rec, Schema):
                    schemas[rec.id] = w.register_schema(rec.name, rec.encoding, rec.data)
                    counts["schemas"] += 1
                elif isinstance(rec, Channel):
                    channels[rec.id] = w.register_channel(
                        rec.topic, rec.message_encoding, schemas.get(rec.schema_id, 0), dict(rec.metadata)
                    )
                    counts["channels"] += 1
                elif isinstance(rec, Message) and rec.channel_id in channels:
                    w.add_message(
                        channels[rec.channel_id],
                        log_time=rec.log_time,
                        data=rec.data,
                        publish_time=rec.publish_time,
                        sequence=rec.sequence,
                    )
                    counts["messages"] += 1
                elif isinstance(rec, Attachment):
                    w.add_attachment(rec.create_time, rec.log_time, rec.name, rec.media_type, rec.data)
                    counts["attachments"] += 1
                elif isinstance(rec, Metadata):
                    w.add_metadata(rec.name, dict(rec.metadata))
                    counts["metadata"] += 1
        except (McapError, struct.error, EOFError, ValueError):
            truncated = True  # the first incomplete record: everything before it is saved
        w.add_metadata(
            "recovered",
            {"source": src.name, "truncated": "true" if truncated else "false", "messages": str(counts["messages"])},
        )
        w.finish()
    out.commit()
    return counts
