"""A live Foxglove WebSocket server as a sink of the run's messages (the ``foxglove-sdk``).

Every topic becomes a channel with the ROS 2 schema Foxglove reads (``ros2msg``, the same
text a bag's schema records carry) and ``cdr`` messages: the very bytes the bag and DDS get.
Each message's log time is its stamp (simulated time, what ``/clock`` says), and the server
broadcasts that time, so Foxglove's timeline follows the simulation. No ROS install needed.

A slow or vanished client never slows the run: ``log`` hands the bytes to the SDK's own
thread, which keeps at most ``backlog`` messages a client and drops the oldest beyond
(``foxglove.start_server(message_backlog_size=...)``). The SDK does not count its drops; it
logs once when a client's outbox fills, and this sink counts those (``clients_behind``),
the messages logged while no client was subscribed (``unseen``) and, per channel, the
messages logged (``logged``). A client that subscribes
late gets what a transient-local topic holds (the site, the wheels' defects, the detector's
verdicts: as deep as its QoS), as a ROS subscriber would.

Loopback by default; another host is bound only when given explicitly.
"""

from __future__ import annotations

import collections
import ipaddress
import logging
import threading
import time
from typing import Callable, Optional

from rail_dyn.model.errors import RailDynError

from .topics import Topic
from .typestore import msgdef

__all__ = ["FoxgloveSink", "parse_address", "DEFAULT_ADDRESS", "FoxgloveError"]

DEFAULT_ADDRESS = "127.0.0.1:8765"
#: the server broadcasts the simulated time at most this often (ns of simulated time)
TIME_EVERY_NS = 1_000_000
#: how long the end of a run waits for the server to close its connections
STOP_WAIT_S = 2.0
#: a transient-local topic's messages kept for a client that subscribes late, at most
LATCHED_MAX = 1000


#: the SDK's logger that says a client's outbox is full (Rust's log, bridged to Python's)
SDK_LOSSY_LOGGER = "foxglove.websocket.connected_client.send_lossy"


class _Counter(logging.Handler):
    """Counts the SDK's 'outbox for client ... full' records."""

    def __init__(self):
        super().__init__(logging.INFO)
        self.count = 0

    def emit(self, record) -> None:
        if "full" in record.getMessage():
            self.count += 1


class FoxgloveError(RailDynError):
    """A bad address, or no server could start there."""


def parse_address(text: str, field: str = "--foxglove") -> tuple[str, int]:
    """'HOST:PORT', ':PORT' or 'HOST' (port 8765) -> (host, port); one line why not."""
    text = (text or "").strip()
    host, sep, port_s = text.rpartition(":") if ":" in text else (text, "", "8765")
    host = host.strip("[]") or "127.0.0.1"
    if host.lower() == "localhost":
        host = "127.0.0.1"
    try:
        port = int(port_s)
    except ValueError:
        port = -1
    if not 0 <= port <= 65535:
        raise FoxgloveError(f"{field}: got {text!r}; allowed: HOST:PORT with a port 0-65535 "
                            f"(e.g. {DEFAULT_ADDRESS}; 0 picks a free port)")
    try:
        ipaddress.ip_address(host)
    except ValueError:
        raise FoxgloveError(f"{field}: got host {host!r}; allowed: an IP address (127.0.0.1 "
                            f"for this machine only, 0.0.0.0 for every interface)") from None
    return host, port


def is_loopback(host: str) -> bool:
    return ipaddress.ip_address(host).is_loopback


class FoxgloveSink:
    """Serve the run's topics live to Foxglove (a sink: ``open``, ``write``, ``close``).

    ``wait_for_client_s``: before the first message, wait this long for a client to
    subscribe (0: start at once); ``backlog``: messages kept a client before the oldest
    are dropped."""

    def __init__(self, address: str = DEFAULT_ADDRESS, *, wait_for_client_s: float = 0.0,
                 backlog: int = 1024, name: str = "rail_dyn", extra_topics: tuple = (),
                 say: Optional[Callable[[str], None]] = None, field: str = "--foxglove"):
        self.host, self.port = parse_address(address, field)
        self.extra_topics = tuple(extra_topics)  # served too, written by others (relay)
        try:
            import foxglove  # noqa: F401
        except ImportError as exc:
            raise FoxgloveError(f"{field}: the live view needs the foxglove-sdk package "
                                f"({exc}): pip install foxglove-sdk, or rail_dyn's "
                                f"[foxglove] extra") from None
        if not wait_for_client_s >= 0:
            raise FoxgloveError(f"wait_for_client_s: got {wait_for_client_s!r}; allowed: >= 0")
        if not (isinstance(backlog, int) and backlog >= 1):
            raise FoxgloveError(f"backlog: got {backlog!r}; allowed: an integer >= 1")
        self.wait_for_client_s = float(wait_for_client_s)
        self.backlog, self.name = backlog, name
        self.say = say or (lambda m: None)
        self.server = None
        self.channels: dict = {}
        self.logged: dict = {}
        self.unseen = 0
        self._subscribed = threading.Event()
        self._clients: set = set()
        # transient-local topics (the site, the wheels' defects: sent once, at the start):
        # their last message goes again to a client that subscribes later, as DDS does
        self._latched_topics: set = set()
        self._latched: dict = {}
        self._resend: set = set()
        self._next_time_ns = 0
        self._full = _Counter()

    # ---- the server's callbacks (the SDK's thread)
    def on_subscribe(self, client, channel) -> None:
        self._clients.add(client.id)
        if channel.topic in self._latched_topics:
            self._resend.add(channel.topic)  # sent again from the run's thread (write)
        self._subscribed.set()

    def on_unsubscribe(self, client, channel) -> None:
        pass

    def open(self, topics: list[Topic]) -> "FoxgloveSink":
        import foxglove
        from foxglove.websocket import Capability
        lossy = logging.getLogger(SDK_LOSSY_LOGGER)
        lossy.addHandler(self._full)
        if not lossy.isEnabledFor(logging.INFO):  # the bridge drops what Python would not log
            lossy.setLevel(logging.INFO)
        self._ctx = foxglove.Context()
        try:
            self.server = foxglove.start_server(
                name=self.name, host=self.host, port=self.port, context=self._ctx,
                capabilities=[Capability.Time], server_listener=self,
                supported_encodings=["cdr"], message_backlog_size=self.backlog)
        except Exception as exc:  # noqa: BLE001 - the SDK raises its own error types
            raise FoxgloveError(f"--foxglove {self.host}:{self.port}: no server could start "
                                f"there ({exc}); allowed: a free port (0 picks one)") from None
        self.port = self.server.port
        where = "" if is_loopback(self.host) else " (reachable from the network)"
        self.say(f"foxglove: ws://{self.host}:{self.port}{where}; open it in Foxglove "
                 f"(Open connection -> Foxglove WebSocket)")
        for t in list(topics) + [t for t in self.extra_topics
                                 if t.name not in {x.name for x in topics}]:
            schema = foxglove.Schema(name=t.type, encoding="ros2msg",
                                     data=msgdef(t.type).encode())
            self.channels[t.name] = foxglove.Channel(t.name, schema=schema,
                                                     message_encoding="cdr",
                                                     context=self._ctx)
            self.logged[t.name] = 0
            if t.qos.durability == "transient_local":  # kept as deep as the topic's QoS
                self._latched_topics.add(t.name)
                self._latched[t.name] = collections.deque(maxlen=max(1, min(t.qos.depth,
                                                                            LATCHED_MAX)))
        if self.wait_for_client_s > 0:
            self.say(f"foxglove: waiting up to {self.wait_for_client_s:g} s for a client")
            t0 = time.monotonic()
            if self._subscribed.wait(self.wait_for_client_s):
                # the client subscribes channel by channel: give it the rest of its list
                while time.monotonic() - t0 < self.wait_for_client_s:
                    n = sum(ch.has_sinks() for ch in self.channels.values())
                    time.sleep(0.2)
                    if sum(ch.has_sinks() for ch in self.channels.values()) == n:
                        break
            else:
                self.say("foxglove: no client came; running without one")
        return self

    def write(self, topic: Topic, data: bytes, stamp_ns: int) -> None:
        ch = self.channels.get(topic.name)
        if ch is None:
            return
        self.logged[topic.name] += 1
        if self._resend:
            for name in list(self._resend):
                self._resend.discard(name)
                for old, at in self._latched.get(name, ()):
                    self.channels[name].log(old, log_time=at)
        if topic.name in self._latched_topics:
            self._latched[topic.name].append((data, stamp_ns))
        if not ch.has_sinks():  # nobody subscribed to it: nothing to send
            self.unseen += 1
            return
        ch.log(data, log_time=stamp_ns)
        if stamp_ns >= self._next_time_ns:
            self.server.broadcast_time(stamp_ns)
            self._next_time_ns = stamp_ns + TIME_EVERY_NS

    def relay(self, topic: Topic, data: bytes) -> None:
        """Serve a message another node published (CDR bytes, as DDS carried them): the
        detector's verdicts; its log time is its header's stamp."""
        self.write(topic, data, cdr_stamp_ns(data))

    def close(self) -> None:
        if self.server is not None:
            # the SDK's stop waits for every client's outbox to drain: a stalled client
            # would hold the run's end (and a bag's closing) for ever; it gets STOP_WAIT_S
            stopper = threading.Thread(target=self.server.stop, daemon=True)
            stopper.start()
            stopper.join(STOP_WAIT_S)
            if stopper.is_alive():
                self.say(f"foxglove: a client still had messages queued {STOP_WAIT_S:g} s "
                         f"after the run; left it")
            self.server = None
        for ch in self.channels.values():
            ch.close()
        logging.getLogger(SDK_LOSSY_LOGGER).removeHandler(self._full)
        if self._full.count:
            self.say(f"foxglove: {self._full.count} time(s) a client fell behind by "
                     f"{self.backlog} messages: its oldest were dropped (the run went on)")

    @property
    def clients_behind(self) -> int:
        """How many times a client's outbox filled (the SDK then drops its oldest
        messages; it does not say how many)."""
        return self._full.count

    @property
    def message_count(self) -> int:
        return sum(self.logged.values())


def cdr_stamp_ns(data: bytes) -> int:
    """The ``std_msgs/Header`` stamp a message starts with (its first field), from its CDR
    bytes: after the 4-byte encapsulation header, int32 sec and uint32 nanosec."""
    import struct
    little = len(data) > 1 and data[1] & 1
    sec, nsec = struct.unpack_from("<iI" if little else ">iI", data, 4)
    return sec * 1_000_000_000 + nsec
