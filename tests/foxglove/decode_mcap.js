#!/usr/bin/env node
// Decodes every message of MCAP files with the clients Foxglove itself uses, and fails on the
// first one that does not decode:
//   node decode_mcap.js FILE [--expect TOPIC,TOPIC,...] [--layout LAYOUT] [FILE ...] ...
// Per file:
// - @mcap/core's McapStreamReader (every record, chunk CRCs checked) and McapIndexedReader (the
//   summary's index, as Foxglove opens a file) must read the same number of messages;
// - `jsonschema` channels: the message is JSON that the embedded schema accepts (ajv); for a
//   `foxglove.*` schema also the schema @foxglove/schemas publishes for that name, and the
//   embedded schema must have the published one's shape (field names, types, required fields,
//   enum values); a message with a `timestamp` field must carry its MCAP log time;
// - `ros2msg` + `cdr` channels: decoded by @foxglove/rosmsg2-serialization from the embedded
//   message definition; a sensor_msgs/msg/Image must be mono8 with step * height data bytes and
//   header.stamp equal to its log time; a Foxglove schema under its ROS 2 name
//   (foxglove_msgs/msg/X) must have the fields @foxglove/schemas generates for X and carry its
//   log time (PosesInFrame: a frame, poses, unit quaternions);
// - every channel has at least one message, and every --expect topic is a channel;
// - --layout LAYOUT (a Foxglove layout file): every topic it names is a channel of the file,
//   and every message path it plots ("/topic.a.b") resolves to a number in that topic's first
//   message;
// - --expect-text TOPIC:TEXT: some message on TOPIC contains TEXT (e.g. a warning on /log);
// - --must-fail FILE: FILE must be rejected (a broken file from make_bad_mcap.js: proves that
//   the checks can fail).
// Exit 0 = all decoded; 1 = a failure (printed); 2 = bad usage.
"use strict";

const fs = require("fs");
const { McapIndexedReader, McapStreamReader } = require("@mcap/core");
const { loadDecompressHandlers } = require("@mcap/support");
const published = require("@foxglove/schemas/jsonschema");
const { foxgloveMessageSchemas, generateRosMsgDefinition } = require("@foxglove/schemas/internal");
const { parse: parseMessageDefinition } = require("@foxglove/rosmsg");
const { MessageReader } = require("@foxglove/rosmsg2-serialization");
const Ajv = require("ajv");

class Failure extends Error {}
function check(cond, what) {
  if (!cond) throw new Failure(what);
}

/// The shape of a JSON schema: types, property names, required lists and enum values (not the
/// descriptions), as a canonical string.
function shape(node) {
  if (node.oneOf) return `enum(${node.oneOf.map((o) => `${o.title}=${o.const}`).join(",")})`;
  if (node.type === "object") {
    const req = new Set(node.required || []);
    const props = Object.keys(node.properties || {})
      .sort()
      .map((k) => `${k}${req.has(k) ? "" : "?"}:${shape(node.properties[k])}`);
    return `${node.title || ""}{${props.join(",")}}`;
  }
  if (node.type === "array") return `[${shape(node.items)}]`;
  const range = `${node.minimum ?? ""}..${node.maximum ?? ""}`;
  return `${node.type}${range === ".." ? "" : range}${node.contentEncoding ? "/b64" : ""}`;
}

function fileReadable(path) {
  const fd = fs.openSync(path, "r");
  const size = BigInt(fs.fstatSync(fd).size);
  return {
    close: () => fs.closeSync(fd),
    readable: {
      size: async () => size,
      read: async (offset, length) => {
        const buf = Buffer.alloc(Number(length));
        fs.readSync(fd, buf, 0, Number(length), Number(offset));
        return new Uint8Array(buf.buffer, buf.byteOffset, buf.length);
      },
    },
  };
}

/// A decoder per channel id: (message {data, logTime}) => the decoded value, throwing Failure.
/// Also used for the live stream's advertised channels (live_client.js).
function makeDecoders(path, schemas, channels) {
  const ajv = new Ajv({ strict: true, allErrors: false });
  const decoders = new Map();
  for (const [id, channel] of channels) {
    const where = `${path}: channel ${channel.topic}`;
    const schema = schemas.get(channel.schemaId);
    check(schema !== undefined, `${where}: schema ${channel.schemaId} missing`);
    const text = new TextDecoder().decode(schema.data);
    if (schema.encoding === "jsonschema") {
      check(channel.messageEncoding === "json", `${where}: jsonschema with ${channel.messageEncoding}`);
      const embedded = JSON.parse(text);
      const validators = [["embedded", ajv.compile(embedded)]];
      if (schema.name.startsWith("foxglove.")) {
        const reference = published[schema.name.slice("foxglove.".length)];
        check(reference !== undefined, `${where}: ${schema.name} is not a published Foxglove schema`);
        check(shape(embedded) === shape(reference),
              `${where}: embedded ${schema.name} differs from @foxglove/schemas:\n  ours:      ` +
                `${shape(embedded)}\n  published: ${shape(reference)}`);
        validators.push(["published", new Ajv({ strict: false }).compile(reference)]);
      }
      let tampered = false;
      decoders.set(id, (msg) => {
        const value = JSON.parse(new TextDecoder().decode(msg.data));
        for (const [which, validate] of validators)
          check(validate(value), `${where} @${msg.logTime}: rejected by the ${which} ` +
                  `${schema.name}: ${ajv.errorsText(validate.errors)}`);
        if (!tampered) {
          // The checks bite: the first message without its first required field is rejected
          // by every validator.
          tampered = true;
          const field = (embedded.required || [])[0];
          if (field !== undefined) {
            const broken = { ...value };
            delete broken[field];
            for (const [which, validate] of validators)
              check(!validate(broken), `${where}: the ${which} schema accepts a message without '${field}'`);
          }
        }
        if (value.timestamp !== undefined) {
          const ns = BigInt(value.timestamp.sec) * 1000000000n + BigInt(value.timestamp.nsec);
          check(ns === msg.logTime, `${where}: timestamp ${ns} != log time ${msg.logTime}`);
        }
        return value;
      });
    } else if (schema.encoding === "ros2msg") {
      check(channel.messageEncoding === "cdr", `${where}: ros2msg with ${channel.messageEncoding}`);
      const definitions = parseMessageDefinition(text, { ros2: true });
      const reader = new MessageReader(definitions);
      // A Foxglove schema under its ROS 2 name: the fields @foxglove/schemas generates for it.
      const foxglove = /^foxglove_msgs\/msg\/(\w+)$/.exec(schema.name);
      if (foxglove) {
        const reference = foxgloveMessageSchemas[foxglove[1]];
        check(reference !== undefined, `${where}: ${schema.name} is not a published Foxglove schema`);
        const fields = (fs) => JSON.stringify(fs.map((f) => [f.name, f.type, Boolean(f.isArray)]));
        const ours = fields(definitions[0].definitions);
        const theirs = fields(generateRosMsgDefinition(reference, { rosVersion: 2 }).fields);
        check(ours === theirs, `${where}: ${schema.name} differs from @foxglove/schemas:\n  ours:      ${ours}\n  published: ${theirs}`);
      }
      decoders.set(id, (msg) => {
        const value = reader.readMessage(msg.data);
        if (foxglove && value.timestamp !== undefined) {
          const ns = BigInt(value.timestamp.sec) * 1000000000n + BigInt(value.timestamp.nanosec ?? value.timestamp.nsec);
          check(ns === msg.logTime, `${where}: timestamp ${ns} != log time ${msg.logTime}`);
        }
        if (schema.name === "foxglove_msgs/msg/PosesInFrame")
          check(value.frame_id !== "" && value.poses.length > 0 &&
                  value.poses.every((p) => Math.abs(Math.hypot(p.orientation.z, p.orientation.w) - 1) < 1e-9),
                `${where}: frame_id '${value.frame_id}', ${value.poses.length} poses, unit planar quaternions`);
        if (schema.name === "sensor_msgs/msg/Image") {
          check(value.encoding === "mono8", `${where}: encoding ${value.encoding}`);
          check(value.step >= value.width && value.data.length === value.step * value.height,
                `${where}: ${value.data.length} data bytes for step ${value.step} x ${value.height}`);
          const ns = BigInt(value.header.stamp.sec) * 1000000000n + BigInt(value.header.stamp.nanosec);
          check(ns === msg.logTime, `${where}: header.stamp ${ns} != log time ${msg.logTime}`);
        }
        return value;
      });
    } else {
      throw new Failure(`${where}: schema encoding '${schema.encoding}' has no decoder here`);
    }
  }
  return decoders;
}

/// Topics (keys and string values starting with "/") and message paths ("/topic.field...") that
/// a layout's panels name.
function layoutReferences(layout) {
  const refs = new Set();
  const visit = (node) => {
    if (typeof node === "string") {
      if (node.startsWith("/")) refs.add(node);
    } else if (Array.isArray(node)) {
      node.forEach(visit);
    } else if (node && typeof node === "object") {
      for (const [k, v] of Object.entries(node)) {
        if (k.startsWith("/")) refs.add(k);
        visit(v);
      }
    }
  };
  visit(layout.configById);
  return [...refs];
}

async function decodeFile(path, expected, layoutPath, texts, decompressHandlers) {
  // 1. Stream: every record in file order, CRCs validated.
  const stream = new McapStreamReader({ decompressHandlers, validateCrcs: true });
  stream.append(new Uint8Array(fs.readFileSync(path)));
  let streamed = 0;
  for (let rec; (rec = stream.nextRecord()); ) if (rec.type === "Message") ++streamed;
  check(stream.done(), `${path}: the stream reader did not reach the footer`);

  // 2. Indexed, as Foxglove opens a file; every message decoded.
  const file = fileReadable(path);
  try {
    const reader = await McapIndexedReader.Initialize({ readable: file.readable, decompressHandlers });
    const schemas = new Map([...reader.schemasById]);
    const channels = new Map([...reader.channelsById]);
    const decoders = makeDecoders(path, schemas, channels);
    const counts = new Map([...channels.keys()].map((id) => [id, 0]));
    const firstMessage = new Map();
    const textsFound = new Set();
    let indexed = 0;
    for await (const msg of reader.readMessages()) {
      decoders.get(msg.channelId)(msg);
      counts.set(msg.channelId, counts.get(msg.channelId) + 1);
      const topic = channels.get(msg.channelId).topic;
      for (const t of texts)
        if (!textsFound.has(t) && t.startsWith(topic + ":") &&
            new TextDecoder().decode(msg.data).includes(t.slice(topic.length + 1)))
          textsFound.add(t);
      if (!firstMessage.has(topic) && schemas.get(channels.get(msg.channelId).schemaId).encoding === "jsonschema")
        firstMessage.set(topic, JSON.parse(new TextDecoder().decode(msg.data)));
      ++indexed;
    }
    check(indexed === streamed, `${path}: indexed reader ${indexed} messages, stream ${streamed}`);
    const topics = new Map([...channels].map(([id, c]) => [c.topic, counts.get(id)]));
    for (const t of expected) check(topics.has(t), `${path}: no channel ${t}`);
    // /camera/exposure is written only for frames whose camera reported an exposure (a simulated
    // camera without a camera model reports none); every other channel must carry messages.
    const optionalTopics = new Set(["/camera/exposure"]);
    for (const [t, n] of topics)
      check(n > 0 || optionalTopics.has(t), `${path}: channel ${t} has no message`);
    for (const t of texts) check(textsFound.has(t), `${path}: no message with ${t}`);
    if (layoutPath !== undefined) {
      const refs = layoutReferences(JSON.parse(fs.readFileSync(layoutPath, "utf8")));
      for (const ref of refs) {
        const [topic, ...fields] = ref.split(".");
        check(topics.has(topic), `${layoutPath}: names ${topic}, which ${path} does not have`);
        if (fields.length > 0) {
          let v = firstMessage.get(topic);
          for (const f of fields) v = v === undefined ? undefined : v[f];
          check(typeof v === "number", `${layoutPath}: ${ref} is not a number in ${path}`);
        }
      }
      console.log(`  ${layoutPath}: its ${refs.length} topics / paths are in the file`);
    }
    console.log(`${path}: ${indexed} messages decoded on ${topics.size} channels`);
    for (const [id, c] of channels)
      console.log(`  ${c.topic.padEnd(26)} ${schemas.get(c.schemaId).name.padEnd(28)} ${counts.get(id)}`);
  } finally {
    file.close();
  }
}

async function main() {
  const args = process.argv.slice(2);
  const files = [];
  for (let i = 0; i < args.length; ++i) {
    if (args[i] === "--expect" && files.length > 0 && i + 1 < args.length) {
      files[files.length - 1].expected.push(...args[++i].split(",").filter((t) => t));
    } else if (args[i] === "--must-fail" && i + 1 < args.length) {
      files.push({ path: args[++i], expected: [], texts: [], mustFail: true });
    } else if (args[i] === "--expect-text" && files.length > 0 && i + 1 < args.length) {
      files[files.length - 1].texts.push(args[++i]);
    } else if (args[i] === "--layout" && files.length > 0 && i + 1 < args.length) {
      files[files.length - 1].layout = args[++i];
    } else if (!args[i].startsWith("--")) {
      files.push({ path: args[i], expected: [], texts: [] });
    } else {
      console.error(`decode_mcap: bad argument '${args[i]}'`);
      process.exit(2);
    }
  }
  if (files.length === 0) {
    console.error("usage: decode_mcap.js FILE [--expect TOPIC,...] [--layout LAYOUT] ...");
    process.exit(2);
  }
  const handlers = await loadDecompressHandlers();
  try {
    for (const f of files) {
      if (!f.mustFail) {
        await decodeFile(f.path, f.expected, f.layout, f.texts, handlers);
        continue;
      }
      let rejected = false;
      try {
        await decodeFile(f.path, f.expected, f.layout, f.texts, handlers);
      } catch (e) {
        if (!(e instanceof Failure)) throw e;
        rejected = true;
        console.log(`${f.path}: rejected as it must be: ${e.message.split("\n")[0]}`);
      }
      check(rejected, `${f.path}: accepted, but it is broken (--must-fail)`);
    }
  } catch (e) {
    console.error(`decode_mcap: FAIL: ${e.message}`);
    process.exit(1);
  }
}

module.exports = { makeDecoders, Failure };
if (require.main === module) main();
