// Validates an MCAP file with the reference TypeScript reader (@mcap/core) and prints a JSON
// summary on stdout. Used by AVE's tests (tests/ingest/recording) on the logs ave_recording writes.
//   node validate.mjs FILE.mcap
// Reads the file twice: McapIndexedReader (footer -> summary CRC -> chunk indexes -> every message,
// chunk CRCs checked) and McapStreamReader (every record from the start, chunk CRCs checked), and
// checks the data section CRC stored in DataEnd against the bytes. Exit 0 and {"ok": true, ...}
// when everything agrees; exit 1 and {"ok": false, "error": ...} otherwise.
import { McapIndexedReader, McapStreamReader } from "@mcap/core";
import { FileHandleReadable } from "@mcap/nodejs";
import { loadDecompressHandlers } from "@mcap/support";
import { crc32 } from "@foxglove/crc";
import { open, readFile } from "node:fs/promises";

const str = (v) => (typeof v === "bigint" ? v.toString() : v);

async function indexed(path, decompressHandlers) {
  const handle = await open(path, "r");
  try {
    const reader = await McapIndexedReader.Initialize({ readable: new FileHandleReadable(handle), decompressHandlers });
    const counts = {};
    let first, last, n = 0, prevInChannel = new Map();
    for await (const m of reader.readMessages({ validateCrcs: true })) {
      const ch = reader.channelsById.get(m.channelId);
      if (!ch) throw new Error(`message on unknown channel ${m.channelId}`);
      counts[ch.topic] = (counts[ch.topic] ?? 0) + 1;
      if (ch.messageEncoding === "json") JSON.parse(new TextDecoder("utf-8", { fatal: true }).decode(m.data));
      if (first === undefined || m.logTime < first) first = m.logTime;
      if (last === undefined || m.logTime > last) last = m.logTime;
      prevInChannel.set(m.channelId, m.sequence);
      ++n;
    }
    const st = reader.statistics;
    if (st && st.messageCount !== BigInt(n)) throw new Error(`statistics count ${st.messageCount} != ${n} read`);
    return {
      header: reader.header,
      messageCount: n,
      messageCounts: counts,
      startTime: str(first ?? 0n),
      endTime: str(last ?? 0n),
      chunkCount: reader.chunkIndexes.length,
      compression: [...new Set(reader.chunkIndexes.map((c) => c.compression))].sort(),
      schemas: [...reader.schemasById.values()].map((s) => ({ id: s.id, name: s.name, encoding: s.encoding })),
      channels: [...reader.channelsById.values()].map((c) => ({
        id: c.id, topic: c.topic, schemaId: c.schemaId, messageEncoding: c.messageEncoding,
        metadata: Object.fromEntries(c.metadata),
      })),
      metadataCount: reader.metadataIndexes.length,
      statistics: st ? { messageCount: str(st.messageCount), chunkCount: st.chunkCount,
                         messageStartTime: str(st.messageStartTime), messageEndTime: str(st.messageEndTime) } : null,
      dataEndOffset: reader.dataEndOffset,
      dataSectionCrc: reader.dataSectionCrc,
    };
  } finally {
    await handle.close();
  }
}

function stream(bytes, decompressHandlers) {
  const reader = new McapStreamReader({ decompressHandlers, validateCrcs: true });
  // Feed in pieces, as a live stream would arrive.
  const piece = 64 * 1024;
  const counts = {};
  const channels = new Map();
  let n = 0, footer = false, dataEnd;
  for (let off = 0; off < bytes.length; off += piece) {
    reader.append(bytes.subarray(off, Math.min(bytes.length, off + piece)));
    for (let r; (r = reader.nextRecord()); ) {
      if (r.type === "Channel") channels.set(r.id, r);
      else if (r.type === "Message") {
        const ch = channels.get(r.channelId);
        if (!ch) throw new Error(`stream: message on channel ${r.channelId} before its Channel record`);
        counts[ch.topic] = (counts[ch.topic] ?? 0) + 1;
        ++n;
      } else if (r.type === "DataEnd") dataEnd = r;
      else if (r.type === "Footer") footer = true;
    }
  }
  if (!reader.done() || !footer) throw new Error("stream: file does not end with a Footer and magic");
  return { messageCount: n, messageCounts: counts, dataSectionCrc: dataEnd?.dataSectionCrc };
}

async function main() {
  const path = process.argv[2];
  if (!path) {
    console.error("usage: node validate.mjs FILE.mcap");
    process.exit(2);
  }
  try {
    const decompressHandlers = await loadDecompressHandlers();
    const idx = await indexed(path, decompressHandlers);
    const bytes = new Uint8Array(await readFile(path));
    const st = stream(bytes, decompressHandlers);
    const stored = idx.dataSectionCrc;
    const computed = crc32(bytes.subarray(0, Number(idx.dataEndOffset)));
    if (stored !== undefined && stored !== computed)
      throw new Error(`data section CRC ${computed} != stored ${stored}`);
    if (st.messageCount !== idx.messageCount) throw new Error(`stream read ${st.messageCount} messages, indexed ${idx.messageCount}`);
    for (const [topic, count] of Object.entries(idx.messageCounts))
      if (st.messageCounts[topic] !== count) throw new Error(`topic ${topic}: stream ${st.messageCounts[topic]}, indexed ${count}`);
    const { dataEndOffset, dataSectionCrc, ...rest } = idx;
    console.log(JSON.stringify({ ok: true, ...rest, dataSectionCrcChecked: stored !== undefined,
                                 dataEndOffset: str(dataEndOffset), stream: st }));
  } catch (e) {
    console.log(JSON.stringify({ ok: false, error: String(e?.message ?? e) }));
    process.exit(1);
  }
}

await main();
