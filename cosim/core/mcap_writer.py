"""Writing one MCAP file through foxglove-sdk's Rust writer.

Python's ``mcap.writer`` costs several times foxglove-sdk's Rust writer a message. The messages are
the same bytes with the same log and publish times; what differs is the container: the chunks, the
header's library (foxglove-sdk's), per-channel sequence numbers. The writer patches each chunk's
length in place, so the file must seek: a regular file or a device such as ``/dev/null``, not a pipe
or a FIFO (``cosim run -o`` refuses those up front).
``cosim recover`` keeps the ``mcap`` package's writer: it copies records, channel metadata included.
"""

from __future__ import annotations

import io
from typing import TYPE_CHECKING, BinaryIO, Callable, Iterable

if TYPE_CHECKING:  # imported where used: at the first file written, in a log's own process where it has one
    import foxglove

#: zstd level 1: on a log's messages (hundreds of bytes of JSON) it compresses smaller than the
#: default level 3 and about 2.5x faster (the paper log above: 2.53 MB against 2.68 MB)
ZSTD_LEVEL = 1
#: a chunk's uncompressed size (the ``mcap`` package's default): what a crash can lose
CHUNK_SIZE = 1024 * 1024

#: ``log(data, log_time_ns)``: one message on one channel
LogFn = Callable[[bytes, int], None]


class _Guarded(io.RawIOBase):
    """``fh`` as the Rust writer sees it. The first OSError of a write or flush (a full disk) is kept,
    for :class:`McapWriter` to raise at the next message, and later writes are dropped: the writer
    never sees the failure (it would warn once for every message after it and write on), and the file
    keeps what reached it before, the partial log that ``cosim recover`` saves."""

    def __init__(self, fh: BinaryIO):
        self.fh = fh
        self.error: OSError | None = None

    def writable(self) -> bool:
        return True

    def seekable(self) -> bool:
        return True

    def write(self, b) -> int:
        if self.error is None:
            try:
                return self.fh.write(b)
            except OSError as exc:
                self.error = exc
        return len(b)

    def flush(self) -> None:
        if self.error is None:
            try:
                self.fh.flush()
            except OSError as exc:
                self.error = exc

    def seek(self, offset: int, whence: int = 0) -> int:
        return self.fh.seek(offset, whence)

    def tell(self) -> int:
        return self.fh.tell()


class McapWriter:
    """An MCAP file being written to ``fh``: channels (one schema record for the channels that
    share it), messages (:meth:`logger` gives a channel's ``log`` for a hot loop), then metadata,
    attachments and the summary (:meth:`finish`); the caller closes ``fh``."""

    def __init__(self, fh: BinaryIO):
        import foxglove

        if not fh.seekable():
            raise OSError(f"{getattr(fh, 'name', fh)}: an MCAP log needs a file that can seek, not a pipe or a FIFO")
        self._io = _Guarded(fh)
        self._context = foxglove.Context()  # this file's channels only
        from foxglove.mcap import MCAPWriteOptions

        options = MCAPWriteOptions(compression_level=ZSTD_LEVEL, compression_threads=0, chunk_size=CHUNK_SIZE)
        self._sink = foxglove.open_mcap(self._io, context=self._context, writer_options=options)
        self._channels: list[foxglove.Channel] = []  # they must live as long as the file
        self._logs: list[LogFn] = []
        self._base_logs: list[Callable[[bytes, int, None], None]] = []

    def channel(
        self, topic: str, message_encoding: str, schema_name: str, schema_encoding: str, schema_data: bytes
    ) -> int:
        """A new channel's id: 0, 1, ..."""
        import foxglove

        schema = foxglove.Schema(name=schema_name, encoding=schema_encoding, data=schema_data)
        ch = foxglove.Channel(topic, message_encoding=message_encoding, schema=schema, context=self._context)
        self._channels.append(ch)
        # the channel's own log of bytes (``Channel.base``, declared by foxglove.Channel): its Python
        # ``log`` only tells bytes from str and dicts first, a share of what a message costs
        base_log = ch.base.log
        self._base_logs.append(base_log)

        def log(data: bytes, ns: int, log=base_log, guarded=self._io) -> None:
            log(data, ns, None)
            if guarded.error is not None:  # the file failed under this message: the run's log fails here
                raise guarded.error

        self._logs.append(log)
        return len(self._logs) - 1

    def log_many(self, messages: Iterable[tuple[int, bytes]], log_time: int) -> None:
        """``(channel, data)`` messages at one log time (a logged point's), in order; the OSError that
        stopped the file is raised after them (what reached the file before it stays)."""
        logs = self._base_logs
        for ch, data in messages:
            logs[ch](data, log_time, None)
        self._check()

    def _check(self) -> None:
        if self._io.error is not None:
            raise self._io.error

    def logger(self, channel: int) -> LogFn:
        return self._logs[channel]

    def message(self, channel: int, log_time: int, data: bytes) -> None:
        self._logs[channel](data, log_time)

    def metadata(self, name: str, values: dict[str, str]) -> None:
        """A metadata record (none is written for an empty ``values``)."""
        self._check()
        self._sink.write_metadata(name, values)
        self._check()

    def attachment(self, name: str, media_type: str, data: bytes) -> None:
        self._check()
        self._sink.attach(log_time=0, create_time=0, name=name, media_type=media_type, data=data)
        self._check()

    def finish(self) -> None:
        """Write the summary and footer: the file is complete; or the OSError that stopped it."""
        self._sink.close()  # after a failure its writes are dropped: this only lets the writer go
        self._check()
