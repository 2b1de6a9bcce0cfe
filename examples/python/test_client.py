#!/usr/bin/env python3
"""End-to-end check of delta_client.py against a running delta-server (the simulator).

    python test_client.py --url http://127.0.0.1:PORT [--token TOKEN --private] [--csv FILE]

Claims control, jogs +2 mm in x and waits on the state frames until the end-effector has moved
about 2 mm, streams 1 s of loop time to CSV and checks its rows, columns and values, sends bad
commands and checks the typed errors, releases, and runs the command line's ``state`` and
``stream``. Waits on frames, never for a fixed time. Exits 0 when every check passes; `cargo xtask
test` runs it (tests/python_client.rs) against a server it started.
"""

from __future__ import annotations

import argparse
import asyncio
import csv
import json
import math
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

import delta_client as dc  # noqa: E402

JOG = 0.002  # m
NAME = "python-test"
#: Settled at home: stiction lets each joint rest a count off its target, 0.1 mm all three.
HOME_TOLERANCE = 0.15e-3  # m
JOG_TOLERANCE = 0.2e-3  # m
TEXT_COLUMNS = {"mode", "estop"} | {f"joint{i}_{f}" for i in range(3) for f in ("status", "paused")}
STATUSES = {"tracking", "limiting", "saturated", "estop", "fault"}


def step(text: str) -> None:
    print(f"python client: {text}", flush=True)


def check(condition: bool, what: str) -> None:
    if not condition:
        raise AssertionError(what)


def unfaulted(state: dict) -> dict:
    """The state, after checking that no fault is latched: a latched fault (the coils unpowered)
    fails the check at once, with the server's reason, rather than after a wait's timeout."""
    check(state.get("fault") is None, f"a fault is latched: {json.dumps(state.get('fault'))}")
    check(not state.get("estop"), "the e-stop is latched")
    return state


def check_private(url: str) -> None:
    """Without the token, a private server refuses the state (401), over REST and WebSocket."""
    try:
        dc.RestClient(url).state()
    except dc.HttpError as e:
        check(e.status == 401, f"GET /api/state without the token: {e}")
    else:
        raise AssertionError("GET /api/state without the token succeeded")

    async def upgrade() -> None:
        try:
            client = await dc.connect(url)
        except dc.HttpError as e:
            check(e.status == 401, f"the upgrade without the token: {e}")
        else:
            await client.close()
            raise AssertionError("the WebSocket without the token was let in")

    asyncio.run(upgrade())
    step("without the token: 401 over REST and WebSocket")


def check_csv(path: str, hz: float, seconds: float) -> int:
    """The file :meth:`DeltaClient.stream_csv` wrote: header, one row per frame, finite numbers."""
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    header, rows = rows[0], rows[1:]
    check(header == dc.CSV_COLUMNS, f"header {header}")
    for column in ("t_ns", "seq", "ee_x", "joint0_theta", "joint2_current",
                   "joint1_current_expected", "joint0_status"):
        check(column in header, f"{column} in the header")
    # The stream's rate over `seconds` of loop time: at most every frame due, and at least half.
    check(0.5 * hz * seconds <= len(rows) <= hz * seconds + 2, f"{len(rows)} rows at {hz} Hz")
    index = {name: i for i, name in enumerate(header)}
    previous = None
    for row in rows:
        check(len(row) == len(header), f"row of {len(row)} fields: {row}")
        for name, i in index.items():
            if name in TEXT_COLUMNS:
                continue
            value = float(row[i])
            check(math.isfinite(value), f"{name} = {row[i]}")
        check(row[index["estop"]] == "False", f"the e-stop latched: {row}")
        for j in range(3):
            check(row[index[f"joint{j}_status"]] in STATUSES, f"status {row}")
        t_ns, seq, t = int(row[index["t_ns"]]), int(row[index["seq"]]), float(row[index["t"]])
        check(t_ns > 1_600_000_000 * 10**9, f"t_ns {t_ns} is a wall clock in ns")
        if previous is not None:
            check(seq > previous[1] and t_ns > previous[0] and t > previous[2], f"in order: {row}")
        previous = (t_ns, seq, t)
    t = [float(r[index["t"]]) for r in rows]
    check(t[-1] - t[0] < seconds, f"{t[-1] - t[0]:.3f} s of loop time")
    # Positions are metres: the robot works within a few centimetres of its base's axis.
    for r in rows:
        check(abs(float(r[index["ee_x"]])) < 0.1 and 0.0 < float(r[index["ee_z"]]) < 0.5, f"ee {r}")
    return len(rows)


async def session(url: str, token: str | None, csv_path: str) -> None:
    hz = 60.0
    async with await dc.connect(url, token, hz=hz) as client:
        hello = client.hello
        check(hello["driver"] == "sim" and isinstance(hello["protocol"], int), f"hello {hello}")
        step(f"hello: server {hello['server']}, protocol {hello['protocol']}, driver {hello['driver']}")

        home = await client.wait_state(
            lambda s: unfaulted(s)["startup"] == "ready" and dc.settled(s, HOME_TOLERANCE),
            30.0,
            f"the robot ready and settled within {HOME_TOLERANCE} m of home",
        )
        step(f"settled at {home['ee']} m")

        ack = await client.claim(NAME)
        check(ack["command"] == "claim", f"claim ack {ack}")
        await client.wait_state(lambda s: s.get("operator") == NAME, 10.0, f"operator {NAME}")
        step(f"claimed as {NAME}")

        # The same frames in MessagePack: the same fields, and its commands answered in it.
        async with await dc.connect(url, token, hz=hz, encoding="msgpack") as packed:
            check(packed.hello["robot"] == hello["robot"], "the MessagePack hello's robot")
            frame = await packed.next_state()
            check(sorted(frame) == sorted(client.state), f"MessagePack state fields {sorted(frame)}")
            check(
                sorted(frame["joints"][0]) == sorted(client.state["joints"][0]),
                "MessagePack joint fields",
            )
            try:
                await packed.command({"type": "fly"})
            except dc.CommandRefused as e:
                check("fly" in e.message, f"MessagePack error frame {e}")
            else:
                raise AssertionError("an unknown command was accepted over MessagePack")
            step(f"MessagePack frames: {len(frame)} fields like JSON's, errors answered in it")

        # Anyone else is refused while this client holds control.
        async with await dc.connect(url, token) as other:
            try:
                await other.jog(dx=JOG)
            except dc.CommandRefused as e:
                check(e.command == "jog" and NAME in e.message, f"another client's jog: {e}")
                step(f"another client's jog refused: {e.message}")
            else:
                raise AssertionError("another client jogged while control was held")

        before = client.state
        ack = await client.jog(dx=JOG)
        check(ack["command"] == "jog" and ack["clamped"] is False, f"jog ack {ack}")
        goal = ack["target"]
        check(abs(goal[0] - before["target"][0] - JOG) < 1e-12, f"target {goal} after {before['target']}")
        check(goal[1:] == before["target"][1:], f"y, z unchanged: {goal}")
        after = await client.wait_state(
            lambda s: unfaulted(s)["target"] == goal and dc.settled(s, JOG_TOLERANCE),
            30.0,
            f"the end-effector within {JOG_TOLERANCE} m of {goal}",
        )
        moved = [a - b for a, b in zip(after["ee"], before["ee"])]
        check(abs(moved[0] - JOG) < 0.3e-3, f"moved {moved} m, not {JOG} m in x")
        check(abs(moved[1]) < 0.3e-3 and abs(moved[2]) < 0.3e-3, f"moved {moved} m off x")
        step(f"jogged {JOG} m in x: the end-effector moved {[round(m * 1e3, 3) for m in moved]} mm")

        rows = await client.stream_csv(csv_path, 1.0)
        check(rows == check_csv(csv_path, hz, 1.0), "rows written as counted")
        step(f"streamed 1 s of loop time to CSV: {rows} rows of {len(dc.CSV_COLUMNS)} columns")

        for bad, command, words in [
            ({"type": "jog", "dx": 5.0}, "jog", "dx"),
            ({"type": "target", "x": 0.0, "y": 0.0, "z": 1.0}, "target", "unreachable"),
            ({"type": "fly"}, None, "fly"),
        ]:
            try:
                await client.command(bad)
            except dc.CommandRefused as e:
                check(e.command == command and words in e.message, f"{bad}: {e}")
                step(f"{json.dumps(bad)} refused: {e.message}")
            else:
                raise AssertionError(f"{bad} was accepted")
        state = await client.next_state()
        check(unfaulted(state)["target"] == goal, f"the refusals changed the target: {state['target']}")

        ack = await client.release()
        check(ack["command"] == "release", f"release ack {ack}")
        await client.wait_state(lambda s: "operator" not in s, 10.0, "no operator")
        step("released")

    state = dc.RestClient(url, token).state()
    check(state["target"] == goal and "operator" not in state, f"GET /api/state {state}")
    step(f"GET /api/state: seq {state['seq']}, target {state['target']} m, no operator")


def command_line(url: str, token: str | None, directory: str) -> None:
    """The command line's `state` and `stream`, as a person runs them."""
    script = os.path.join(HERE, "delta_client.py")
    base = [sys.executable, script, "--url", url] + (["--token", token] if token else [])
    run = lambda *args: subprocess.run(  # noqa: E731
        base + list(args), capture_output=True, text=True, timeout=60
    )
    done = run("state")
    check(done.returncode == 0, f"state: {done.stderr}")
    check("ee" in json.loads(done.stdout), f"state printed {done.stdout[:200]}")
    out = os.path.join(directory, "cli.csv")
    done = run("stream", "--seconds", "0.5", "--hz", "20", "--out", out)
    check(done.returncode == 0, f"stream: {done.stderr}")
    with open(out, newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    check(rows[0] == dc.CSV_COLUMNS and 5 <= len(rows) - 1 <= 12, f"{len(rows) - 1} rows at 20 Hz")
    step(f"the command line: state, and stream 0.5 s at 20 Hz: {len(rows) - 1} rows")
    done = run("stream", "--seconds", "0.5", "--hz", "20", "--encoding", "msgpack", "--out", out)
    check(done.returncode == 0, f"stream --encoding msgpack: {done.stderr}")
    with open(out, newline="", encoding="utf-8") as f:
        packed = list(csv.reader(f))
    check(packed[0] == dc.CSV_COLUMNS and 5 <= len(packed) - 1 <= 12, f"{len(packed) - 1} rows")
    step(f"stream --encoding msgpack 0.5 s at 20 Hz: {len(packed) - 1} rows")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--url", required=True)
    parser.add_argument("--token")
    parser.add_argument("--private", action="store_true", help="the server runs with --private")
    parser.add_argument("--csv", help="where to write the streamed CSV (default: a temporary file)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as directory:
        csv_path = args.csv or os.path.join(directory, "state.csv")
        if args.private:
            check_private(args.url)
        asyncio.run(asyncio.wait_for(session(args.url, args.token, csv_path), 120.0))
        command_line(args.url, args.token, directory)
    step("every check passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
