#!/usr/bin/env python3
"""A small Python client for delta-server: a library and a command line.

Two ways in, as the server offers them (docs/SERVER.md):

* :class:`DeltaClient`, over the WebSocket ``/ws`` (needs ``websockets``): a ``hello`` frame, then
  ``state`` frames at the asked-for rate; every command sent is answered, in order, by an ``ack``
  or an ``error`` frame. :meth:`DeltaClient.command` waits for that answer and raises
  :class:`CommandRefused` on an ``error``. ``claim``, ``jog``, ``target``, ``home``, ``estop``,
  ``reset`` and ``release`` are thin wrappers of it. ``connect(..., encoding="msgpack")`` asks for
  MessagePack binary frames (needs ``msgpack``) with the same fields, decoded to the same dicts.
* :class:`RestClient`, over HTTP with the standard library only (``urllib``): ``GET /api/state``
  and the other routes, ``POST`` commands; a refusal raises :class:`HttpError`.

Units are SI throughout, as on the wire: metres, radians, amperes, newtons, seconds. A state frame
is the JSON object the server sends (``seq``, ``t`` (s since the loop started), ``t_ns`` (wall
clock, ns since the Unix epoch), ``ee``/``target``/``setpoint`` ([x, y, z] m), ``joints`` (three of
``theta``, ``theta_target`` rad, ``current``, ``current_expected``, ``current_limit`` A,
``status``, ``paused``, ``pwm``, ...), ``estop``, ``fault``, ``startup``, ``operator``, ...).

Tokens: a server bound to 127.0.0.1 (the default) needs none. Otherwise pass the token it printed
(``--token`` or ``$DELTA_TOKEN``); it goes in the WebSocket subprotocol ``delta-token.TOKEN`` and
in ``Authorization: Bearer TOKEN`` over REST.

Command line (``python delta_client.py --help``)::

    python delta_client.py state                       # GET /api/state, printed as JSON
    python delta_client.py jog 0.002 0 0 --claim me    # claim, jog +2 mm in x, wait, release
    python delta_client.py stream --seconds 2 --out state.csv
    python delta_client.py stream --seconds 2 --encoding msgpack --out state.csv
"""

from __future__ import annotations

import argparse
import asyncio
import collections
import csv
import json
import math
import os
import sys
import urllib.error
import urllib.parse
import urllib.request
from typing import IO, Any, Callable, Iterable

__all__ = [
    "CSV_COLUMNS",
    "CommandRefused",
    "ConnectionLost",
    "DeltaClient",
    "DeltaError",
    "HttpError",
    "RestClient",
    "StateSubscription",
    "connect",
    "csv_row",
    "distance",
    "main",
    "settled",
    "ws_url",
]

#: The WebSocket subprotocol prefix that carries the token (server/src/auth.rs).
SUBPROTOCOL_PREFIX = "delta-token."
#: The default server address (`delta-server serve` listens on 127.0.0.1:8080).
DEFAULT_URL = "http://127.0.0.1:8080"
#: How long to wait for a command's answer, s.
COMMAND_TIMEOUT = 10.0


# --- errors ---------------------------------------------------------------------------------------


class DeltaError(Exception):
    """Anything this client reports as a failure."""


class CommandRefused(DeltaError):
    """The server answered a WebSocket message with an ``error`` frame: nothing changed.

    ``message`` is the server's reason (for people); ``command`` the message's ``type`` when the
    server could read it (``"jog"``, ...), else ``None`` (unreadable JSON, an unknown type).
    """

    def __init__(self, message: str, command: str | None = None):
        super().__init__(f"{command or 'message'} refused: {message}")
        self.message = message
        self.command = command


class HttpError(DeltaError):
    """An HTTP request (REST, or the WebSocket upgrade) was answered with an error status.

    ``status`` is the HTTP status (401 without the token, 403 while someone else holds control,
    409 e-stop or fault, 422 a bad number, 429 rate limit, ...); ``message`` the server's ``error``.
    """

    def __init__(self, status: int, message: str):
        super().__init__(f"HTTP {status}: {message}")
        self.status = status
        self.message = message


class ConnectionLost(DeltaError):
    """The WebSocket closed (the server shut down, or gave a stalled client up)."""


# --- helpers --------------------------------------------------------------------------------------


ENCODINGS = ("json", "msgpack")


def ws_url(
    base: str, hz: float | None = None, traces: bool = False, encoding: str = "json"
) -> str:
    """The WebSocket URL for a server at ``base`` (``http://HOST:PORT``, or already ``ws://...``).

    ``hz`` asks for that state rate (1 to the loop rate; the server's default is 60); ``encoding``
    ``"msgpack"`` for MessagePack binary frames with the same fields (needs ``msgpack``).
    """
    if encoding not in ENCODINGS:
        raise ValueError(f"encoding must be one of {ENCODINGS}, not {encoding!r}")
    parts = urllib.parse.urlsplit(base)
    scheme = {"http": "ws", "https": "wss"}.get(parts.scheme, parts.scheme)
    path = parts.path.rstrip("/")
    if not path.endswith("/ws"):
        path += "/ws"
    query = dict(urllib.parse.parse_qsl(parts.query))
    if hz is not None:
        query["hz"] = f"{hz:g}"
    if traces:
        query["traces"] = "true"
    if encoding != "json":
        query["encoding"] = encoding
    return urllib.parse.urlunsplit(
        (scheme, parts.netloc, path, urllib.parse.urlencode(query), "")
    )


def distance(a: Iterable[float], b: Iterable[float]) -> float:
    """Euclidean distance between two points, m."""
    return math.sqrt(sum((x - y) ** 2 for x, y in zip(a, b, strict=True)))


# --- CSV ------------------------------------------------------------------------------------------

_JOINT_FIELDS = (
    "theta",  # measured θ1, rad
    "theta_target",  # θ1 the controller drives towards, rad
    "current",  # measured coil current, A
    "current_expected",  # the static model's current for the measured pose, A
    "current_limit",  # the current the joint may draw now, A
    "pwm",  # signed PWM duty written this cycle
    "status",  # tracking | limiting | saturated | estop | fault
    "paused",  # the current limit has paused this joint's PID
)

#: The columns :meth:`DeltaClient.stream_csv` writes, named after the state's fields: ``ee_x`` is
#: ``ee[0]``, ``joint1_current`` is ``joints[1].current``, and so on. SI units (m, rad, A); ``t_ns``
#: wall clock (ns since the Unix epoch), ``t`` loop time (s since the loop started).
CSV_COLUMNS = (
    ["t_ns", "seq", "t", "mode", "estop"]
    + [f"{v}_{a}" for v in ("ee", "target", "setpoint") for a in "xyz"]
    + [f"joint{i}_{f}" for i in range(3) for f in _JOINT_FIELDS]
)


def csv_row(state: dict[str, Any]) -> list[Any]:
    """One state frame as a row of :data:`CSV_COLUMNS`."""
    row: list[Any] = [state["t_ns"], state["seq"], state["t"], state["mode"], state["estop"]]
    for key in ("ee", "target", "setpoint"):
        row.extend(state[key])
    for joint in state["joints"]:
        row.extend(joint.get(f) for f in _JOINT_FIELDS)
    return row


# --- WebSocket ------------------------------------------------------------------------------------


class StateSubscription:
    """The state frames that arrive from now on, oldest first (see :meth:`DeltaClient.subscribe`).

    Holds up to ``maxsize`` frames; beyond that the oldest are dropped and counted in ``dropped``.
    """

    def __init__(self, client: "DeltaClient", maxsize: int):
        self._client = client
        self._frames: collections.deque[dict[str, Any] | None] = collections.deque()
        self._maxsize = maxsize
        self._ready = asyncio.Event()
        self.dropped = 0

    def _put(self, frame: dict[str, Any] | None) -> None:
        if frame is not None and len(self._frames) >= self._maxsize:
            self._frames.popleft()
            self.dropped += 1
        self._frames.append(frame)
        self._ready.set()

    async def next(self, timeout: float | None = None) -> dict[str, Any]:
        """The next state frame; :class:`ConnectionLost` once the socket has closed."""
        while not self._frames:
            self._ready.clear()
            try:
                await asyncio.wait_for(self._ready.wait(), timeout)
            except asyncio.TimeoutError:
                raise TimeoutError(f"no state frame within {timeout} s") from None
        frame = self._frames.popleft()
        if frame is None:
            self._frames.appendleft(None)  # stays closed
            raise ConnectionLost(self._client.closed_reason or "the connection closed")
        return frame

    def close(self) -> None:
        """Stops collecting frames."""
        self._client._subscribers.discard(self)

    async def __aenter__(self) -> "StateSubscription":
        return self

    async def __aexit__(self, *exc: object) -> None:
        self.close()

    def __aiter__(self) -> "StateSubscription":
        return self

    async def __anext__(self) -> dict[str, Any]:
        try:
            return await self.next()
        except ConnectionLost:
            raise StopAsyncIteration from None


class DeltaClient:
    """One WebSocket connection to delta-server. Make one with :func:`connect`.

    A reader task takes every frame as it arrives: ``state`` frames update :attr:`state` and go to
    every :class:`StateSubscription`; ``ack`` and ``error`` frames answer the commands sent, in the
    order they were sent (the server answers each connection's messages in order). Use as an async
    context manager, or call :meth:`close`.
    """

    def __init__(self, socket: Any, hello: dict[str, Any]):
        self._socket = socket
        #: The server's first frame: ``protocol``, ``server`` (version), ``driver``, ``robot``.
        self.hello = hello
        #: The latest state frame, ``None`` before the first.
        self.state: dict[str, Any] | None = None
        #: Frames the server dropped because this client was too slow (its ``dropped`` notices).
        self.dropped_frames = 0
        #: Why the connection ended, once it has.
        self.closed_reason: str | None = None
        self._pending: collections.deque[asyncio.Future[dict[str, Any]]] = collections.deque()
        self._send_lock = asyncio.Lock()
        self._subscribers: set[StateSubscription] = set()
        self._reader = asyncio.ensure_future(self._read())

    # The reading side.

    async def _read(self) -> None:
        from websockets.exceptions import ConnectionClosed

        try:
            async for raw in self._socket:
                self._dispatch(decode_frame(raw))
            self.closed_reason = _close_reason(self._socket)
        except ConnectionClosed as e:
            self.closed_reason = f"the connection closed ({e})"
        except Exception as e:  # a frame this client cannot read: end the connection loudly
            self.closed_reason = f"the reader failed: {e!r}"
            await self._socket.close()
        finally:
            reason = self.closed_reason or "the connection closed"
            while self._pending:
                future = self._pending.popleft()
                if not future.done():
                    future.set_exception(ConnectionLost(reason))
            for subscriber in list(self._subscribers):
                subscriber._put(None)

    def _dispatch(self, frame: dict[str, Any]) -> None:
        kind = frame.get("type")
        if kind == "state":
            self.state = frame
            for subscriber in list(self._subscribers):
                subscriber._put(frame)
        elif kind in ("ack", "error"):
            if not self._pending:
                return  # an answer to nothing this client waits for
            future = self._pending.popleft()
            if future.done():
                return  # its sender gave up waiting
            if kind == "ack":
                future.set_result(frame)
            else:
                future.set_exception(
                    CommandRefused(frame.get("message", ""), frame.get("command"))
                )
        elif kind == "dropped":
            self.dropped_frames += int(frame.get("frames", 0))
        # `hello` came first and `trace` batches are not used here; unknown types are ignored, as
        # the protocol only ever adds.

    # Commands.

    async def command(
        self, message: dict[str, Any], timeout: float = COMMAND_TIMEOUT
    ) -> dict[str, Any]:
        """Sends one message (``{"type": ..., ...}``) and returns its ``ack`` frame.

        The ack carries ``command`` (the type), ``target`` (the target after it, m) and
        ``clamped`` (a jog cut short at the workspace's edge). Raises :class:`CommandRefused` on
        an ``error`` frame, :class:`ConnectionLost` if the socket closes first.
        """
        if self.closed_reason is not None:
            raise ConnectionLost(self.closed_reason)
        loop = asyncio.get_running_loop()
        future: asyncio.Future[dict[str, Any]] = loop.create_future()
        async with self._send_lock:
            # Queued before it is sent, under the lock: answers come back in the order sent.
            self._pending.append(future)
            await self._socket.send(json.dumps(message))
        try:
            # On a timeout the future is cancelled; its answer, when it comes, is passed over.
            return await asyncio.wait_for(future, timeout)
        except asyncio.TimeoutError:
            raise TimeoutError(f"no answer to {message.get('type')} within {timeout} s") from None

    async def claim(self, name: str | None = None) -> dict[str, Any]:
        """Takes control under ``name`` (others see "control is held by NAME"), for as long as this
        connection lives."""
        message: dict[str, Any] = {"type": "claim"}
        if name is not None:
            message["name"] = name
        return await self.command(message)

    async def release(self) -> dict[str, Any]:
        """Gives control back."""
        return await self.command({"type": "release"})

    async def jog(self, dx: float = 0.0, dy: float = 0.0, dz: float = 0.0) -> dict[str, Any]:
        """Moves the target by (dx, dy, dz), m. The ack's ``target`` is the new target."""
        return await self.command({"type": "jog", "dx": dx, "dy": dy, "dz": dz})

    async def target(self, x: float, y: float, z: float) -> dict[str, Any]:
        """Sets the target to (x, y, z), m."""
        return await self.command({"type": "target", "x": x, "y": y, "z": z})

    async def home(self) -> dict[str, Any]:
        """Targets the home pose."""
        return await self.command({"type": "home"})

    async def estop(self) -> dict[str, Any]:
        """Latches the e-stop: coils unpowered until :meth:`reset`."""
        return await self.command({"type": "estop"})

    async def reset(self) -> dict[str, Any]:
        """Clears a latched e-stop or fault; the robot holds where it is."""
        return await self.command({"type": "reset"})

    # States.

    def subscribe(self, maxsize: int = 100_000) -> StateSubscription:
        """Collects every state frame from now on (``async with client.subscribe() as states``)."""
        subscription = StateSubscription(self, maxsize)
        if self.closed_reason is not None:
            subscription._put(None)
        else:
            self._subscribers.add(subscription)
        return subscription

    async def next_state(self, timeout: float | None = COMMAND_TIMEOUT) -> dict[str, Any]:
        """The next state frame to arrive."""
        async with self.subscribe() as states:
            return await states.next(timeout)

    async def wait_state(
        self,
        condition: Callable[[dict[str, Any]], bool],
        timeout: float = 30.0,
        what: str = "the condition",
    ) -> dict[str, Any]:
        """The first state frame, the latest one included, for which ``condition`` holds.

        Raises ``TimeoutError`` (naming ``what`` and showing the last frame) after ``timeout`` s.
        """
        if self.state is not None and condition(self.state):
            return self.state
        last = self.state
        loop = asyncio.get_running_loop()
        deadline = loop.time() + timeout
        async with self.subscribe() as states:
            while True:
                left = deadline - loop.time()
                try:
                    if left <= 0:
                        raise TimeoutError
                    state = await states.next(left)
                except TimeoutError:
                    raise TimeoutError(
                        f"no state with {what} within {timeout} s; the last: {json.dumps(last)}"
                    ) from None
                last = state
                if condition(state):
                    return state

    async def stream_csv(
        self, out: str | os.PathLike[str] | IO[str], seconds: float
    ) -> int:
        """Writes the state frames of the next ``seconds`` of loop time to ``out`` (a path or an
        open text file) as CSV, :data:`CSV_COLUMNS` first; returns the rows written.

        Time is the loop's (``t``), from the first frame written: a busy machine that delays the
        frames delays the end too, so the file always spans ``seconds`` of the robot's time.
        """
        if isinstance(out, (str, os.PathLike)):
            with open(out, "w", newline="", encoding="utf-8") as f:
                return await self.stream_csv(f, seconds)
        writer = csv.writer(out)
        writer.writerow(CSV_COLUMNS)
        rows = 0
        async with self.subscribe() as states:
            first = await states.next(COMMAND_TIMEOUT)
            # Less a microsecond, far below a loop period: `t` is a running sum, and a frame due
            # exactly `seconds` after the first may read a hair early and make one row too many.
            end = first["t"] + seconds - 1e-6
            state = first
            while state["t"] < end:
                writer.writerow(csv_row(state))
                rows += 1
                state = await states.next(COMMAND_TIMEOUT)
        return rows

    # The connection.

    async def close(self) -> None:
        """Closes the connection (an operator's control ends with it: the robot holds)."""
        await self._socket.close()
        try:
            await self._reader
        except Exception:
            pass

    async def __aenter__(self) -> "DeltaClient":
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.close()


def decode_frame(raw: str | bytes) -> dict[str, Any]:
    """One server frame as a dict: a text frame is JSON, a binary one MessagePack (the server
    sends binary only to a client that asked for ``encoding="msgpack"``)."""
    if isinstance(raw, bytes):
        import msgpack

        return msgpack.unpackb(raw, raw=False)
    return json.loads(raw)


def _close_reason(socket: Any) -> str:
    code = getattr(socket, "close_code", None)
    reason = getattr(socket, "close_reason", None)
    return f"the connection closed ({code} {reason or ''})".rstrip()


async def connect(
    url: str = DEFAULT_URL,
    token: str | None = None,
    hz: float | None = None,
    open_timeout: float = 10.0,
    encoding: str = "json",
) -> DeltaClient:
    """Connects to the server at ``url`` (``http://HOST:PORT`` or a ``ws://.../ws`` URL), with the
    ``token`` where one is needed, the state rate ``hz`` (default: the server's, 60 Hz) and the
    frames' ``encoding`` (``"json"``, or ``"msgpack"``: the same fields, a third fewer bytes), and
    waits for its ``hello``.

    Raises :class:`HttpError` when the upgrade is refused (401 without the right token, 403 from a
    refused origin, 422 for a bad ``hz``, 400 for an unknown encoding, 429 locked out).
    """
    from websockets.asyncio.client import connect as ws_connect
    from websockets.exceptions import InvalidStatus

    protocols = [f"{SUBPROTOCOL_PREFIX}{token}"] if token else None
    try:
        socket = await ws_connect(
            ws_url(url, hz, encoding=encoding),
            subprotocols=protocols,
            open_timeout=open_timeout,
            max_size=4 * 1024 * 1024,  # the hello carries the whole robot description
            compression=None,  # the server offers none
            proxy=None,  # straight to the server, whatever the environment's proxy
        )
    except InvalidStatus as e:
        body = e.response.body.decode("utf-8", "replace") if e.response.body else ""
        raise HttpError(e.response.status_code, _error_text(body)) from None
    try:
        hello = decode_frame(await asyncio.wait_for(socket.recv(), open_timeout))
    except BaseException:
        await socket.close()
        raise
    if hello.get("type") != "hello":
        await socket.close()
        raise DeltaError(f"expected a hello frame first, got {hello.get('type')!r}")
    return DeltaClient(socket, hello)


# --- REST (standard library only) -----------------------------------------------------------------


def _error_text(body: str) -> str:
    try:
        value = json.loads(body)
    except ValueError:
        return body.strip()
    if isinstance(value, dict) and "error" in value:
        return str(value["error"])
    return body.strip()


class RestClient:
    """The REST API with the standard library only (``urllib``), e.g. ``RestClient().state()``.

    Sends the token as ``Authorization: Bearer TOKEN`` when given, and keeps the control lease the
    server hands out (``X-Delta-Lease``) after a ``claim``. Raises :class:`HttpError` on a refusal.
    """

    def __init__(self, url: str = DEFAULT_URL, token: str | None = None, timeout: float = 10.0):
        self.base = url.rstrip("/")
        self.token = token
        self.timeout = timeout
        self.lease: str | None = None
        # Straight to the server, whatever the environment's proxy settings.
        self._opener = urllib.request.build_opener(urllib.request.ProxyHandler({}))

    def request(self, method: str, path: str, body: Any = None) -> Any:
        """``method path`` with ``body`` (JSON-encoded) and the answer's JSON."""
        headers = {"Accept": "application/json"}
        data = None
        if body is not None:
            data = json.dumps(body).encode()
            headers["Content-Type"] = "application/json"
        if self.token:
            headers["Authorization"] = f"Bearer {self.token}"
        if self.lease:
            headers["X-Delta-Lease"] = self.lease
        request = urllib.request.Request(
            self.base + path, data=data, headers=headers, method=method
        )
        try:
            with self._opener.open(request, timeout=self.timeout) as response:
                lease = response.headers.get("X-Delta-Lease")
                if lease:
                    self.lease = lease
                text = response.read().decode("utf-8")
        except urllib.error.HTTPError as e:
            text = e.read().decode("utf-8", "replace")
            raise HttpError(e.code, _error_text(text)) from None
        return json.loads(text) if text.strip() else None

    def get(self, path: str) -> Any:
        """``GET path``."""
        return self.request("GET", path)

    def post(self, path: str, body: Any = None) -> Any:
        """``POST path``; the REST commands take the WebSocket message's fields without ``type``
        (``post("/api/jog", {"dx": 0.001})``)."""
        return self.request("POST", path, body if body is not None else {})

    def state(self) -> dict[str, Any]:
        """``GET /api/state``: the latest state, the same fields as a ``state`` frame."""
        return self.get("/api/state")

    def robot(self) -> dict[str, Any]:
        """``GET /api/robot``: the robot description."""
        return self.get("/api/robot")


# --- command line ---------------------------------------------------------------------------------


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="delta_client.py",
        description="A small client for delta-server (SI units: m, rad, A, s).",
    )
    parser.add_argument(
        "--url", default=os.environ.get("DELTA_URL", DEFAULT_URL),
        help=f"the server (default $DELTA_URL or {DEFAULT_URL})",
    )
    parser.add_argument(
        "--token", default=os.environ.get("DELTA_TOKEN"),
        help="the token the server printed, where it needs one (default $DELTA_TOKEN)",
    )
    sub = parser.add_subparsers(dest="action", required=True)
    sub.add_parser("state", help="print GET /api/state as JSON (standard library only)")
    jog = sub.add_parser("jog", help="jog the target by DX DY DZ m and wait for the robot to get there")
    for axis in ("dx", "dy", "dz"):
        jog.add_argument(axis, type=float, help=f"{axis[1]}, m")
    jog.add_argument("--claim", metavar="NAME", help="take control under NAME first, give it back after")
    jog.add_argument("--tolerance", type=float, default=0.2e-3, help="settled within this, m (default 0.0002)")
    jog.add_argument("--timeout", type=float, default=10.0, help="give up after this, s (default 10)")
    stream = sub.add_parser("stream", help="write state frames to a CSV file")
    stream.add_argument("--seconds", type=float, default=1.0, help="loop time to record, s (default 1)")
    stream.add_argument("--hz", type=float, help="state rate, Hz (default: the server's, 60)")
    stream.add_argument("--out", default="-", help="the CSV file (default: standard output)")
    stream.add_argument(
        "--encoding", choices=ENCODINGS, default="json",
        help="the frames' encoding on the WebSocket (default json; msgpack needs the msgpack package)",
    )
    return parser


def settled(state: dict[str, Any], tolerance: float) -> bool:
    """The setpoint has reached the target and the end-effector is within ``tolerance`` m of it."""
    return (
        distance(state["setpoint"], state["target"]) < 1e-6
        and distance(state["ee"], state["target"]) < tolerance
    )


async def _jog(args: argparse.Namespace) -> None:
    async with await connect(args.url, args.token) as client:
        if args.claim:
            await client.claim(args.claim)
        try:
            ack = await client.jog(args.dx, args.dy, args.dz)
            goal = ack["target"]
            state = await client.wait_state(
                lambda s: s["target"] == goal and settled(s, args.tolerance),
                args.timeout,
                f"the end-effector within {args.tolerance} m of {goal}",
            )
            print(json.dumps({"target": goal, "clamped": ack["clamped"], "ee": state["ee"]}))
        finally:
            if args.claim:
                await client.release()


async def _stream(args: argparse.Namespace) -> None:
    async with await connect(args.url, args.token, hz=args.hz, encoding=args.encoding) as client:
        if args.out == "-":
            rows = await client.stream_csv(sys.stdout, args.seconds)
        else:
            rows = await client.stream_csv(args.out, args.seconds)
        print(f"{rows} rows", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    """The command line; returns the exit status."""
    args = _parser().parse_args(argv)
    try:
        if args.action == "state":
            print(json.dumps(RestClient(args.url, args.token).state(), indent=2))
        elif args.action == "jog":
            asyncio.run(_jog(args))
        elif args.action == "stream":
            asyncio.run(_stream(args))
    except (DeltaError, TimeoutError, OSError) as e:
        print(f"delta_client: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
