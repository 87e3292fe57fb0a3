#!/usr/bin/env node
// Read a wmr_exp run.mcap with Foxglove's TypeScript MCAP reader and validate every message.
//
//   node read_mcap.mjs FILE.mcap [--schema-dir DIR] [--log-times]
//
// Reads FILE with @mcap/core's McapIndexedReader (the indexed reader Foxglove uses for local
// files) through @mcap/nodejs's FileHandleReadable, decompressing zstd / lz4 chunks with
// @foxglove/wasm-zstd / @foxglove/wasm-lz4, and CRC-checking chunks and attachments.
//
// Every message of a "json" channel whose schema encoding is "jsonschema" is decoded (strict
// UTF-8, JSON.parse: no NaN / Infinity) and validated with ajv against the schema text stored in
// the MCAP's own schema record (draft-07 unless the schema's "$schema" names 2019-09 / 2020-12).
// For "foxglove.*" schemas the record text must also equal DIR/<Name>.json byte for byte (DIR
// defaults to wmr_exp/experiment/io/foxglove_schemas of this repo).  Any other encoding is a failure: the
// wmr_exp writer only writes JSON.
//
// Prints one JSON object on stdout (bigint times as decimal strings):
//   { file, header, compressions, statistics, channels: [{id, topic, message_encoding,
//     schema_id, schema_name, schema_encoding, metadata}], topics: {topic: {count, first_log_time,
//     last_log_time, publish_equals_log, sequences_increasing, log_times?}}, message_count,
//     attachments: [{name, media_type, log_time, create_time, size, text}], metadata: [{name,
//     metadata}], metadata_by_name: {name: {key: value}}, schema_checks: [...],
//     validation: {messages_checked, failure_count, failures: [first 20]}, ok }
// Exit status: 0 when everything validated, 1 when any check failed (the first failure is also
// printed on stderr), 2 when the file could not be read at all.

import { open, readFile } from "node:fs/promises";
import path from "node:path";
import { fileURLToPath } from "node:url";

import { McapIndexedReader } from "@mcap/core";
import { FileHandleReadable } from "@mcap/nodejs";
import lz4 from "@foxglove/wasm-lz4";
import zstd from "@foxglove/wasm-zstd";
import Ajv from "ajv";
import Ajv2019 from "ajv/dist/2019.js";
import Ajv2020 from "ajv/dist/2020.js";

const HERE = path.dirname(fileURLToPath(import.meta.url));
const DEFAULT_SCHEMA_DIR = path.resolve(HERE, "..", "..", "wmr_exp", "experiment", "io", "foxglove_schemas");
const MAX_REPORTED_FAILURES = 20;
const TEXT_MEDIA = /^(text\/|application\/(json|yaml|x-yaml)$)/;

function usage(msg) {
  process.stderr.write(`${msg}\nusage: node read_mcap.mjs FILE.mcap [--schema-dir DIR] [--log-times]\n`);
  process.exit(2);
}

function parseArgs(argv) {
  const out = { file: undefined, schemaDir: DEFAULT_SCHEMA_DIR, logTimes: false };
  for (let i = 0; i < argv.length; i++) {
    const a = argv[i];
    if (a === "--schema-dir") {
      if (i + 1 >= argv.length) usage("--schema-dir needs a value");
      out.schemaDir = path.resolve(argv[++i]);
    } else if (a === "--log-times") {
      out.logTimes = true;
    } else if (a.startsWith("--")) {
      usage(`unknown option ${a}`);
    } else if (out.file === undefined) {
      out.file = a;
    } else {
      usage(`unexpected argument ${a}`);
    }
  }
  if (out.file === undefined) usage("missing FILE");
  return out;
}

async function decompressHandlers() {
  await Promise.all([zstd.isLoaded, lz4.isLoaded]);
  return {
    zstd: (buf, size) => new Uint8Array(zstd.decompress(buf, Number(size))),
    lz4: (buf, size) => new Uint8Array(lz4(buf, Number(size))),
  };
}

// one ajv instance per draft, created on first use
const ajvs = new Map();
function ajvFor(schemaObj) {
  const uri = typeof schemaObj.$schema === "string" ? schemaObj.$schema : "";
  let key = "draft-07";
  if (uri.includes("2020-12")) key = "2020-12";
  else if (uri.includes("2019-09")) key = "2019-09";
  else if (uri !== "" && !uri.includes("draft-07")) throw new Error(`unsupported $schema ${uri}`);
  if (!ajvs.has(key)) {
    const Cls = { "draft-07": Ajv, "2019-09": Ajv2019, "2020-12": Ajv2020 }[key];
    // strict: unknown keywords and schema mistakes are errors; union types such as
    // ["number", "null"] are legal JSON Schema and used by the wmr_exp.* schemas.
    ajvs.set(key, new Cls({ strict: true, allowUnionTypes: true, allErrors: false, validateFormats: true }));
  }
  return { ajv: ajvs.get(key), draft: key };
}

function bytesEqual(a, b) {
  if (a.length !== b.length) return false;
  for (let i = 0; i < a.length; i++) if (a[i] !== b[i]) return false;
  return true;
}

async function main() {
  const args = parseArgs(process.argv.slice(2));
  const utf8 = new TextDecoder("utf-8", { fatal: true });
  const failures = [];
  let failureCount = 0;
  const fail = (f) => {
    failureCount += 1;
    if (failures.length < MAX_REPORTED_FAILURES) failures.push(f);
  };

  let handle;
  let reader;
  try {
    handle = await open(args.file, "r");
    reader = await McapIndexedReader.Initialize({
      readable: new FileHandleReadable(handle),
      decompressHandlers: await decompressHandlers(),
    });
  } catch (err) {
    process.stderr.write(`read_mcap: cannot read ${args.file}: ${err?.stack ?? err}\n`);
    await handle?.close();
    process.exit(2);
  }

  try {
    // ---- schemas: compile each once; foxglove.* must equal the vendored file byte for byte
    const validators = new Map(); // schema id -> {validate, draft} | {error}
    const schemaChecks = [];
    for (const [id, schema] of reader.schemasById) {
      const check = { id, name: schema.name, encoding: schema.encoding, size: schema.data.length };
      if (schema.encoding !== "jsonschema") {
        validators.set(id, { error: `schema encoding ${JSON.stringify(schema.encoding)} is not jsonschema` });
        fail({ kind: "schema", schema: schema.name, error: validators.get(id).error });
      } else {
        try {
          const obj = JSON.parse(utf8.decode(schema.data));
          const { ajv, draft } = ajvFor(obj);
          validators.set(id, { validate: ajv.compile(obj), draft });
          check.draft = draft;
          check.compiled = true;
        } catch (err) {
          validators.set(id, { error: `schema does not compile: ${err.message}` });
          fail({ kind: "schema", schema: schema.name, error: validators.get(id).error });
          check.compiled = false;
        }
      }
      if (schema.name.startsWith("foxglove.")) {
        const file = path.join(args.schemaDir, `${schema.name.slice("foxglove.".length)}.json`);
        check.vendored_file = file;
        let vendored;
        try {
          vendored = new Uint8Array(await readFile(file));
        } catch (err) {
          check.equals_vendored = false;
          fail({ kind: "schema-text", schema: schema.name, error: `no vendored schema ${file}: ${err.message}` });
        }
        if (vendored !== undefined) {
          check.equals_vendored = bytesEqual(vendored, schema.data);
          if (!check.equals_vendored) {
            fail({
              kind: "schema-text",
              schema: schema.name,
              error: `schema record (${schema.data.length} bytes) differs from ${file} (${vendored.length} bytes)`,
            });
          }
        }
      }
      schemaChecks.push(check);
    }

    const channels = [];
    for (const [id, ch] of reader.channelsById) {
      const schema = reader.schemasById.get(ch.schemaId);
      channels.push({
        id,
        topic: ch.topic,
        message_encoding: ch.messageEncoding,
        schema_id: ch.schemaId,
        schema_name: schema?.name ?? null,
        schema_encoding: schema?.encoding ?? null,
        metadata: Object.fromEntries(ch.metadata),
      });
      if (ch.messageEncoding !== "json") {
        fail({ kind: "channel", topic: ch.topic, error: `message encoding ${JSON.stringify(ch.messageEncoding)} is not json` });
      }
      if (schema === undefined) {
        fail({ kind: "channel", topic: ch.topic, error: `channel has no schema (schema id ${ch.schemaId})` });
      }
    }

    // ---- messages, in log-time order, CRCs checked
    const topics = {};
    let messagesChecked = 0;
    let messageCount = 0;
    let prevLog = -1n;
    for await (const msg of reader.readMessages({ validateCrcs: true })) {
      messageCount += 1;
      const ch = reader.channelsById.get(msg.channelId);
      const topic = ch?.topic ?? `<unknown channel ${msg.channelId}>`;
      let t = topics[topic];
      if (t === undefined) {
        t = topics[topic] = {
          count: 0, first_log_time: msg.logTime, last_log_time: msg.logTime,
          publish_equals_log: true, sequences_increasing: true, _lastSeq: -1, _times: [],
        };
      }
      t.count += 1;
      if (msg.logTime < t.first_log_time) t.first_log_time = msg.logTime;
      if (msg.logTime > t.last_log_time) t.last_log_time = msg.logTime;
      if (msg.publishTime !== msg.logTime) t.publish_equals_log = false;
      if (msg.sequence <= t._lastSeq) t.sequences_increasing = false;
      t._lastSeq = msg.sequence;
      if (args.logTimes) t._times.push(msg.logTime);
      if (msg.logTime < prevLog) fail({ kind: "order", topic, error: `log time ${msg.logTime} < previous ${prevLog}` });
      prevLog = msg.logTime;

      const where = { topic, log_time: msg.logTime.toString(), sequence: msg.sequence };
      if (ch === undefined) {
        fail({ kind: "message", ...where, error: "message on an unknown channel" });
        continue;
      }
      const v = validators.get(ch.schemaId);
      if (ch.messageEncoding !== "json" || v === undefined || v.validate === undefined) {
        fail({ kind: "message", ...where, error: v?.error ?? "no usable JSON schema / not json" });
        continue;
      }
      let value;
      try {
        value = JSON.parse(utf8.decode(msg.data));
      } catch (err) {
        fail({ kind: "message", ...where, error: `not valid UTF-8 JSON: ${err.message}` });
        continue;
      }
      messagesChecked += 1;
      if (!v.validate(value)) {
        fail({ kind: "message", ...where, schema: reader.schemasById.get(ch.schemaId).name, errors: v.validate.errors });
      }
    }

    // ---- attachments and metadata (attachment CRCs checked)
    const attachments = [];
    for await (const att of reader.readAttachments({ validateCrcs: true })) {
      let text = null;
      if (TEXT_MEDIA.test(att.mediaType)) {
        try {
          text = utf8.decode(att.data);
        } catch (err) {
          fail({ kind: "attachment", name: att.name, error: `not UTF-8: ${err.message}` });
        }
      }
      attachments.push({
        name: att.name, media_type: att.mediaType, log_time: att.logTime.toString(),
        create_time: att.createTime.toString(), size: att.data.length, text,
      });
    }
    const metadata = [];
    for await (const md of reader.readMetadata()) {
      metadata.push({ name: md.name, metadata: Object.fromEntries(md.metadata) });
    }

    const stats = reader.statistics;
    const summary = {
      file: path.resolve(args.file),
      header: { profile: reader.header.profile, library: reader.header.library },
      compressions: [...new Set(reader.chunkIndexes.map((c) => c.compression))].sort(),
      chunk_count: reader.chunkIndexes.length,
      statistics: stats === undefined ? null : {
        message_count: stats.messageCount.toString(),
        schema_count: stats.schemaCount,
        channel_count: stats.channelCount,
        attachment_count: stats.attachmentCount,
        metadata_count: stats.metadataCount,
        chunk_count: stats.chunkCount,
        message_start_time: stats.messageStartTime.toString(),
        message_end_time: stats.messageEndTime.toString(),
        channel_message_counts: Object.fromEntries(
          [...stats.channelMessageCounts].map(([id, n]) => [reader.channelsById.get(id)?.topic ?? String(id), n.toString()]),
        ),
      },
      channels,
      topics: Object.fromEntries(Object.entries(topics).map(([topic, t]) => {
        const out = {
          count: t.count,
          first_log_time: t.first_log_time.toString(),
          last_log_time: t.last_log_time.toString(),
          publish_equals_log: t.publish_equals_log,
          sequences_increasing: t.sequences_increasing,
        };
        if (args.logTimes) out.log_times = t._times.map(String);
        return [topic, out];
      })),
      message_count: messageCount,
      attachments,
      metadata,
      metadata_by_name: Object.fromEntries(metadata.map((m) => [m.name, m.metadata])),
      schema_checks: schemaChecks,
      validation: { messages_checked: messagesChecked, failure_count: failureCount, failures },
      ok: failureCount === 0,
    };
    process.stdout.write(JSON.stringify(summary, (_k, v) => (typeof v === "bigint" ? v.toString() : v), 2) + "\n");
    if (failureCount > 0) {
      process.stderr.write(`read_mcap: ${failureCount} check(s) failed; first: ${JSON.stringify(failures[0], (_k, v) => (typeof v === "bigint" ? v.toString() : v))}\n`);
      process.exitCode = 1;
    }
  } finally {
    await handle.close();
  }
}

main().catch((err) => {
  process.stderr.write(`read_mcap: ${err?.stack ?? err}\n`);
  process.exit(2);
});
