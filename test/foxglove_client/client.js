// A Foxglove WebSocket client as Foxglove's app is one: @foxglove/ws-protocol's FoxgloveClient
// over `ws`, every advertised channel subscribed, each message decoded from its channel's
// ros2msg schema by @foxglove/rosmsg2-serialization. Writes one JSON line per message to
// stdout: {topic, schemaName, logTime (ns, string), msg}; a line {"event": ...} for the
// server's info, its channels, its time and the close. Usage:
//   node client.js ws://127.0.0.1:8765 [--topics a,b] [--stall-after N] [--max N]
// --stall-after N: after N messages stop reading the socket (a client that has stalled).
// --count: decode every message but write only the close line with the count (a reader
// that keeps up: a pipe nobody reads would stall Node's synchronous writes).
"use strict";
const { FoxgloveClient } = require("@foxglove/ws-protocol");
const { parse } = require("@foxglove/rosmsg");
const { MessageReader } = require("@foxglove/rosmsg2-serialization");
const WebSocket = require("ws");

const url = process.argv[2];
const arg = (name, dflt) => {
  const i = process.argv.indexOf(name);
  return i > 0 ? process.argv[i + 1] : dflt;
};
const only = arg("--topics", "") ? new Set(arg("--topics", "").split(",")) : null;
const stallAfter = Number(arg("--stall-after", "0"));
const max = Number(arg("--max", "0"));
const countOnly = process.argv.includes("--count");

const out = (obj) => process.stdout.write(JSON.stringify(obj, (k, v) =>
  typeof v === "bigint" ? v.toString() : (ArrayBuffer.isView(v) ? Array.from(v) : v)) + "\n");

// foxglove-sdk servers name the protocol foxglove.sdk.v1 (the same messages as
// foxglove.websocket.v1, renamed); ws-protocol's client leaves the name to its WebSocket
const ws = new WebSocket(url, ["foxglove.sdk.v1", FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
const client = new FoxgloveClient({ ws });
const readers = new Map(); // subscription id -> {topic, schemaName, reader}
let n = 0;

client.on("serverInfo", (info) => out({ event: "serverInfo", name: info.name,
  capabilities: info.capabilities, supportedEncodings: info.supportedEncodings }));
client.on("advertise", (channels) => {
  for (const ch of channels) {
    out({ event: "channel", topic: ch.topic, encoding: ch.encoding,
      schemaName: ch.schemaName, schemaEncoding: ch.schemaEncoding });
    if (only && !only.has(ch.topic)) continue;
    if (ch.encoding !== "cdr" || ch.schemaEncoding !== "ros2msg") continue;
    const reader = new MessageReader(parse(ch.schema, { ros2: true }));
    const id = client.subscribe(ch.id);
    readers.set(id, { topic: ch.topic, schemaName: ch.schemaName, reader });
  }
});
client.on("time", (t) => { if (!countOnly) out({ event: "time", timestamp: t.timestamp }); });
client.on("message", ({ subscriptionId, timestamp, data }) => {
  const r = readers.get(subscriptionId);
  if (!r) return;
  const bytes = new Uint8Array(data.buffer, data.byteOffset, data.byteLength);
  const msg = r.reader.readMessage(bytes);
  if (!countOnly) out({ topic: r.topic, schemaName: r.schemaName, logTime: timestamp, msg });
  n += 1;
  if (stallAfter && n === stallAfter) {
    out({ event: "stalled", after: n });
    ws._socket.pause(); // stop reading: the server's buffer for this client fills
    setInterval(() => {}, 1000); // a paused socket alone would let Node exit
  }
  if (max && n >= max) {
    out({ event: "done", messages: n });
    client.close();
    process.exit(0);
  }
});
client.on("close", () => { out({ event: "close", messages: n }); process.exit(0); });
client.on("error", (e) => { out({ event: "error", error: String(e && e.message || e) }); });
