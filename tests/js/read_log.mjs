// Reads an MCAP log the way the Foxglove app does and prints one JSON line per message of the
// topics asked for: its indexed reader (@mcap/core over @mcap/nodejs, zstd chunks through
// @foxglove/wasm-zstd), protobuf messages through protobufjs from the schema's own file descriptor
// set, ROS 2 messages through @foxglove/rosmsg + @foxglove/rosmsg2-serialization (CDR), JSON as JSON.
// Byte fields are printed as {bytes, sha256} so a test can compare them with the files they came from.
//
//   node read_log.mjs LOG.mcap TOPIC[,TOPIC...]
import { createHash } from "node:crypto";
import { open } from "node:fs/promises";

import { parse as parseMessageDefinition } from "@foxglove/rosmsg";
import { MessageReader } from "@foxglove/rosmsg2-serialization";
import * as zstd from "@foxglove/wasm-zstd";
import { McapIndexedReader } from "@mcap/core";
import { FileHandleReadable } from "@mcap/nodejs";
import protobuf from "protobufjs";
import descriptor from "protobufjs/ext/descriptor/index.js";

const [logPath, topicList] = process.argv.slice(2);
const topics = new Set(topicList.split(","));

await zstd.isLoaded;
const handle = await open(logPath, "r");
const reader = await McapIndexedReader.Initialize({
  readable: new FileHandleReadable(handle),
  decompressHandlers: { zstd: (data, size) => zstd.decompress(data, Number(size)) },
});

function protobufDecoder(schema) {
  const set = descriptor.FileDescriptorSet.decode(schema.data);
  const type = protobuf.Root.fromDescriptor(set).lookupType(schema.name);
  return (data) => type.toObject(type.decode(data), { longs: Number, enums: String, bytes: Array });
}

function decoderFor(schema, messageEncoding) {
  if (messageEncoding === "protobuf") return protobufDecoder(schema);
  if (messageEncoding === "cdr") {
    const defs = parseMessageDefinition(new TextDecoder().decode(schema.data), { ros2: true });
    const r = new MessageReader(defs);
    return (data) => r.readMessage(data);
  }
  if (messageEncoding === "json") return (data) => JSON.parse(new TextDecoder().decode(data));
  throw new Error(`no decoder for message encoding ${messageEncoding}`);
}

// byte arrays (protobuf `bytes`, decoded as plain arrays) become their length and digest
function summarise(value, key) {
  if (value instanceof Uint8Array || (key === "data" && Array.isArray(value) && value.every(Number.isInteger))) {
    const bytes = Uint8Array.from(value);
    return { bytes: bytes.length, sha256: createHash("sha256").update(bytes).digest("hex") };
  }
  if (Array.isArray(value)) return value.map((v) => summarise(v));
  if (value && typeof value === "object") {
    return Object.fromEntries(Object.entries(value).map(([k, v]) => [k, summarise(v, k)]));
  }
  return value;
}

const decoders = new Map();
const channelIds = [...reader.channelsById.values()].filter((c) => topics.has(c.topic)).map((c) => c.id);
for await (const msg of reader.readMessages({ topics: [...topics] })) {
  const channel = reader.channelsById.get(msg.channelId);
  if (!channelIds.includes(channel.id)) continue;
  const schema = reader.schemasById.get(channel.schemaId);
  if (!decoders.has(channel.id)) decoders.set(channel.id, decoderFor(schema, channel.messageEncoding));
  const message = decoders.get(channel.id)(msg.data);
  process.stdout.write(
    JSON.stringify({ topic: channel.topic, schema: schema.name, logTime: Number(msg.logTime), message: summarise(message) }) +
      "\n",
  );
}
await handle.close();
