// A Foxglove WebSocket client built on Foxglove's own @foxglove/ws-protocol (what the app uses):
// connects with one subprotocol, subscribes to the given topics, and prints one JSON line per event
// (serverInfo, advertise, message with its payload in base64, time) until --seconds pass or the server closes.
"use strict";
const { FoxgloveClient } = require("@foxglove/ws-protocol");
const WebSocket = require("ws");

const [url, subprotocol, topicsArg, secondsArg] = process.argv.slice(2);
const topics = new Set(topicsArg.split(","));
const out = (obj) => process.stdout.write(JSON.stringify(obj) + "\n");
const ws = new WebSocket(url, [subprotocol]);
const client = new FoxgloveClient({ ws });
const subs = new Map();  // subscription id -> topic
client.on("open", () => out({ event: "open", protocol: ws.protocol }));
client.on("error", (e) => out({ event: "error", message: String(e && e.message || e) }));
client.on("serverInfo", (m) => out({ event: "serverInfo", name: m.name, capabilities: m.capabilities }));
client.on("advertise", (channels) => {
  for (const ch of channels) {
    out({ event: "advertise", topic: ch.topic, encoding: ch.encoding, schemaName: ch.schemaName,
          schemaEncoding: ch.schemaEncoding, schema: ch.schema });
    if (topics.has(ch.topic)) subs.set(client.subscribe(ch.id), ch.topic);
  }
});
client.on("message", ({ subscriptionId, timestamp, data }) => {
  const bytes = Buffer.from(data.buffer, data.byteOffset, data.byteLength);
  out({ event: "message", topic: subs.get(subscriptionId), logTime: timestamp.toString(), data: bytes.toString("base64") });
});
client.on("time", ({ timestamp }) => out({ event: "time", timestamp: timestamp.toString() }));
// no process.exit: it would drop what stdout has not yet written to a full pipe (a burst of messages
// right before the close); the process ends once the socket is closed and stdout is drained
const timer = setTimeout(() => { out({ event: "timeout" }); client.close(); }, Number(secondsArg) * 1000);
client.on("close", () => { out({ event: "close" }); clearTimeout(timer); });
