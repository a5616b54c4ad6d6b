# A Foxglove WebSocket viewer (the `websockets` package): subscribes to every channel the
# server advertises, collects message frames for argv[3] seconds and checks each JSON payload
# against the schema advertised for its channel (the first argv[4] per channel). Prints a
# summary: per topic the schema name, the count and the invalid count, and the subprotocol.
import asyncio, json, struct, sys, time

import websockets
from jsonschema import Draft202012Validator

url, protocol, seconds, check = sys.argv[1], sys.argv[2], float(sys.argv[3]), int(sys.argv[4])

async def main():
    out = {"protocol": None, "server": None, "topics": {}, "invalid": 0, "first_invalid": None,
           "unknown_subscription": 0}
    channels, subs = {}, {}
    # A server that is still starting (a container) refuses for a while: retry for 30 s.
    for attempt in range(300):
        try:
            ws = await websockets.connect(url, subprotocols=[protocol], max_size=None)
            break
        except OSError:
            await asyncio.sleep(0.1)
    else:
        sys.exit(f"no server at {url}")
    async with ws:
        out["protocol"] = ws.subprotocol
        t0 = time.monotonic()
        while time.monotonic() - t0 < seconds:
            try:
                frame = await asyncio.wait_for(ws.recv(), timeout=0.2)
            except asyncio.TimeoutError:
                continue
            if isinstance(frame, str):
                m = json.loads(frame)
                if m["op"] == "serverInfo":
                    out["server"] = m["name"]
                elif m["op"] == "advertise":
                    new = []
                    for c in m["channels"]:
                        c["validator"] = Draft202012Validator(json.loads(c["schema"]))
                        channels[c["id"]] = c
                        sid = len(subs) + 1
                        subs[sid] = c["id"]
                        new.append({"id": sid, "channelId": c["id"]})
                        out["topics"].setdefault(c["topic"], {"schemas": [], "count": 0, "invalid": 0, "first_s": None, "last_s": None})
                        out["topics"][c["topic"]]["schemas"].append(c["schemaName"])
                    await ws.send(json.dumps({"op": "subscribe", "subscriptions": new}))
                continue
            op, sid, t_ns = struct.unpack_from("<BIQ", frame)
            if op != 1 or sid not in subs:
                out["unknown_subscription"] += 1
                continue
            c = channels[subs[sid]]
            t = out["topics"][c["topic"]]
            t["count"] += 1
            now = time.monotonic() - t0
            t["first_s"] = now if t["first_s"] is None else t["first_s"]
            t["last_s"] = now
            if t["count"] <= check:
                err = next(iter(c["validator"].iter_errors(json.loads(frame[13:]))), None)
                if err is not None:
                    t["invalid"] += 1
                    out["invalid"] += 1
                    out["first_invalid"] = out["first_invalid"] or f'{c["topic"]}: {err.message}'
    print(json.dumps(out))

asyncio.run(main())
