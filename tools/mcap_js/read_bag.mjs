#!/usr/bin/env node
// Independent reader of a vswt bag's .mcap file, on @mcap/core (+ @mcap/nodejs, @mcap/support).
//
//   node tools/mcap_js/read_bag.mjs BAG_DIR_OR_MCAP_FILE
//
// Reads the file with the indexed reader (chunk indexes, summary), decompresses every chunk
// (zstd/lz4 handlers of @mcap/support), reads every message and prints one JSON object:
//   { file, profile, library, messageCount, statisticsMessageCount, logTimeOrdered,
//     startTime, endTime, topics: { name: { count, statisticsCount, messageEncoding,
//     schemaName, schemaEncoding, metadata } }, schemas: { name: { encoding, text } },
//     metadataRecords: [names] }
// Times are nanosecond strings (they exceed 2^53). Errors: one line on stderr, exit 1.

import { open, readdir, stat } from "node:fs/promises";
import path from "node:path";

import { McapIndexedReader } from "@mcap/core";
import { FileHandleReadable } from "@mcap/nodejs";
import { loadDecompressHandlers } from "@mcap/support";

async function mcapFileOf(target) {
  const info = await stat(target);
  if (info.isFile()) {
    return target;
  }
  const names = (await readdir(target)).filter((n) => n.endsWith(".mcap")).sort();
  if (names.length !== 1) {
    throw new Error(`${target} holds ${names.length} .mcap files; expected exactly one`);
  }
  return path.join(target, names[0]);
}

async function main() {
  const target = process.argv[2];
  if (!target) {
    throw new Error("usage: read_bag.mjs BAG_DIR_OR_MCAP_FILE");
  }
  const file = await mcapFileOf(target);
  const handle = await open(file, "r");
  try {
    const decompressHandlers = await loadDecompressHandlers();
    const reader = await McapIndexedReader.Initialize({
      readable: new FileHandleReadable(handle),
      decompressHandlers,
    });
    const topics = {};
    const schemas = {};
    for (const channel of reader.channelsById.values()) {
      const schema = reader.schemasById.get(channel.schemaId);
      if (schema) {
        schemas[schema.name] = {
          encoding: schema.encoding,
          text: new TextDecoder().decode(schema.data),
        };
      }
      topics[channel.topic] = {
        count: 0,
        statisticsCount: Number(reader.statistics?.channelMessageCounts.get(channel.id) ?? 0n),
        messageEncoding: channel.messageEncoding,
        schemaName: schema ? schema.name : "",
        schemaEncoding: schema ? schema.encoding : "",
        metadata: Object.fromEntries(channel.metadata),
      };
    }
    let count = 0;
    let ordered = true;
    let last = -1n;
    let start = null;
    let end = null;
    for await (const message of reader.readMessages({ validateCrcs: true })) {
      const channel = reader.channelsById.get(message.channelId);
      topics[channel.topic].count += 1;
      count += 1;
      if (message.logTime < last) {
        ordered = false;
      }
      last = message.logTime;
      if (start === null || message.logTime < start) start = message.logTime;
      if (end === null || message.logTime > end) end = message.logTime;
    }
    const metadataRecords = [];
    for await (const record of reader.readMetadata()) {
      metadataRecords.push(record.name);
    }
    const out = {
      file,
      profile: reader.header.profile,
      library: reader.header.library,
      messageCount: count,
      statisticsMessageCount: Number(reader.statistics?.messageCount ?? 0n),
      logTimeOrdered: ordered,
      startTime: start === null ? null : start.toString(),
      endTime: end === null ? null : end.toString(),
      chunkCompression: [...new Set(reader.chunkIndexes.map((c) => c.compression))].sort(),
      topics,
      schemas,
      metadataRecords,
    };
    process.stdout.write(JSON.stringify(out, null, 1) + "\n");
  } finally {
    await handle.close();
  }
}

main().catch((err) => {
  const text = String(err && err.message ? err.message : err).split("\n")[0];
  process.stderr.write(`read_bag.mjs: ${text}\n`);
  process.exit(1);
});
