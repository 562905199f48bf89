// Reads an MCAP file with Foxglove's official TypeScript reader, @mcap/core (what Foxglove Studio
// and Lichtblick use), and prints what it read as one JSON object on stdout:
//
//   node read_mcap.mjs FILE
//
// "stream": McapStreamReader over the whole file, in file order (works on a .partial too);
// "indexed": McapIndexedReader through the summary, chunk indexes and message indexes, in log-time
// order (null when the file has no footer, as a .partial has not). Each lists the messages per
// topic, the attachments, and a digest of (topic, log time, payload) in the order read, so the
// caller can check that every message was read, in log-time order, with the bytes the file holds.
// Any exception the readers throw is reported in "error" (exit status 1).
import { createHash } from "node:crypto";
import { open } from "node:fs/promises";

import { McapIndexedReader, McapStreamReader } from "@mcap/core";
import zstd from "@foxglove/wasm-zstd";

const decompressHandlers = {
  zstd: (buffer, decompressedSize) => zstd.decompress(buffer, Number(decompressedSize)),
};

function tally() {
  return { messages: 0, topics: {}, attachments: [], ordered: true, last: -1n, hash: createHash("sha256") };
}

function addMessage(t, topic, logTime, data) {
  t.messages += 1;
  t.topics[topic] = (t.topics[topic] ?? 0) + 1;
  if (logTime < t.last) t.ordered = false;
  if (logTime > t.last) t.last = logTime;
  t.hash.update(`${topic}\n${logTime}\n${data.length}\n`);
  t.hash.update(data);
}

function done(t) {
  return { messages: t.messages, topics: t.topics, attachments: t.attachments,
           log_time_order: t.ordered, digest: t.hash.digest("hex") };
}

async function readStream(bytes) {
  const reader = new McapStreamReader({ decompressHandlers, validateCrcs: true });
  reader.append(bytes);
  const channels = new Map();
  const t = tally();
  let footer = false;
  for (let record; (record = reader.nextRecord()); ) {
    if (record.type === "Channel") channels.set(record.id, record);
    else if (record.type === "Message") addMessage(t, channels.get(record.channelId).topic, record.logTime, record.data);
    else if (record.type === "Attachment") t.attachments.push({ name: record.name, media_type: record.mediaType, size: record.data.length });
    else if (record.type === "Footer") footer = true;
  }
  return { ...done(t), footer, complete: reader.done() };
}

async function readIndexed(handle) {
  const readable = {
    size: async () => BigInt((await handle.stat()).size),
    read: async (offset, length) => {
      const out = new Uint8Array(Number(length));
      const { bytesRead } = await handle.read(out, 0, out.length, Number(offset));
      if (bytesRead !== out.length) throw new Error(`short read at ${offset}`);
      return out;
    },
  };
  const reader = await McapIndexedReader.Initialize({ readable, decompressHandlers });
  const t = tally();
  for await (const message of reader.readMessages({ validateCrcs: true })) {
    addMessage(t, reader.channelsById.get(message.channelId).topic, message.logTime, message.data);
  }
  for await (const a of reader.readAttachments({ validateCrcs: true })) {
    t.attachments.push({ name: a.name, media_type: a.mediaType, size: a.data.length });
  }
  return { ...done(t), chunks: reader.chunkIndexes.length,
           chunks_without_message_indexes: reader.chunkIndexes.filter((c) => c.messageIndexOffsets.size === 0).length,
           statistics_messages: reader.statistics ? Number(reader.statistics.messageCount) : null };
}

const path = process.argv[2];
const out = { file: path, stream: null, indexed: null, error: null };
try {
  await zstd.isLoaded;
  const handle = await open(path, "r");
  try {
    const bytes = new Uint8Array(await handle.readFile());
    out.stream = await readStream(bytes);
    if (out.stream.footer) out.indexed = await readIndexed(handle);
  } finally {
    await handle.close();
  }
} catch (err) {
  out.error = `${err?.name ?? "Error"}: ${err?.message ?? err}`;
}
process.stdout.write(JSON.stringify(out) + "\n");
process.exitCode = out.error ? 1 : 0;
