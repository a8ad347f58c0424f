"""Live view: a Foxglove WebSocket server (``foxglove-sdk``) that publishes what a log writes.

A :class:`LiveServer` takes channels registered the way MCAP registers them (topic, message
encoding, schema name, schema encoding, schema bytes) and messages as the same bytes with the same
log time, so the Foxglove app connected to ``ws://HOST:PORT`` sees the channels, schemas and
messages of the MCAP log while the run goes. The server advertises the ``time`` capability and
broadcasts simulated time, so the app's clock follows the run.

Messages published once at the start (a robot description) would be lost to a client that joins
later; :meth:`LiveServer.log` with ``latch=True`` keeps the last one of that channel and sends it
again to every new subscriber.
"""

from __future__ import annotations

import ipaddress
import socket
import threading
import time

from ..errors import CosimError

DEFAULT_ADDRESS = "127.0.0.1:8765"  # loopback: a live view is not served to the network unless asked


class LiveError(CosimError):
    """A ``--live`` address that cannot be served (bad form, unknown host, port in use)."""


def parse_address(text: str) -> tuple[str, int]:
    """``"HOST:PORT"``, ``"HOST"`` or ``":PORT"`` -> ``(host, port)``; port 0: any free port.

    IPv6 hosts in brackets (``[::1]:8765``). Raises :class:`LiveError` naming the value."""
    default_host, default_port = DEFAULT_ADDRESS.rsplit(":", 1)
    s = text.strip()
    if not s:
        raise LiveError(f"--live {text!r}: no address; give HOST:PORT (default {DEFAULT_ADDRESS})")
    if s.startswith("["):
        host, sep, rest = s[1:].partition("]")
        if not sep or (rest and not rest.startswith(":")):
            raise LiveError(f"--live {text!r}: an IPv6 address is written [ADDRESS]:PORT")
        port_text = rest[1:] if rest else default_port
        try:
            ipaddress.IPv6Address(host)
        except ValueError:
            raise LiveError(f"--live {text!r}: {host!r} is not an IPv6 address") from None
    else:
        host, sep, port_text = s.rpartition(":")
        if not sep:
            host, port_text = s, default_port
        host = host or default_host
        if ":" in host:
            raise LiveError(f"--live {text!r}: write an IPv6 address in brackets, [ADDRESS]:PORT")
    # ASCII digits only: str.isdigit also takes '¹' and other digits int() refuses
    if not (port_text.isascii() and port_text.isdigit()) or not 0 <= int(port_text) <= 65535:
        raise LiveError(f"--live {text!r}: the port must be a number from 0 (any free port) to 65535")
    if not host or any(c.isspace() for c in host):
        raise LiveError(f"--live {text!r}: no host name")
    return host, int(port_text)


class LiveServer:
    """One Foxglove WebSocket server for one run; :meth:`close` stops it (also on failure)."""

    def __init__(self, address: str = DEFAULT_ADDRESS, name: str = "uav-platoon-cosim", wait: float = 0.0):
        import foxglove
        from foxglove.websocket import Capability, ServerListener

        self.host, port = parse_address(address)
        self.wait = float(wait)  # s to hold the run for a first subscriber once its channels are advertised
        self._ctx = foxglove.Context()  # our own: nothing else in the process logs to these clients
        self._channels: dict[int, foxglove.Channel] = {}  # our channel id -> SDK channel
        self._latched: dict[int, tuple[bytes, int]] = {}  # SDK channel id -> (data, log time)
        self._subscribed = threading.Event()
        server = self

        class _Listener(ServerListener):
            def on_subscribe(self, client, channel) -> None:  # called on the server's thread
                server._subscribed.set()
                held = server._latched.get(channel.id)
                if held is not None:
                    ch = server._by_sdk_id.get(channel.id)
                    if ch is not None:
                        ch.log(held[0], log_time=held[1])

        self._by_sdk_id: dict[int, foxglove.Channel] = {}
        try:
            self._server = foxglove.start_server(
                name=name,
                host=self.host,
                port=port,
                context=self._ctx,
                capabilities=[Capability.Time],
                server_listener=_Listener(),
            )
        except RuntimeError as exc:  # foxglove-sdk says "FoxgloveError: Failed to bind port: <why>"
            why = str(exc).split("Failed to bind port:", 1)[-1].strip()
            raise LiveError(f"--live {address}: cannot serve there: {why}") from None
        self.port = self._server.port

    @property
    def url(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"ws://{host}:{self.port}"

    def channel(
        self, key: int, topic: str, message_encoding: str, schema_name: str, schema_encoding: str, schema_data: bytes
    ) -> None:
        """Advertise ``topic`` under ``key`` (the MCAP channel id it mirrors)."""
        import foxglove

        ch = foxglove.Channel(
            topic,
            message_encoding=message_encoding,
            context=self._ctx,
            schema=foxglove.Schema(name=schema_name, encoding=schema_encoding, data=schema_data),
        )
        self._channels[key] = ch
        self._by_sdk_id[ch.id()] = ch

    def log(self, key: int, data: bytes, log_time_ns: int, latch: bool = False) -> None:
        ch = self._channels[key]
        if latch:
            self._latched[ch.id()] = (data, log_time_ns)
        ch.log(data, log_time=log_time_ns)

    def time(self, t_ns: int) -> None:
        self._server.broadcast_time(t_ns)

    #: after the first subscription, time for the client's others (a client subscribes to its topics
    #: one message each, right after the advertisement)
    SETTLE_S = 0.25

    def ready(self) -> bool:
        """Called once every channel is advertised: block until a client subscribes to one, and
        :attr:`SETTLE_S` more for its other subscriptions (True), or ``wait`` s pass (False), so a
        run can wait for the Foxglove app to connect."""
        if self.wait <= 0:
            return self._subscribed.is_set()
        if not self._subscribed.wait(self.wait):
            return False
        time.sleep(self.SETTLE_S)
        return True

    #: at the end, time for what is queued to reach the clients before the server stops
    LINGER_S = 0.25

    def close(self, timeout: float = 5.0) -> None:
        """Stop the server; return once its port can be bound again (foxglove-sdk stops its listener
        asynchronously), or after ``timeout`` s.

        foxglove-sdk sends each client's messages from a queue on its own thread, and its ``stop``
        drops what is still queued (its client poller takes the shutdown over the queues and sends
        the close): a run's last messages, or all of a burst logged just before, never reached a
        subscribed client. Where one subscribed, the queues get :attr:`LINGER_S` first."""
        if self._subscribed.is_set():
            time.sleep(self.LINGER_S)
        for ch in self._channels.values():
            ch.close()
        self._server.stop()
        deadline = time.monotonic() + timeout
        family = socket.AF_INET6 if ":" in self.host else socket.AF_INET
        while True:
            with socket.socket(family, socket.SOCK_STREAM) as probe:
                probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as the server binds
                try:
                    probe.bind((self.host, self.port))
                    return
                except OSError:
                    if time.monotonic() > deadline:
                        return
            time.sleep(0.01)
